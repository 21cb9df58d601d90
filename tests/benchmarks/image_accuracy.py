"""Camera images at the settings a user gets against unbiased renderers (Mitsuba 3, and the
camera Monte Carlo of :mod:`tests.reference.camera_mc`).

Run from the repository root (Mitsuba: ``pip install mitsuba``; its LLVM variant needs Debian
``libllvm19``)::

    python -m tests.benchmarks.image_accuracy --passes 6 --spp 2048 --keep refs/
    python -m tests.benchmarks.image_accuracy --reference refs/*.npy   # reuse the passes
    python -m tests.benchmarks.image_accuracy --reference-mc refs/mc_560.npy --passes 0
    python -m tests.benchmarks.image_accuracy --reference-mc refs/mc_560.npy --passes 0 \
        --figure datasets/gallery/render_vs_reference.png

The scene is ``datasets/scenes/turbid_cube.toml`` (the seed-like scene: HG 0.9 water in a 1 m
box, a lamp near the top, Lambertian floor and back wall, a box on the floor, the camera
outside the open front face) with its ``[quadrature]`` keys at the defaults (``--set`` changes
any), solved with the radiance kept and rendered in one band (``--band``, 560 nm) by
``solver.render.render``.  A Mitsuba reference is the mean of independent Mitsuba passes
(:mod:`tests.reference.mitsuba_render`; ``--passes 0`` renders none); the spread of the passes
gives its own standard error.  ``--reference-mc`` reads an image of
``python -m tests.reference.camera_mc`` with its standard error per block (:func:`load
<tests.reference.camera_mc.load>`); with both, the figures are printed against each.

Printed, over 20 x 20-pixel blocks: the rms and largest relative difference, the share of blocks
within 10 %, beside the reference's standard error; the glow core (20 x 20 pixels centred on the
lamp's image) and the column under the lamp (20-pixel windows below it); and the times of the
solve, the render (after a warm-up render) and the reference.  ``--figure`` also draws the
render beside the first reference, on one logarithmic scale, and the relative difference of
every block.  The script prints figures; it never fails.
"""

from __future__ import annotations

import argparse
import glob
import sys
import time
from pathlib import Path

import numpy as np

import solver
from solver.render import make_camera, pixel_directions, render
from tests.benchmarks.harness import add_scene_options, print_header, settings

BLOCK = 20
DEFAULTS = {"quadrature.directions": "auto", "quadrature.peak": "auto"}


def blocks(image: np.ndarray) -> np.ndarray:
    """Means over BLOCK x BLOCK pixels (the edge rows and columns left over are dropped)."""
    h, w = (n // BLOCK * BLOCK for n in image.shape)
    return image[:h, :w].reshape(h // BLOCK, BLOCK, w // BLOCK, BLOCK).mean(axis=(1, 3))


def lamp_pixel(result, scene) -> tuple[int, int]:
    """The pixel (row, column) holding the image of the scene's first point source."""
    camera = make_camera(result)
    dirs = pixel_directions(camera)
    to_lamp = np.asarray(scene.sources[0].position, float) - np.asarray(camera.position, float)
    cosines = dirs @ (to_lamp / np.linalg.norm(to_lamp))
    row, col = np.unravel_index(int(np.argmax(cosines)), cosines.shape)
    return int(row), int(col)


def window(image: np.ndarray, row: int, col: int) -> float:
    """Mean over the BLOCK x BLOCK pixels centred on (row, col), cut at the image's edges."""
    half = BLOCK // 2
    return float(image[max(row - half, 0):row + half, max(col - half, 0):col + half].mean())


def compare(ours: np.ndarray, reference: np.ndarray, stderr: np.ndarray, row: int, col: int,
            name: str) -> None:
    """Print the figures of ``ours`` against ``reference`` (both (height, width) in
    [W m^-2 sr^-1]) whose relative standard error per block is ``stderr``."""
    rel = blocks(ours) / blocks(reference) - 1.0
    core = window(ours, row, col) / window(reference, row, col) - 1.0
    under = [window(ours, r, col) / window(reference, r, col) - 1.0
             for r in range(row + BLOCK, ours.shape[0] - BLOCK // 2 + 1, BLOCK)]
    print(f"\nagainst {name}")
    print(f"reference standard error per block: rms {100 * np.sqrt(np.nanmean(stderr ** 2)):.1f} %,"
          f" largest {100 * np.nanmax(stderr):.1f} %")
    within = np.mean(np.abs(rel) <= 0.1)
    print(f"blocks {BLOCK} x {BLOCK}: rms {100 * np.sqrt(np.mean(rel ** 2)):.1f} %, largest "
          f"{100 * np.abs(rel).max():.1f} %, within 10 %: {100 * within:.0f} %")
    print(f"glow core ({BLOCK} x {BLOCK} pixels centred on the lamp's image at row {row}, "
          f"column {col}): {100 * core:+.1f} %")
    print(f"column under the lamp ({BLOCK}-pixel windows centred on column {col}, down): "
          + " ".join(f"{100 * v:+.0f}" for v in under) + " %")
    with np.printoptions(precision=2, suppress=True, linewidth=200):
        print("\nrelative difference per block:\n", rel)
        print("\nreference standard error per block:\n", stderr)


def draw(ours: np.ndarray, reference: np.ndarray, path: Path, title: str) -> None:
    """The render and the reference [W m^-2 sr^-1] on one log scale, and the relative
    difference of every BLOCK x BLOCK block [%], to ``path``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import LogNorm

    rel = 100.0 * (blocks(ours) / blocks(reference) - 1.0)
    positive = reference[reference > 0]
    norm = LogNorm(vmin=float(np.percentile(positive, 1)), vmax=float(positive.max()))
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.2), constrained_layout=True)
    for ax, image, name in ((axes[0], ours, "this render"), (axes[1], reference, "reference")):
        shown = ax.imshow(np.maximum(image, norm.vmin), norm=norm, cmap="magma")
        ax.set_title(name)
        ax.set_axis_off()
    fig.colorbar(shown, ax=axes[:2], label="radiance [W m$^{-2}$ sr$^{-1}$]", shrink=0.9)
    limit = max(10.0, float(np.abs(rel).max()))
    diff = axes[2].imshow(rel, cmap="RdBu_r", vmin=-limit, vmax=limit)
    for (i, j), value in np.ndenumerate(rel):
        axes[2].text(j, i, f"{value:.0f}", ha="center", va="center", fontsize=6)
    axes[2].set_title(f"{BLOCK} x {BLOCK}-pixel blocks: rms {np.sqrt(np.mean(rel ** 2)):.1f} %, "
                      f"largest {np.abs(rel).max():.1f} %")
    axes[2].set_axis_off()
    fig.colorbar(diff, ax=axes[2], label="render / reference - 1 [%]", shrink=0.9)
    fig.suptitle(title)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scene", default=str(solver.data_path("scenes", "turbid_cube.toml")))
    parser.add_argument("--band", type=float, default=560.0, help="band centre [nm]")
    parser.add_argument("--reference", nargs="+", help="Mitsuba passes (.npy) to reuse")
    parser.add_argument("--reference-mc", type=Path,
                        help="image of tests.reference.camera_mc (.npy, with its .blocks.npy)")
    parser.add_argument("--passes", type=int, default=4, help="Mitsuba passes (0: none)")
    parser.add_argument("--spp", type=int, default=2048, help="samples per pixel and pass")
    parser.add_argument("--keep", type=Path, help="folder to keep the rendered passes in")
    parser.add_argument("--figure", type=Path,
                        help="PNG of the render, the first reference and their block differences")
    add_scene_options(parser)
    args = parser.parse_args(argv)
    print_header()
    scene = solver.Scene.from_toml(args.scene).with_values({**DEFAULTS, **settings(args)})
    band = int(np.argmin(np.abs(np.asarray(scene.spectrum.wavelengths) - args.band)))

    t0 = time.perf_counter()
    result = solver.solve(scene, radiance=True)
    t_solve = time.perf_counter() - t0
    render(result)                                   # warm-up (compiles the camera rays)
    t0 = time.perf_counter()
    ours = render(result).radiance[band]
    t_render = time.perf_counter() - t0

    references = []
    if args.reference_mc:
        from tests.reference.camera_mc import load

        mc = load(args.reference_mc)
        references.append((f"the camera Monte Carlo {args.reference_mc}", mc.radiance,
                           mc.block_se / blocks(mc.radiance)))
    t0 = time.perf_counter()
    passes = []
    if args.reference:
        paths = sorted(p for pattern in args.reference for p in glob.glob(pattern))
        passes = [np.load(p) for p in paths]
        source = f"{len(passes)} passes read"
    elif args.passes:
        from tests.reference.mitsuba_render import render_reference

        for k in range(args.passes):
            passes.append(render_reference(scene, band, spp=args.spp, seed=1000 * (k + 1)))
            if args.keep:
                args.keep.mkdir(parents=True, exist_ok=True)
                np.save(args.keep / f"pass{k}.npy", passes[-1])
        source = f"{args.passes} passes of {args.spp} spp rendered"
    t_ref = time.perf_counter() - t0
    if passes:
        per_pass = np.stack([blocks(p) for p in passes])
        stderr = (per_pass.std(axis=0, ddof=1) / np.sqrt(len(passes)) / per_pass.mean(axis=0)
                  if len(passes) > 1 else np.full(per_pass.shape[1:], np.nan))
        references.append((f"Mitsuba 3 ({source}, {t_ref:.1f} s)", np.mean(passes, axis=0),
                           stderr))
    row, col = lamp_pixel(result, scene)
    print(f"\nscene {args.scene}, band {scene.spectrum.wavelengths[band]:g} nm, "
          f"{result.info['directions']} directions, peak {result.info['peak']['mode']}")
    print(f"solve {t_solve:.1f} s, render {t_render:.2f} s "
          f"({ours.shape[1]} x {ours.shape[0]} pixels)")
    for name, reference, stderr in references:
        compare(ours, reference, stderr, row, col, name)
    if args.figure and references:
        draw(ours, references[0][1], args.figure,
             f"{scene.spectrum.wavelengths[band]:g} nm, {result.info['directions']} directions, "
             f"peak {result.info['peak']['mode']}, thin voxels {result.info['thin_voxels']}")
    if len(references) == 2:
        rel = blocks(references[1][1]) / blocks(references[0][1]) - 1.0
        print(f"\n{references[1][0]} against {references[0][0]}: blocks rms "
              f"{100 * np.sqrt(np.mean(rel ** 2)):.1f} %, largest {100 * np.abs(rel).max():.1f} %")
    return 0


if __name__ == "__main__":
    sys.exit(main())
