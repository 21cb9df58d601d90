"""``[spectrum]``: the wavelength bands of a scene."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from solver.bands import BandGrid, make_band_grid
from solver.scene.keys import SceneError, Section, Table, keyed, number, number_list

#: Most bands a spectrum may have.
MAX_BANDS = 1000


@dataclass(frozen=True, eq=False)
class Bands(Section, BandGrid):
    """Contiguous wavelength bands: band centres and widths in [nm].

    Give either ``wavelengths`` (with ``width`` or ``widths`` for a single band or widths other
    than the default, edges half-way between centres) or ``start``, ``stop`` and ``step``
    (every width is then the step).  After construction ``wavelengths`` and ``widths`` are
    arrays of shape (bands,) in [nm]; ``edges``, ``extents`` and ``nbands`` come from
    :class:`solver.bands.BandGrid`.

    Parameters
    ----------
    wavelengths : sequence of float, optional
        Band centres, increasing, in [nm].
    widths : sequence of float, optional
        One width per band in [nm].
    width : float, optional
        One width for every band in [nm].
    start, stop, step : float, optional
        First and last centre and spacing in [nm].
    key : str
        Key path used in error messages.

    Raises
    ------
    SceneError
        For a grid that is empty, not increasing, or has overlapping bands.

    Examples
    --------
    >>> bands = Bands(start=400.0, stop=700.0, step=100.0)
    >>> bands.wavelengths.tolist(), bands.widths.tolist()
    ([400.0, 500.0, 600.0, 700.0], [100.0, 100.0, 100.0, 100.0])
    >>> Bands(wavelengths=[550.0], width=2.0).extents.tolist()
    [[549.0, 551.0]]
    >>> Bands(wavelengths=[500.0, 450.0])
    Traceback (most recent call last):
    ...
    solver.scene.keys.SceneError: spectrum.wavelengths[1]: must be larger than the previous centre 500.0, got 450.0
    """  # noqa: E501

    wavelengths: Any = None
    widths: Any = None
    width: float | None = None
    start: float | None = None
    stop: float | None = None
    step: float | None = None
    key: str = field(default="spectrum", repr=False, kw_only=True)

    def __post_init__(self) -> None:
        key = self.key
        given = {name: getattr(self, name) for name in ("wavelengths", "widths", "width")}
        stepped = {name: getattr(self, name) for name in ("start", "stop", "step")}
        named = [name for name, value in stepped.items() if value is not None]
        if given["wavelengths"] is not None:
            if named:
                raise SceneError(
                    f"{key}.{named[0]}: give either wavelengths or start/stop/step, not both"
                )
            centres = number_list(given["wavelengths"], f"{key}.wavelengths")
            if len(centres) > MAX_BANDS:
                raise SceneError(f"{key}.wavelengths: at most {MAX_BANDS} bands, got "
                                 f"{len(centres)}")
            if given["widths"] is not None and given["width"] is not None:
                raise SceneError(f"{key}.width: give either width or widths, not both")
            widths = None
            if given["widths"] is not None:
                widths = number_list(given["widths"], f"{key}.widths")
            elif given["width"] is not None:
                width = number(given["width"], f"{key}.width", above=0.0)
                object.__setattr__(self, "width", width)
                widths = [width] * len(centres)
            with keyed(key):
                grid = make_band_grid(wavelengths=np.array(centres), widths=widths)
        else:
            for name in ("widths", "width"):
                if given[name] is not None:
                    raise SceneError(f"{key}.{name}: with start/stop/step every width is the step")
            if not named:
                raise SceneError(f"{key}: give wavelengths = [...] or start, stop and step")
            values = {n: None if v is None else number(v, f"{key}.{n}") for n, v in stepped.items()}
            for name, value in values.items():
                object.__setattr__(self, name, value)
            if None not in values.values() and values["step"] > 0:
                count = (values["stop"] - values["start"]) / values["step"] + 1
                if count > MAX_BANDS:
                    raise SceneError(f"{key}.step: at most {MAX_BANDS} bands, got about "
                                     f"{count:.3g} from start {values['start']:g} to stop "
                                     f"{values['stop']:g} by step {values['step']:g}")
            with keyed(key):
                grid = make_band_grid(**values)
        object.__setattr__(self, "_given_widths", given["widths"] is not None)
        for name in ("wavelengths", "widths"):
            array = getattr(grid, name)
            array.setflags(write=False)
            object.__setattr__(self, name, array)

    @classmethod
    def from_table(cls, table: Any, *, key: str = "spectrum") -> Bands:
        """Read ``[spectrum]``: ``wavelengths`` (with ``width`` or ``widths``) or
        ``start``/``stop``/``step``."""
        t = Table(table, key, ("wavelengths", "widths", "width", "start", "stop", "step"))
        return cls(**{name: t.get(name, None) for name in t.data}, key=key)

    def to_table(self) -> dict:
        if self.start is not None:
            return {"start": self.start, "stop": self.stop, "step": self.step}
        table: dict = {"wavelengths": self.wavelengths.tolist()}
        if self.width is not None:
            table["width"] = self.width
        elif self._given_widths:
            table["widths"] = self.widths.tolist()
        return table


#: The name of the TOML section: ``[spectrum]``.
Spectrum = Bands
