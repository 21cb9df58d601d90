"""Camera images of saved runs: ``cordis render`` and the image pair of the demo.

The camera is the run's (its scene's ``[camera]``) with any of the given options overriding it.
The image is the radiance per band rendered by :func:`solver.render.render` from the run folder
alone, turned into colour by :mod:`cordisviz.color`.  Multiply scattered light needs
``radiance.vti`` (a run saved with radiance).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from pathlib import Path

from cordisviz.color import save_png
from solver import Result, load
from solver.render import TERMS, SpectralImage, make_camera, save_spectral
from solver.render import render as render_image


def render(
    outdir: str | Path | Result,
    output: str | Path,
    *,
    position: Sequence[float] | None = None,
    look_at: Sequence[float] | None = None,
    up: Sequence[float] | None = None,
    fov: float | None = None,
    resolution: Sequence[int] | None = None,
    exposure: float = 0.0,
    tone: str = "clip",
    white_balance: bool = True,
    terms: Sequence[str] = TERMS,
    spectral: str | Path | None = None,
    progress=None,
) -> SpectralImage:
    """Render a saved run from a camera into a PNG.

    Parameters
    ----------
    outdir : str or pathlib.Path or Result
        Output folder of a run (or the loaded run).
    output : str or pathlib.Path
        PNG file to write.
    position, look_at, up : sequence of float, optional
        Eye position and point looked at in [m], up vector (default: the scene's camera).
    fov : float, optional
        Vertical field of view in [degrees].
    resolution : sequence of int, optional
        Image (width, height) in [pixels].
    exposure : float
        Exposure correction in [EV] (0: the 99th-percentile luminance maps to white).
    tone : str
        Tone map: ``"clip"`` or ``"reinhard"``.
    white_balance : bool
        Render a flat spectrum as neutral (else XYZ is taken as D65-relative).
    terms : sequence of str
        Light to include (``solver.render.TERMS``).
    spectral : str or pathlib.Path, optional
        Also write the radiance per band, ``.npy`` or ``.vti``.
    progress : callable, optional
        ``progress(done, total, text)`` as the rays are marched
        (:class:`cordisviz.progress.ProgressBar`).

    Returns
    -------
    SpectralImage
        The rendered radiance, [W m^-2 sr^-1] per band.

    Raises
    ------
    ValueError
        For camera values or terms that cannot be used, or a run without its scene.

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> import solver
    >>> from cordisviz import render
    >>> scene = solver.Scene.from_dict({
    ...     "grid": {"size": [1.0, 1.0, 1.0], "shape": [4, 4, 4]},
    ...     "spectrum": {"wavelengths": [450.0, 550.0, 650.0]},
    ...     "medium": {"absorption": 0.5, "scattering": 1.0},
    ...     "source": [{"type": "point", "position": [0.5, 0.5, 0.5], "power": 1.0}],
    ... })
    >>> out = solver.solve(scene, radiance=True).save(tempfile.mkdtemp())
    >>> image = render(out, Path(out) / "view.png", fov=40.0, resolution=(16, 12))
    >>> image.radiance.shape, (Path(out) / "view.png").is_file()
    ((3, 12, 16), True)
    """
    result = outdir if isinstance(outdir, Result) else load(outdir)
    camera = make_camera(result, position=position, look_at=look_at, up=up, fov=fov,
                         resolution=resolution)
    image = render_image(result, camera, terms=list(terms), progress=progress)
    if spectral is not None:
        save_spectral(image, spectral)
    save_png(image, output, exposure=exposure, operator=tone, white_balance=white_balance)
    return image


def render_pair(
    elastic: Result,
    inelastic: Result,
    *,
    resolution: tuple[int, int] | None = None,
    quiet: bool = False,
) -> tuple[SpectralImage, SpectralImage]:
    """Render both runs from their camera with every light term.

    Parameters
    ----------
    elastic, inelastic : Result
        The two runs, with radiance.
    resolution : tuple of int, optional
        Image (width, height) in [pixels] (default: the scene camera's).
    quiet : bool
        No progress lines.

    Returns
    -------
    tuple of SpectralImage
        The inelastic and the elastic image, radiance in [W m^-2 sr^-1] per band.
    """
    images = []
    for name, result in (("inelastic", inelastic), ("elastic", elastic)):
        start = time.perf_counter()
        camera = make_camera(result, resolution=resolution)
        images.append(render_image(result, camera))
        if not quiet:
            width, height = camera.resolution
            seconds = time.perf_counter() - start
            print(f"rendering {name} {width}x{height}: done ({seconds:.1f} s)", flush=True)
    return images[0], images[1]
