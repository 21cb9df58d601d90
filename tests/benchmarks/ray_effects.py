"""Ray effects on a floor under a lamp: steps in the rendered floor a closed form does not have.

Run from the repository root::

    python -m tests.benchmarks.ray_effects              # 25^3 voxels, default directions
    python -m tests.benchmarks.ray_effects --shape 50 --set quadrature.directions=302

A point lamp 0.7 m above a Lambertian floor (reflectance 0.5) in thin isotropic water
(a = 0.05, b = 0.2 m^-1) in a 1 m box with vacuum sides, solved at the settings a user gets; the
camera looks straight down from just under the top (fov 50 degrees, 200 x 200 pixels) and the
``surfaces`` term is rendered (the floor's radiance, attenuated to the camera).  Along the row,
the column and both diagonals through the point under the lamp, printed: the largest relative
step between neighbouring pixels, that of the closed form of the direct light alone
(rho / pi P cos / (4 pi d^2) exp(-c d) exp(-c t)), and the largest difference of the two
(the images issue asks for at most 2 %); and the floor's radiance over the closed form
under the lamp and beside it.  The script prints figures; it never fails.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

import solver
from solver.render import make_camera, pixel_directions, render
from tests.benchmarks.harness import add_scene_options, print_header, settings

A, B, RHO, LAMP, EYE = 0.05, 0.2, 0.5, (0.5, 0.5, 0.7), (0.5, 0.5, 0.99)


def floor_steps(shape: int = 25, values: dict | None = None, pixels: int = 200) -> dict:
    """Solve and render the lamp over the floor (module notes); returns the result, and per
    line ``(largest step, closed form's, largest difference)`` and the floor over the direct
    light under the lamp and 0.1 m beside it."""
    scene = solver.Scene.from_dict({
        "grid": {"size": [1.0, 1.0, 1.0], "shape": [shape] * 3},
        "spectrum": {"wavelengths": [550.0], "width": 10.0},
        "medium": {"model": "custom", "absorption": A, "scattering": B,
                   "phase": {"type": "isotropic"}},
        "source": [{"type": "point", "position": list(LAMP), "power": 1.0}],
        "boundary": {"z-": {"type": "lambertian", "reflectance": RHO}},
    }).with_values(values or {})
    result = solver.solve(scene, radiance=True)
    camera = make_camera(result, position=list(EYE), look_at=[0.5, 0.5, 0.0],
                         up=[0.0, 1.0, 0.0], fov=50.0, resolution=[pixels] * 2)
    image = render(result, camera, terms=("surfaces",)).radiance[0]
    dirs = pixel_directions(camera)
    eye, lamp = np.asarray(EYE), np.asarray(LAMP)
    t = -eye[2] / dirs[..., 2]
    d = np.linalg.norm(eye + t[..., None] * dirs - lamp, axis=-1)
    exact = (RHO / np.pi / (4.0 * np.pi * d * d) * (lamp[2] / d) * np.exp(-(A + B) * d)
             * np.exp(-(A + B) * t))
    n = pixels // 2
    out: dict = {"result": result, "lines": {}}
    for name, ours, ref in (("row", image[n], exact[n]), ("column", image[:, n], exact[:, n]),
                            ("diagonal", np.diag(image), np.diag(exact)),
                            ("antidiagonal", np.diag(image[:, ::-1]), np.diag(exact[:, ::-1]))):
        s_ours, s_ref = ours[1:] / ours[:-1] - 1.0, ref[1:] / ref[:-1] - 1.0
        out["lines"][name] = (float(np.abs(s_ours).max()), float(np.abs(s_ref).max()),
                              float(np.abs(s_ours - s_ref).max()))
    ratio = image / exact
    out["under"] = float(ratio[n, n])
    out["beside"] = float(ratio[n, n + int(0.1 / 0.92 * pixels)])
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--shape", type=int, default=25)
    parser.add_argument("--pixels", type=int, default=200)
    add_scene_options(parser)
    args = parser.parse_args(argv)
    print_header()
    found = floor_steps(args.shape, settings(args), args.pixels)
    info = found["result"].info
    print(f"\n{args.shape}^3 voxels, {info['directions']} directions, peak "
          f"{info['peak']['mode']}, scheme {info['scheme']}")
    for name, (ours, ref, beyond) in found["lines"].items():
        print(f"  {name:12s} largest step {100 * ours:5.2f} %, closed form {100 * ref:5.2f} %, "
              f"beyond it {100 * beyond:5.2f} %")
    print(f"  floor over the direct light: under the lamp {found['under']:.3f}, 0.1 m beside "
          f"it {found['beside']:.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
