"""``[grid]``: the box and its voxels."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from solver.bands import is_number
from solver.scene.keys import SceneError, Section, Table, counts, show

#: Most voxels along one axis, and in all.
MAX_AXIS = 65536
MAX_CELLS = 1024**3
#: Shortest and longest box edge [m].
MIN_SIZE = 1e-6
MAX_SIZE = 1e6


@dataclass(frozen=True, eq=False)
class Grid(Section):
    """Regular voxel grid spanning ``[0, size]`` along x, y, z (z up).

    Parameters
    ----------
    size : sequence of float
        Box edge lengths (x, y, z) in [m], each > 0.
    shape : sequence of int
        Number of voxels (nx, ny, nz), each >= 1.
    key : str
        Key path used in error messages.

    Raises
    ------
    SceneError
        For a size or shape that is not three positive values.

    Examples
    --------
    >>> grid = Grid(size=(1.0, 1.0, 2.0), shape=(2, 2, 4))
    >>> grid.spacing.tolist(), grid.ncells
    ([0.5, 0.5, 0.5], 16)
    >>> Grid(size=(1.0, 1.0, 1.0), shape=(2, 0, 2))
    Traceback (most recent call last):
    ...
    solver.scene.keys.SceneError: grid.shape: must be 3 positive integers, got [2, 0, 2]
    """

    size: tuple[float, float, float]
    shape: tuple[int, int, int]
    key: str = field(default="grid", repr=False, kw_only=True)

    def __post_init__(self) -> None:
        shape = counts(self.shape, f"{self.key}.shape", 3, "positive integers",
                       maximum=MAX_AXIS)
        if int(np.prod(shape, dtype=object)) > MAX_CELLS:
            raise SceneError(f"{self.key}.shape: at most {MAX_CELLS} voxels (1024^3), got "
                             f"{list(shape)} ({int(np.prod(shape, dtype=object))} voxels)")
        size = self.size
        if (
            not isinstance(size, list | tuple | np.ndarray)
            or len(size) != 3
            or not all(is_number(s) and np.isfinite(s) and s > 0 for s in size)
        ):
            raise SceneError(f"{self.key}.size: must be 3 positive lengths in m, got {show(size)}")
        for i, s in enumerate(size):
            if not MIN_SIZE <= s <= MAX_SIZE:
                raise SceneError(f"{self.key}.size[{i}]: must be between {MIN_SIZE:g} and "
                                 f"{MAX_SIZE:g} m, got {s!r}")
        object.__setattr__(self, "shape", shape)
        object.__setattr__(self, "size", tuple(float(s) for s in size))

    @classmethod
    def from_table(cls, table: Any, *, key: str = "grid") -> Grid:
        """Read ``[grid]``: ``size`` in [m] and ``shape``."""
        t = Table(table, key, ("size", "shape"))
        return cls(t.get("size"), t.get("shape"), key=key)

    def to_table(self) -> dict:
        return {"size": list(self.size), "shape": list(self.shape)}

    @property
    def spacing(self) -> np.ndarray:
        """Voxel edge lengths (dx, dy, dz) in [m]."""
        return np.asarray(self.size, dtype=float) / np.asarray(self.shape, dtype=float)

    @property
    def cell_volume(self) -> float:
        """Voxel volume in [m^3]."""
        return float(np.prod(self.spacing))

    @property
    def ncells(self) -> int:
        """Number of voxels."""
        return int(np.prod(self.shape))

    def covered(self, lo: np.ndarray, hi: np.ndarray, axis: int, slack: float = 0.0) -> np.ndarray:
        """Indices of the voxels along ``axis`` whose centres lie in [lo - slack, hi + slack]."""
        centres = (np.arange(self.shape[axis]) + 0.5) * self.spacing[axis]
        return np.nonzero((centres >= lo[axis] - slack) & (centres <= hi[axis] + slack))[0]
