"""``[quadrature]``, ``[solver]`` and ``[fluorescence]``: how the scene is solved.

Examples
--------
>>> Quadrature(directions=302).to_table()
{'type': 'lebedev', 'directions': 302, 'peak': 'auto', 'accuracy': 'standard'}
>>> q = Quadrature().resolve(asymmetry=0.924, point_sources_only=False)
>>> q.directions, q.peak
(146, 'delta_m')
>>> Fluorescence(chlorophyll=0.1, raman=True).processes
('chlorophyll', 'raman')
>>> SolverOptions(method="jacobi")
Traceback (most recent call last):
...
solver.scene.keys.SceneError: solver.method: must be one of "orders", "krylov", got "jacobi"
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np

from solver.optics.inelastic import RAMAN_B0_PER_M, RAMAN_EXPONENT, RAMAN_REFERENCE_NM
from solver.quadrature import DIRECTION_SIZES
from solver.scene.keys import SceneError, Section, Table, choice, flag, integer, number

#: Forward-peak treatments (``quadrature.peak``; ``"auto"`` picks one per scene).
PEAKS = ("none", "delta_m", "characteristic")
#: ``quadrature.accuracy``: how ``directions = "auto"`` is chosen.
ACCURACIES = ("draft", "standard", "high")
#: Largest delta-M truncation order ``[quadrature] order`` accepts (the largest direction set,
#: 5810 Lebedev directions, resolves 66 moments).
MAX_ORDER = 200
#: Lebedev direction counts ``directions = "auto"`` picks, per accuracy and forward-peak
#: treatment: ``(g, N)`` pairs, the first whose ``g`` is at least the asymmetry factor of the
#: scene's sharpest phase function.  ``standard`` is the smallest set measured to meet the
#: references (see the README): with ``delta_m`` (and ``none``), slab reflectance and
#: transmittance within 2 % (or 0.002) of DISORT for Henyey-Greenstein slabs
#: (``tests/benchmarks/default_accuracy.py``: tau 1-16, omega 0.9-0.99, mu0 1 and 0.5, black
#: and Lambertian floors), 86 directions up to g = 0.3 (not the 74-point set: its weights go
#: down to -0.37 sr, and a non-negative radiance can then have a negative scalar
#: irradiance), 146 up to 0.93 (Petzold's 0.92
#: included), 590 beyond (HG 0.95: one case of 24 3.7 % off at 146, all within 2 % at 590);
#: with ``characteristic`` (point sources), face totals within 1 % of the Monte Carlo for the
#: Petzold cube at 146, and 146 also for weakly peaked media: a lamp over a floor in thin
#: isotropic water leaves ray effects on the floor of 2-3.5 % between neighbouring image pixels
#: at 86 directions (the 86-point set's -z ordinate carries a full mean weight, the face pixel
#: under the lamp 20 % too bright), 0.13-0.34 % at 146 (``tests/benchmarks/ray_effects.py``,
#: 25^3 and 50^3 voxels).  ``draft`` is about half the directions (slabs within 7 %), ``high``
#: about twice (the worst slab uses 31 % of its tolerance).
AUTO_DIRECTIONS = {
    ("draft", "delta_m"): ((0.3, 26), (0.93, 86), (1.0, 146)),
    ("standard", "delta_m"): ((0.3, 86), (0.93, 146), (1.0, 590)),
    ("high", "delta_m"): ((0.3, 146), (0.93, 302), (1.0, 1202)),
    ("draft", "characteristic"): ((0.3, 26), (1.0, 86)),
    ("standard", "characteristic"): ((1.0, 146),),
    ("high", "characteristic"): ((1.0, 302),),
}

#: The least direction count ``directions = "auto"`` picks under a sea surface, per accuracy.
#: The surface's internal reflection (total beyond 48.3 degrees) is taken on the discrete
#: directions, and coarse sets resolve it badly: Mobley et al. (1993) problem 1 (Rayleigh,
#: omega 0.9, flat surface, sun at 60 degrees), Ed at tau = 1 against the models' average:
#: -4.0 % at 86 directions, -2.2 % at 146, +0.2 % at 302, -0.7 % at 590 (under a vacuum top
#: the same sets differ by 0.6 %); ``tests/benchmarks/mobley1993.py``.
SEA_SURFACE_DIRECTIONS = {"draft": 146, "standard": 302, "high": 590}

#: The least direction count ``directions = "auto"`` picks for a solve that keeps its radiance
#: (``solve(..., radiance=True)``: for images and the radiance field) of a box with at most one
#: periodic axis (layers and columns keep the sets their profiles are measured at), per
#: accuracy.  Face
#: totals need fewer directions than the radiance in one direction: the turbid cube's render
#: (``tests/benchmarks/image_accuracy.py``, point source, ``characteristic``) against the
#: camera Monte Carlo, 20 x 20-pixel blocks 3.9 % rms and 15.4 % at most at 146 directions,
#: 2.2 % and 8.2 % at 302 (with diamond difference in the thin voxels, as such a solve takes).
RADIANCE_DIRECTIONS = {"draft": 146, "standard": 302, "high": 590}

#: Limits of the counts of ``[quadrature]`` and ``[solver]`` (README, table of keys).
MAX_DIRECTIONS = 5810
MAX_ITERATIONS = 1_000_000
#: Rays a point source may ask for; the cast is also capped at 64 x 64 rays per face pixel.
MAX_RAYS = 100_000_000
MAX_BEAM_RAYS_PER_PIXEL = 64
#: Largest magnitude of ``fluorescence.raman.exponent`` (measured exponents are 4-6).
MAX_RAMAN_EXPONENT = 20.0


@dataclass(frozen=True, eq=False)
class Quadrature(Section):
    """Direction set.

    Parameters
    ----------
    type : str
        ``"lebedev"`` or ``"level_symmetric"``.
    directions : int or str
        Number of directions (a size the type offers), or ``"auto"`` (default): chosen from
        the asymmetry factor of the scene's sharpest phase function and ``accuracy``
        (:data:`AUTO_DIRECTIONS`, per peak treatment).
    peak : str
        Forward-peak treatment: ``"none"``, ``"delta_m"``, ``"characteristic"`` or ``"auto"``
        (default): ``characteristic`` for scenes lit by point sources only, ``delta_m``
        otherwise, the more accurate of the two for each against the Monte Carlo and DISORT
        references (see the README).
    cone : float or None
        ``characteristic`` only: half-angle in [degrees] of the forward cone whose scattering
        keeps travelling along the source direction; None chooses three times the half-angle of
        a direction's mean solid angle (20 degrees for 302 directions).
    order : int or None
        ``delta_m`` only: number of Legendre moments of the phase function the truncation
        keeps; None chooses what the direction set resolves, (degree + 1) / 2 (10 for 146
        directions).  The error estimate's coarser direction set keeps the order of the set it
        checks, so that both solve the same truncated problem.
    accuracy : str
        ``"draft"``, ``"standard"`` (default) or ``"high"``: how many directions ``"auto"``
        chooses.
    """

    type: str = "lebedev"
    directions: int | str = "auto"
    peak: str = "auto"
    cone: float | None = None
    order: int | None = None
    accuracy: str = "standard"
    key: str = field(default="quadrature", repr=False, kw_only=True)

    def __post_init__(self) -> None:
        key = self.key
        kind = choice(self.type, f"{key}.type", tuple(DIRECTION_SIZES))
        if self.directions != "auto":
            directions = integer(self.directions, f"{key}.directions", minimum=1,
                                 maximum=MAX_DIRECTIONS)
            if directions not in DIRECTION_SIZES[kind]:
                raise SceneError(
                    f"{key}.directions: {kind} offers {sorted(DIRECTION_SIZES[kind])} or "
                    f"\"auto\", got {directions}")
            object.__setattr__(self, "directions", directions)
        choice(self.peak, f"{key}.peak", (*PEAKS, "auto"))
        choice(self.accuracy, f"{key}.accuracy", ACCURACIES)
        if self.cone is not None:
            object.__setattr__(self, "cone", number(self.cone, f"{key}.cone", above=0.0,
                                                    below=90.0))
        if self.order is not None:
            object.__setattr__(self, "order", integer(self.order, f"{key}.order", minimum=1,
                                                      maximum=MAX_ORDER))

    @classmethod
    def from_table(cls, table: Any, *, key: str = "quadrature") -> Quadrature:
        """Read ``[quadrature]``."""
        return cls(**Table(table, key, ("type", "directions", "peak", "cone", "order",
                                                "accuracy")).data,
                   key=key)

    def to_table(self) -> dict:
        table = {"type": self.type, "directions": self.directions, "peak": self.peak,
                 "accuracy": self.accuracy}
        if self.cone is not None:
            table["cone"] = self.cone
        if self.order is not None:
            table["order"] = self.order
        return table

    def resolve(self, *, asymmetry: float, point_sources_only: bool,
                sea_surface: bool = False, radiance: bool = False) -> Quadrature:
        """This quadrature with ``"auto"`` values chosen.

        Parameters
        ----------
        asymmetry : float
            Largest asymmetry factor g of the scene's elastic phase functions.
        point_sources_only : bool
            Whether every source of the scene is a point source.
        sea_surface : bool
            Whether the scene has a sea surface: then at least
            :data:`SEA_SURFACE_DIRECTIONS` directions.
        radiance : bool
            Whether the solve keeps its radiance: then at least
            :data:`RADIANCE_DIRECTIONS` directions.
        """
        peak = self.peak
        if peak == "auto":
            peak = "characteristic" if point_sources_only else "delta_m"
        directions = self.directions
        if directions == "auto":
            table = AUTO_DIRECTIONS[self.accuracy,
                                    "characteristic" if peak == "characteristic" else "delta_m"]
            wanted = next(n for g, n in table if asymmetry <= g)
            if sea_surface:
                wanted = max(wanted, SEA_SURFACE_DIRECTIONS[self.accuracy])
            if radiance:
                wanted = max(wanted, RADIANCE_DIRECTIONS[self.accuracy])
            sizes = sorted(DIRECTION_SIZES[self.type])
            directions = next((n for n in sizes if n >= wanted), sizes[-1])
        return Quadrature(type=self.type, directions=directions, peak=peak, cone=self.cone,
                          order=self.order, accuracy=self.accuracy, key=self.key)


@dataclass(frozen=True, eq=False)
class SolverOptions(Section):
    """Iteration controls.

    Parameters
    ----------
    method : str
        ``"orders"`` (one scattering order per iteration) or ``"krylov"`` (GMRES).
    tolerance : float
        Relative tolerance on the scattering source and on the balance residual, in (0, 1).
    max_iterations : int
        Upper bound on iterations per band.
    rays : int
        Rays cast per point source for the uncollided light (0 chooses from the grid); beams use
        ``beam_rays_per_pixel`` rays per face pixel and axis.
    beam_rays_per_pixel : int
        Sub-sampling of each beam entry pixel along each axis.
    scheme : str
        Spatial closure of the sweeps: ``"diamond"`` (diamond difference with a set-to-zero
        fix-up frozen where an outflow would be negative, in voxels at least 0.1 scattering
        optical depths thick on a grid with at most one periodic axis: second order, keeps the
        thick diffusion limit; the exponential closure elsewhere), ``"exponential"`` (weighted
        diamond with exponential weights, raised to stay positive: tends to step in thick
        voxels) or ``"step"`` (upwind step, first order).  See :mod:`solver.transport.sweep`.
    thin_voxels : str
        ``diamond`` only: the closure of the voxels thinner than 0.1 scattering optical
        depths: ``"auto"`` (default: ``"diamond"`` where the radiance is kept, ``solve(...,
        radiance=True)``, for images and radiance fields, whose local accuracy near vacuum
        faces and surfaces needs it; ``"exponential"`` otherwise, where it changes face totals
        and absorbed powers by a few tenths of a percent at up to twice the sweeps),
        ``"diamond"`` or ``"exponential"``.
    precision : str
        ``"single"`` (float32 sweeps and Krylov basis; residuals, tallies and the balance in
        float64) or ``"double"`` (float64 throughout).
    acceleration : str
        ``"auto"`` (``dsa`` where the medium is diffusive: at least 10 transport mean free
        paths across the box's shortest side at an albedo of 0.9 or more,
        :func:`solver.transport.iterate.diffusive`; else ``none``), ``"none"`` or ``"dsa"``:
        GMRES right-preconditioned with diffusion synthetic
        acceleration (:mod:`solver.transport.dsa`), one diffusion correction per band and
        GMRES step; it pays off in thick, nearly conservative media with isotropic scattering
        and does little for strongly peaked phase functions (README, "Iteration").
        ``method = "orders"`` ignores it.
    """

    method: str = "krylov"
    tolerance: float = 1e-8
    max_iterations: int = 500
    rays: int = 0
    beam_rays_per_pixel: int = 4
    scheme: str = "diamond"
    thin_voxels: str = "auto"
    precision: str = "single"
    acceleration: str = "auto"
    key: str = field(default="solver", repr=False, kw_only=True)

    def __post_init__(self) -> None:
        key = self.key
        choice(self.method, f"{key}.method", ("orders", "krylov"))
        checked = {
            "tolerance": number(self.tolerance, f"{key}.tolerance", above=0.0, below=1.0),
            "max_iterations": integer(self.max_iterations, f"{key}.max_iterations", minimum=1,
                                      maximum=MAX_ITERATIONS),
            "rays": integer(self.rays, f"{key}.rays", minimum=0, maximum=MAX_RAYS),
            "beam_rays_per_pixel": integer(self.beam_rays_per_pixel,
                                           f"{key}.beam_rays_per_pixel", minimum=1,
                                           maximum=MAX_BEAM_RAYS_PER_PIXEL),
        }
        choice(self.scheme, f"{key}.scheme", ("diamond", "exponential", "step"))
        choice(self.thin_voxels, f"{key}.thin_voxels", ("auto", "diamond", "exponential"))
        choice(self.precision, f"{key}.precision", ("single", "double"))
        choice(self.acceleration, f"{key}.acceleration", ("auto", "none", "dsa"))
        for name, value in checked.items():
            object.__setattr__(self, name, value)

    @classmethod
    def from_table(cls, table: Any, *, key: str = "solver") -> SolverOptions:
        """Read ``[solver]``."""
        names = tuple(f.name for f in fields(cls) if f.name != "key")
        return cls(**Table(table, key, names).data, key=key)

    def to_table(self) -> dict:
        return {f.name: getattr(self, f.name) for f in fields(self) if f.name != "key"}


#: ``fluorescence.raman.phase``: how Raman-scattered light is re-emitted.
RAMAN_PHASES = ("isotropic", "raman")


@dataclass(frozen=True, eq=False)
class Raman(Section):
    """Water Raman scattering: its coefficient, re-emission phase function and power convention.

    The Raman scattering coefficient (the rate of scattering events) is
    b_R(lambda') = coefficient (reference_wavelength / lambda')^exponent, averaged over each
    band; the shift follows Walrafen's band (:func:`solver.optics.inelastic.raman_matrix`).

    Parameters
    ----------
    coefficient : float
        b_R at ``reference_wavelength``, in [m^-1] (2.6e-4, the HydroLight default).
    reference_wavelength : float
        In [nm] (488).
    exponent : float
        Dimensionless (5.3, the photon-unit exponent of Bartlett et al. 1998).
    phase : str
        ``"isotropic"`` (the default) or ``"raman"``: the Raman phase function, 1 + 0.55
        cos^2 psi (:func:`solver.optics.raman_phase.raman_phase`), applied to the exciting
        band's radiance through its second angular moments.
    stokes : bool
        True (the default, physical): one photon re-emitted per event, so the re-emitted power
        is lambda'/lambda of the scattered power. False: the scattered power is re-emitted
        whole (no Stokes factor), the convention of Mobley et al. (1993) problem 7; not
        physical radiance.
    """

    coefficient: float = RAMAN_B0_PER_M
    reference_wavelength: float = RAMAN_REFERENCE_NM
    exponent: float = RAMAN_EXPONENT
    phase: str = "isotropic"
    stokes: bool = True
    key: str = field(default="fluorescence.raman", repr=False, kw_only=True)

    def __post_init__(self) -> None:
        object.__setattr__(self, "coefficient", number(
            self.coefficient, f"{self.key}.coefficient", minimum=0.0))
        object.__setattr__(self, "reference_wavelength", number(
            self.reference_wavelength, f"{self.key}.reference_wavelength", above=0.0))
        object.__setattr__(self, "exponent", number(
            self.exponent, f"{self.key}.exponent", minimum=-MAX_RAMAN_EXPONENT,
            maximum=MAX_RAMAN_EXPONENT))
        choice(self.phase, f"{self.key}.phase", RAMAN_PHASES)
        object.__setattr__(self, "stokes", flag(self.stokes, f"{self.key}.stokes"))

    @classmethod
    def from_table(cls, table: Any, *, key: str = "fluorescence.raman") -> Raman:
        """Read ``raman = { coefficient = ..., reference_wavelength = ..., exponent = ...,
        phase = ..., stokes = ... }`` (every key optional)."""
        names = tuple(f.name for f in fields(cls) if f.name != "key")
        return cls(**Table(table, key, names).data, key=key)

    def to_table(self) -> dict:
        return {f.name: getattr(self, f.name) for f in fields(self) if f.name != "key"}


@dataclass(frozen=True, eq=False)
class Fluorescence(Section):
    """Inelastic processes: chlorophyll-a and CDOM fluorescence, water Raman scattering.

    A process takes part when it is named, even with a zero yield (it then runs the inelastic
    machinery with nothing to hand over).

    Parameters
    ----------
    chlorophyll : float, optional
        Chlorophyll-a fluorescence quantum yield in [0, 1]; None leaves the process out.
    cdom : float, optional
        CDOM fluorescence quantum yield in [0, 1]; None leaves the process out.
    raman : bool or Raman or dict, optional
        Water Raman scattering: False or None leaves it out, True takes it with the
        :class:`Raman` defaults, a :class:`Raman` or its table sets it up. Held as a
        :class:`Raman` or None.
    """

    chlorophyll: float | None = None
    cdom: float | None = None
    raman: Raman | None = None
    key: str = field(default="fluorescence", repr=False, kw_only=True)

    def __post_init__(self) -> None:
        for name in ("chlorophyll", "cdom"):
            value = getattr(self, name)
            if value is not None:
                object.__setattr__(self, name, number(
                    value, f"{self.key}.{name}.quantum_yield", minimum=0.0, maximum=1.0))
        object.__setattr__(self, "raman", _raman(self.raman, f"{self.key}.raman"))

    @property
    def chlorophyll_yield(self) -> float:
        """Chlorophyll-a quantum yield (0 when the process is left out)."""
        return 0.0 if self.chlorophyll is None else self.chlorophyll

    @property
    def cdom_yield(self) -> float:
        """CDOM quantum yield (0 when the process is left out)."""
        return 0.0 if self.cdom is None else self.cdom

    @property
    def processes(self) -> tuple[str, ...]:
        """The processes that take part, in the order ``chlorophyll``, ``cdom``, ``raman``."""
        named = [n for n in ("chlorophyll", "cdom") if getattr(self, n) is not None]
        return (*named, "raman") if self.raman is not None else tuple(named)

    @classmethod
    def from_table(cls, table: Any, *, key: str = "fluorescence") -> Fluorescence:
        """Read ``[fluorescence]``: ``chlorophyll`` and ``cdom`` as ``{ quantum_yield = ... }``,
        ``raman`` true, false or a :class:`Raman` table."""
        t = Table(table, key, ("chlorophyll", "cdom", "raman"))
        yields = {}
        for name in ("chlorophyll", "cdom"):
            if name not in t.data:
                continue
            value = t.data[name]
            if not isinstance(value, dict):
                raise SceneError(
                    f"{t.key(name)}: must be a table like {{ quantum_yield = 0.1 }}, got {value!r}"
                )
            yields[name] = Table(value, t.key(name), ("quantum_yield",)).get("quantum_yield")
        return cls(**yields, raman=t.get("raman", False), key=key)

    def to_table(self) -> dict:
        table: dict = {name: {"quantum_yield": getattr(self, name)}
                       for name in ("chlorophyll", "cdom") if getattr(self, name) is not None}
        if self.raman is None:
            table["raman"] = False
        else:
            # the defaults are written as ``raman = true``, as they are usually given
            raman = self.raman.to_table()
            table["raman"] = True if raman == Raman().to_table() else raman
        return table


def _raman(value: Any, key: str) -> Raman | None:
    """``fluorescence.raman`` as a :class:`Raman` or None."""
    if value is None:
        return None
    if isinstance(value, bool | np.bool_):
        return Raman(key=key) if value else None
    if isinstance(value, Raman):
        return value
    if isinstance(value, dict):
        return Raman.from_table(value, key=key)
    raise SceneError(f"{key}: must be true, false or a table like {{ coefficient = 2.6e-4, "
                     f"reference_wavelength = 488.0, exponent = 5.3, phase = \"isotropic\", "
                     f"stokes = true }}, got {value!r}")
