"""Voxel geometry: the medium mask, opaque box objects and the faces where light meets them.

Face numbering used throughout the transport code: ``f = 2 * axis + side`` with axis 0, 1, 2 for
x, y, z and side 0 for the lower (``-``) face, 1 for the upper (``+``) face, so ``FACES[f]``
names it.  The outward normal of face ``f`` is ``(2 * side - 1) e_axis``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from solver.scene import FACES, Scene


@dataclass(frozen=True)
class Geometry:
    """The voxel grid of a scene with its objects.

    Parameters
    ----------
    shape : tuple of int
        (nx, ny, nz).
    spacing : numpy.ndarray
        (dx, dy, dz) in [m].
    material : numpy.ndarray
        int32, shape (nx, ny, nz): 0 for medium, k for object k (1-based; later objects win
        where boxes overlap).
    object_slices : tuple
        Per object, the (i0, i1, j0, j1, k0, k1) inclusive voxel index ranges of its box.
    object_names : tuple of str
    """

    shape: tuple[int, int, int]
    spacing: np.ndarray
    material: np.ndarray
    object_slices: tuple
    object_names: tuple

    def object_bounds(self, k: int) -> tuple[np.ndarray, np.ndarray]:
        """The corners (min, max) in [m] of object ``k`` (0-based) as voxelised: the faces of
        the voxels it holds."""
        sl = np.asarray(self.object_slices[k])
        return sl[0::2] * self.spacing, (sl[1::2] + 1) * self.spacing

    @property
    def cell_volume(self) -> float:
        """Voxel volume in [m^3]."""
        return float(np.prod(self.spacing))

    @property
    def medium(self) -> np.ndarray:
        """Boolean mask (nx, ny, nz) of voxels holding medium."""
        return self.material == 0

    def face_shape(self, face: int) -> tuple[int, int]:
        """Pixel shape (n1, n2) of domain face ``face`` (the other two axes in x, y, z order)."""
        axes = [a for a in range(3) if a != face // 2]
        return self.shape[axes[0]], self.shape[axes[1]]

    def face_pixel_area(self, face: int) -> float:
        """Area of one pixel of face ``face`` in [m^2]."""
        axes = [a for a in range(3) if a != face // 2]
        return float(self.spacing[axes[0]] * self.spacing[axes[1]])

    def surface_faces(self):
        """Object faces as ``(name, object index, face, index ranges, origin)`` tuples.

        Yields one entry per face of each box; ``index ranges`` are the inclusive voxel ranges of
        the face's layer of object voxels and ``origin`` the face's lower corner in [m].
        """
        for k, (sl, name) in enumerate(zip(self.object_slices, self.object_names, strict=True)):
            lo = np.array(sl[0::2])
            hi = np.array(sl[1::2])
            for f in range(6):
                axis, side = divmod(f, 2)
                a0, a1 = lo.copy(), hi.copy()
                a0[axis] = a1[axis] = hi[axis] if side else lo[axis]
                origin = lo * self.spacing
                origin = origin.astype(float)
                origin[axis] = (hi[axis] + 1 if side else lo[axis]) * self.spacing[axis]
                yield f"{name}_{FACES[f]}", k + 1, f, (a0, a1), origin


#: Relative size of a voxel below which a box face counts as lying on a voxel face.
SNAP_TOLERANCE = 1e-6


class SnapWarning(UserWarning):
    """A box object of the scene is not on voxel faces and is solved as the voxels it holds
    (the message names the object, both boxes and the voxel size; ``run.json`` keeps it under
    ``info["warnings"]``)."""


def snapped_objects(scene: Scene, geometry: Geometry) -> list[str]:
    """One message per box whose faces do not all lie on voxel faces: the voxelised box (the
    voxels whose centres it holds) differs from the box the scene gives.

    The message names the object, the box given, the box solved, the voxel size and the
    change of volume, so that a user can move the box or refine ``grid.shape``.
    """
    out = []
    for k, obj in enumerate(scene.objects):
        lo, hi = geometry.object_bounds(k)
        given_lo, given_hi = np.asarray(obj.min, float), np.asarray(obj.max, float)
        off = np.maximum(np.abs(lo - given_lo), np.abs(hi - given_hi)) / geometry.spacing
        if np.all(off <= SNAP_TOLERANCE):
            continue
        volume = float(np.prod(given_hi - given_lo))
        solved = float(np.prod(hi - lo))
        out.append(
            f"object[{k}] ({geometry.object_names[k]}): the box min {_point(given_lo)}, max "
            f"{_point(given_hi)} m is not on voxel faces (voxel size {_point(geometry.spacing)}"
            f" m); it is solved as min {_point(lo)}, max {_point(hi)} m, volume "
            f"{100.0 * (solved / volume - 1.0):+.1f} %: move its faces onto multiples of the "
            "voxel size or refine grid.shape")
    return out


def _point(v) -> str:
    return "(" + ", ".join(f"{float(x):.6g}" for x in v) + ")"


def build_geometry(scene: Scene) -> Geometry:
    """Voxelise the scene's objects.

    A voxel belongs to a box when its centre lies inside the box (closed bounds).

    Parameters
    ----------
    scene : Scene
    """
    shape = tuple(int(n) for n in scene.grid.shape)
    spacing = scene.grid.spacing
    centres = [(np.arange(n) + 0.5) * d for n, d in zip(shape, spacing, strict=True)]
    material = np.zeros(shape, dtype=np.int32)
    slices, names = [], []
    for k, obj in enumerate(scene.objects):
        idx = []
        for axis in range(3):
            inside = np.nonzero(
                (centres[axis] >= obj.min[axis] - 1e-12) & (centres[axis] <= obj.max[axis] + 1e-12)
            )[0]
            assert inside.size, "the parser guarantees every object covers a voxel centre"
            idx.append((int(inside[0]), int(inside[-1])))
        (i0, i1), (j0, j1), (k0, k1) = idx
        material[i0 : i1 + 1, j0 : j1 + 1, k0 : k1 + 1] = k + 1
        slices.append((i0, i1, j0, j1, k0, k1))
        names.append(obj.name or f"object{k + 1}")
    return Geometry(shape, spacing, material, tuple(slices), tuple(names))
