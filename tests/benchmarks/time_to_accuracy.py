"""Time to an rms block error of 5 % and 2 %: CORDIS, the camera Monte Carlo and Mitsuba 3.

Run from the repository root, with a reference image of ``python -m tests.reference.camera_mc``
(its own standard error per block is taken out of the errors in quadrature)::

    python -m tests.benchmarks.time_to_accuracy --reference-mc refs/mc_560.npy --budget 600 \
        --keep refs/mitsuba     # Mitsuba's passes, for image_accuracy --reference

Both renderers render the same scene and band (``datasets/scenes/turbid_cube.toml`` at its
camera, 560 nm) in one run, one after the other, each after a warm-up that compiles its kernels:
:mod:`tests.reference.camera_mc` in steps (``--spp`` camera paths per pixel, ``--batches`` of
``--photons`` photons; another seed than the reference's), Mitsuba's volumetric path tracer
(:mod:`tests.reference.mitsuba_render`) in passes of ``--mitsuba-spp`` samples per pixel, the
image being the mean of the passes so far.  After each step or pass the rms over the 20 x 20-pixel
blocks of the relative difference to the reference is
e = sqrt(max(mean(rel^2) - mean(se_ref^2), 0)); printed for each renderer: the wall time (and
samples) at which e first falls below 5 % and 2 %, or the e reached within ``--budget``
seconds.  First, CORDIS itself: for each ``--cordis`` setting (``defaults``: the scene's
``[quadrature]`` keys at their defaults, as in :mod:`tests.benchmarks.image_accuracy`, or
``KEY=VALUE,KEY=VALUE`` scene keys on top of them; default: the defaults and
``quadrature.accuracy=high``) the scene solved with its radiance kept (all its bands, as
``cordis run --save-radiance`` does) and rendered once after a warm-up render, with its wall
time and e and the largest block difference.  The figures depend on the machine's load
(printed first); the script never fails.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

import solver
from tests.benchmarks.harness import parse_setting, print_header
from tests.benchmarks.image_accuracy import DEFAULTS
from tests.reference import camera_mc as mc

TARGETS = (0.05, 0.02)


def rms_error(image: np.ndarray, reference: mc.McImage) -> float:
    """The rms relative block error of ``image`` against ``reference``, its noise removed."""
    ref = mc.block_means(reference.radiance)
    rel = mc.block_means(image) / ref - 1.0
    return float(np.sqrt(max(np.mean(rel ** 2) - np.mean((reference.block_se / ref) ** 2), 0.0)))


def run(name: str, step, reference: mc.McImage, budget: float) -> None:
    """Call ``step()`` (returns the image so far and a text of its samples) until the error is
    below the last target or ``budget`` [s] has passed, and print when each target was met."""
    t0 = time.perf_counter()
    reached: dict[float, str] = {}
    while True:
        image, samples = step()
        elapsed = time.perf_counter() - t0
        error = rms_error(image, reference)
        for target in TARGETS:
            if error <= target and target not in reached:
                reached[target] = f"{elapsed:.1f} s ({samples})"
        if len(reached) == len(TARGETS) or elapsed > budget:
            break
    print(f"\n{name}: after {elapsed:.1f} s ({samples}) rms block error {100 * error:.2f} %, "
          f"load average {os.getloadavg()[0]:.1f}")
    for target in TARGETS:
        print(f"  to {100 * target:.0f} %: {reached.get(target, f'not within {budget:.0f} s')}")


def cordis(scene: solver.Scene, band: int, setting: str, reference: mc.McImage) -> None:
    """Solve and render ``scene`` with ``setting`` (module notes) and print time and error."""
    from solver.render import render

    values = dict(DEFAULTS) if setting == "defaults" else {
        **DEFAULTS, **dict(parse_setting(pair) for pair in setting.split(","))}
    t0 = time.perf_counter()
    result = solver.solve(scene.with_values(values), radiance=True)
    t_solve = time.perf_counter() - t0
    render(result)                               # warm-up (compiles the camera rays)
    t0 = time.perf_counter()
    image = render(result).radiance[band]
    t_render = time.perf_counter() - t0
    rel = mc.block_means(image) / mc.block_means(reference.radiance) - 1.0
    print(f"\nCORDIS, {setting} ({result.info['directions']} directions, "
          f"{result.nbands} bands, thin voxels {result.info['thin_voxels']}): solve "
          f"{t_solve:.1f} s + render {t_render:.2f} s = {t_solve + t_render:.1f} s, rms block "
          f"error {100 * rms_error(image, reference):.2f} % (largest block "
          f"{100 * np.abs(rel).max():.1f} %), load average {os.getloadavg()[0]:.1f}")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scene", default=str(solver.data_path("scenes", "turbid_cube.toml")))
    parser.add_argument("--band", type=float, default=560.0, help="band centre [nm]")
    parser.add_argument("--reference-mc", type=Path, required=True,
                        help="image of tests.reference.camera_mc (.npy, with its .blocks.npy)")
    parser.add_argument("--budget", type=float, default=600.0, help="seconds per renderer")
    parser.add_argument("--mitsuba-budget", type=float, help="seconds for Mitsuba (--budget)")
    parser.add_argument("--spp", type=int, default=4, help="camera paths per pixel per step")
    parser.add_argument("--batches", type=int, default=16, help="photon batches per step")
    parser.add_argument("--photons", type=int, default=1 << 16, help="photons per batch")
    parser.add_argument("--mitsuba-spp", type=int, default=256, help="samples per pixel per pass")
    parser.add_argument("--skip-mitsuba", action="store_true")
    parser.add_argument("--cordis", nargs="*", default=["defaults", "quadrature.accuracy=high"],
                        help="settings CORDIS is timed at (none: skip it)")
    parser.add_argument("--keep", type=Path, help="folder to keep Mitsuba's passes in (.npy)")
    args = parser.parse_args(argv)
    print_header(load=" ".join(f"{v:.1f}" for v in os.getloadavg()))
    scene = solver.Scene.from_toml(args.scene)
    band = int(np.argmin(np.abs(np.asarray(scene.spectrum.wavelengths) - args.band)))
    reference = mc.load(args.reference_mc)
    print(f"scene {args.scene}, band {scene.spectrum.wavelengths[band]:g} nm, reference "
          f"{args.reference_mc} (block standard error rms "
          f"{100 * np.sqrt(np.mean(reference.block_stderr() ** 2)):.2f} %)")

    for setting in args.cordis:
        cordis(scene, band, setting, reference)
    arrays = mc.band_scene(scene, band)
    mc.render_mc(mc.band_scene(scene.with_values({"camera.resolution": [40, 40]}), band),
                 spp=2, batches=2, photons=64)
    ours = mc.Reference(arrays, seed=12345, spp=args.spp, batches=args.batches,
                        photons=args.photons)

    def ours_step():
        ours.add()
        image = ours.image()
        return image.radiance, f"{image.samples} spp, {image.photons:.2e} photons"

    run("camera Monte Carlo", ours_step, reference, args.budget)
    if args.skip_mitsuba:
        return 0
    from tests.reference.mitsuba_render import render_reference

    render_reference(scene.with_values({"camera.resolution": [40, 40]}), band, spp=1)
    total, passes = None, 0

    def mitsuba_step():
        nonlocal total, passes
        image = render_reference(scene, band, spp=args.mitsuba_spp, seed=7000 + passes)
        if args.keep:
            args.keep.mkdir(parents=True, exist_ok=True)
            np.save(args.keep / f"pass{passes}.npy", image)
        total = image if total is None else total + image
        passes += 1
        return total / passes, f"{passes} x {args.mitsuba_spp} spp"

    run("Mitsuba 3 volpath", mitsuba_step, reference,
        args.budget if args.mitsuba_budget is None else args.mitsuba_budget)
    return 0


if __name__ == "__main__":
    sys.exit(main())
