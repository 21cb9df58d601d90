"""An unbiased reference image of a scene: Mitsuba 3's volumetric path tracer, one band at a time.

The scene is built from a CORDIS :class:`solver.Scene` in the band asked for, as a renderer
nobody here wrote sees it:

- the box is a participating medium (homogeneous: ``custom`` media with a number or one value
  per band for ``absorption`` and ``scattering``; Henyey-Greenstein or isotropic phase
  function) behind index-matched (``null``) faces;
- ``vacuum`` faces let light out and the camera see in; ``lambertian`` faces are diffuse
  one-sided rectangles facing into the box (the medium on their inner side);
- box objects are diffuse cubes inside the medium;
- isotropic point sources are Mitsuba ``point`` emitters of intensity P / (4 pi) [W sr^-1];
- the camera is a pinhole (``perspective``, the vertical field of view), one box-filtered
  pixel per CORDIS pixel, image row 0 at the top.

Mitsuba's radiance is then in [W m^-2 sr^-1] of the band, the units of ``solver.render``.
Periodic faces, beams, tabulated phase functions and inhomogeneous media are not translated
(:class:`NotImplementedError`).  Needs ``pip install mitsuba`` and, for its ``llvm`` variants,
Debian ``libllvm19`` (LLVM 14 and 15 crash it); ``scalar_mono`` works without it, slowly.

Run from the repository root::

    python -m tests.reference.mitsuba_render --band 560 --spp 4096 -o reference_560.npy
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

import solver
from solver.scene import Scene

#: Variant tried first; ``scalar_mono`` where the LLVM one cannot load.
VARIANTS = ("llvm_ad_mono", "scalar_mono")


def _mitsuba():
    import mitsuba as mi

    for variant in VARIANTS:
        try:
            mi.set_variant(variant)
            return mi
        except (ImportError, AttributeError, RuntimeError):
            continue
    raise RuntimeError(f"none of the Mitsuba variants {VARIANTS} loads")


def _band_value(value, band: int) -> float:
    arr = np.atleast_1d(np.asarray(value, dtype=float))
    if arr.ndim != 1:
        raise NotImplementedError("voxel fields are not translated (homogeneous media only)")
    return float(arr[band] if arr.size > 1 else arr[0])


def _face_transform(mi, face: str):
    """Mitsuba's ``rectangle`` ([-1, 1]^2 at z = 0, normal +z) onto a face of the unit box,
    normal pointing out of the box for open faces (``outward``) or into it for walls."""
    T = mi.ScalarTransform4f
    axis, side = face[0], face[1]
    offset = {"x": [1.0 if side == "+" else 0.0, 0.5, 0.5],
              "y": [0.5, 1.0 if side == "+" else 0.0, 0.5],
              "z": [0.5, 0.5, 1.0 if side == "+" else 0.0]}[axis]
    # rotations taking +z to the outward normal of each face
    rotation = {"x-": ([0, 1, 0], -90.0), "x+": ([0, 1, 0], 90.0),
                "y-": ([1, 0, 0], 90.0), "y+": ([1, 0, 0], -90.0),
                "z-": ([1, 0, 0], 180.0), "z+": ([1, 0, 0], 0.0)}[face]
    return offset, rotation, T


def mitsuba_scene(scene: Scene, band: int, *, spp: int, max_depth: int = 1024) -> dict:
    """The Mitsuba scene dictionary of ``scene`` in band ``band`` (see the module notes)."""
    mi = _mitsuba()
    size = np.asarray(scene.grid.size, dtype=float)
    medium = scene.medium
    if medium.model != "custom":
        raise NotImplementedError(f"medium model {medium.model!r} is not translated")
    kind = type(medium.phase).__name__
    if kind == "HenyeyGreenstein":
        phase = {"type": "hg", "g": float(medium.phase.g)}
    elif kind == "Isotropic":
        phase = {"type": "isotropic"}
    else:
        raise NotImplementedError(f"phase function {kind} is not translated")
    a = _band_value(medium.absorption, band)
    b = _band_value(medium.scattering, band)
    T = mi.ScalarTransform4f
    world = T().scale(size.tolist())
    out: dict = {
        "type": "scene",
        "integrator": {"type": "volpath", "max_depth": max_depth, "rr_depth": 64},
        "water": {"type": "homogeneous", "sigma_t": a + b,
                  "albedo": b / (a + b) if a + b > 0 else 0.0, "phase": phase,
                  "sample_emitters": True},
    }
    water = {"type": "ref", "id": "water"}
    for face in ("x-", "x+", "y-", "y+", "z-", "z+"):
        bc = scene.boundary[face]
        kind = type(bc).__name__.lower()
        offset, (axis, angle), _ = _face_transform(mi, face)
        outward = T().translate(offset).rotate(axis, angle).scale([0.5, 0.5, 1.0])
        if kind == "vacuum":
            out[f"face_{face}"] = {"type": "rectangle", "to_world": world @ outward,
                                   "bsdf": {"type": "null"}, "interior": water}
        elif kind == "lambertian":
            inward = outward @ T().rotate([1, 0, 0], 180.0)
            out[f"face_{face}"] = {
                "type": "rectangle", "to_world": world @ inward, "exterior": water,
                "bsdf": {"type": "diffuse",
                         "reflectance": {"type": "uniform",
                                         "value": _band_value(bc.reflectance, band)}}}
        else:
            raise NotImplementedError(f"boundary {face}: {kind} is not translated")
    for k, obj in enumerate(scene.objects):
        lo, hi = np.asarray(obj.min, float), np.asarray(obj.max, float)
        out[f"object_{k}"] = {
            "type": "cube", "exterior": water,
            "to_world": T().translate((0.5 * (lo + hi)).tolist()).scale((0.5 * (hi - lo)).tolist()),
            "bsdf": {"type": "diffuse",
                     "reflectance": {"type": "uniform",
                                     "value": _band_value(obj.reflectance, band)}}}
    for k, src in enumerate(scene.sources):
        if type(src).__name__ != "PointSource":
            raise NotImplementedError(f"source[{k}]: only point sources are translated")
        power = _band_value(src.power, band)
        out[f"lamp_{k}"] = {"type": "point", "position": [float(v) for v in src.position],
                            "intensity": {"type": "uniform", "value": power / (4.0 * np.pi)}}
    cam = scene.camera
    width, height = (int(v) for v in cam.resolution)
    out["camera"] = {
        "type": "perspective", "fov": float(cam.fov), "fov_axis": "y",
        "to_world": T().look_at(origin=[float(v) for v in cam.position],
                                target=[float(v) for v in cam.look_at],
                                up=[float(v) for v in cam.up]),
        "film": {"type": "hdrfilm", "width": width, "height": height,
                 "rfilter": {"type": "box"}, "pixel_format": "luminance"},
        "sampler": {"type": "independent", "sample_count": spp},
    }
    return out


def render_reference(scene: Scene, band: int, *, spp: int = 1024, seed: int = 0,
                     passes: int = 1) -> np.ndarray:
    """Mitsuba's radiance image of ``scene`` in band ``band``, (height, width) in
    [W m^-2 sr^-1]: the mean of ``passes`` independent renders of ``spp`` samples per pixel."""
    mi = _mitsuba()
    loaded = mi.load_dict(mitsuba_scene(scene, band, spp=spp))
    total = None
    for k in range(passes):
        image = np.array(mi.render(loaded, seed=seed + k), dtype=float)[..., 0]
        total = image if total is None else total + image
    return total / passes


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scene", default=str(solver.data_path("scenes", "turbid_cube.toml")))
    parser.add_argument("--band", type=float, default=560.0, help="band centre [nm]")
    parser.add_argument("--spp", type=int, default=1024)
    parser.add_argument("--passes", type=int, default=1)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("-o", "--output", type=Path, required=True, help=".npy to write")
    args = parser.parse_args(argv)
    scene = Scene.from_toml(args.scene)
    centres = np.asarray(scene.spectrum.wavelengths)
    band = int(np.argmin(np.abs(centres - args.band)))
    t0 = time.perf_counter()
    image = render_reference(scene, band, spp=args.spp, seed=args.seed, passes=args.passes)
    np.save(args.output, image)
    print(f"band {centres[band]:g} nm, {args.spp} x {args.passes} spp, "
          f"{time.perf_counter() - t0:.1f} s, mean radiance {image.mean():.4e} W m^-2 sr^-1")
    return 0


if __name__ == "__main__":
    sys.exit(main())
