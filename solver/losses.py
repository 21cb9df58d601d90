"""Closed, lossless bands: scenes whose light has no way to leave, refused before a solve.

Steady transport needs a loss: light leaves through a vacuum face, is absorbed by the medium
(or removed by Raman scattering), or is absorbed by a surface that reflects less than all of
it.  A band with light in it and none of these has no steady solution (the radiance grows
without bound), and the iteration would only run out of sweeps; such a scene is refused with
the reasons, before anything large is allocated.
"""

from __future__ import annotations

import numpy as np

from solver.faces import FACES
from solver.problem import Problem
from solver.scene import PointSource, SceneError


def check_losses(problem: Problem) -> None:
    """Refuse a scene where some band can lose no light at all.

    Parameters
    ----------
    problem : Problem

    Raises
    ------
    SceneError
        Naming the first such band with light in it and why: no vacuum face, no absorption
        (nor Raman) in any voxel, every reflecting face and object of reflectance 1.
    """
    scene = problem.scene
    nb = problem.nbands
    lossy = np.zeros(nb, dtype=bool)
    faces = []
    for name in FACES:
        boundary = scene.boundary[name]
        if boundary.type == "vacuum":
            return
        if boundary.type == "periodic":
            faces.append(f'"{name}" periodic')
            continue
        reflectance = np.broadcast_to(np.asarray(boundary.reflectance, dtype=float), (nb,))
        lossy |= reflectance < 1.0
        faces.append(f'"{name}" {boundary.type} of reflectance 1')
    for obj in scene.objects:
        lossy |= np.broadcast_to(np.asarray(obj.reflectance, dtype=float), (nb,)) < 1.0
    medium = problem.geometry.medium
    extinction_loss = problem.absorption + problem.inelastic.raman_field
    lossy |= np.any(extinction_loss[:, medium] > 0.0, axis=1) if medium.any() else False
    # a band without light has the zero solution
    lit = np.zeros(nb, dtype=bool)
    for source in scene.sources:
        given = source.power if isinstance(source, PointSource) else source.irradiance
        lit |= np.broadcast_to(np.asarray(given, dtype=float), (nb,)) > 0.0
    closed = np.nonzero(~lossy & lit)[0]
    if closed.size == 0:
        return
    band = int(closed[0])
    wavelength = float(scene.spectrum.wavelengths[band])
    objects = " and every object reflects all of it" if scene.objects else ""
    raise SceneError(
        f"boundary: the scene is closed and lossless at {wavelength:g} nm"
        f"{f' (and {closed.size - 1} more bands)' if closed.size > 1 else ''}: no face is "
        f"vacuum ({', '.join(faces)}), the medium absorbs nothing{objects}, so light can "
        f"never leave and no steady solution exists; make a face vacuum, give a face or "
        f"object a reflectance below 1, or give the medium some absorption")
