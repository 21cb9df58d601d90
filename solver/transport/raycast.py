"""Compiled ray casting of uncollided light through the voxels (the walk of
:mod:`solver.transport.voxelwalk`).

Each ray carries a power per band.  In every voxel it crosses it deposits exactly the power it
loses, ``P (1 - exp(-sigma_t l))``, and adds its track integral ``P (1 - exp(-sigma_t l)) /
sigma_t`` (the path-integrated power, which divided by the voxel volume is the uncollided scalar
irradiance).  A ray ends on a domain face (tallied per face pixel), on an object face (tallied
per object voxel face) or after wrapping through periodic faces until its power is spent.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from solver.transport.voxelwalk import start, step

#: Rays whose power has dropped below this fraction of their start in every band stop, and the
#: remainder is deposited where they are (keeps periodic wrapping finite, power stays exact).
CUTOFF = 1e-15
MAX_STEPS = 1_000_000


@numba.njit(cache=True)
def _box_weights(centre, extent, size, n, weights):
    """Overlap of the interval ``centre +- extent / 2`` [m] with each pixel of size ``size``
    (pixel ``i`` spans ``[i size, (i + 1) size]``; pixels below 0 and from ``n`` on lie beyond
    the face), as fractions of the extent in ``weights``; returns the first and last pixel.
    The interval is clipped to ``[-n size, 2 n size]``; a zero extent is a point."""
    lo = max(centre - 0.5 * extent, -n * size)
    hi = min(centre + 0.5 * extent, 2 * n * size)
    if extent <= 0.0 or hi <= lo:
        i = min(max(int(np.floor(centre / size)), 0), n - 1)
        weights[0] = 1.0
        return i, i
    i0 = int(np.floor(lo / size))
    i1 = max(i0, int(np.ceil(hi / size)) - 1)
    for i in range(i0, i1 + 1):
        weights[i - i0] = max(min(hi, (i + 1) * size) - max(lo, i * size), 0.0) / (hi - lo)
    return i0, i1


@numba.njit(cache=True)
def _add_face(face_x, face_y, face_z, axis, side, cell, p, weight):
    """Add ``p * weight`` (bands,) [W] to the pixel of box face (``axis``, ``side``) under
    voxel index ``cell`` (3,) (its ``axis`` entry ignored)."""
    for b in range(p.shape[0]):
        if axis == 0:
            face_x[side, b, cell[1], cell[2]] += p[b] * weight
        elif axis == 1:
            face_y[side, b, cell[0], cell[2]] += p[b] * weight
        else:
            face_z[side, b, cell[0], cell[1]] += p[b] * weight


@numba.njit(cache=True)
def _target(a, side, i, k, shape, periodic, pixel):
    """The face pixel that footprint pixel (``i``, ``k``) of face (``a``, ``side``) lands on:
    ``pixel`` (3,) is set to the voxel under it; returns that face's axis and side.  Beyond an
    edge of the face the light leaves through the neighbouring face, on its row of pixels
    along the edge (or wraps, along a periodic axis)."""
    u = 1 if a == 0 else 0
    w = 1 if a == 2 else 2
    pixel[a] = shape[a] - 1 if side else 0
    pixel[u] = i
    pixel[w] = k
    axis, face_side = a, side
    for c in (u, w):
        n_c = shape[c]
        if 0 <= pixel[c] < n_c:
            continue
        if periodic[c]:
            pixel[c] = pixel[c] % n_c
        elif axis == a:
            axis, face_side = c, (1 if pixel[c] >= n_c else 0)
            pixel[c] = 0 if face_side == 0 else n_c - 1
        else:
            pixel[c] = min(max(pixel[c], 0), n_c - 1)
    return axis, face_side


@numba.njit(cache=True)
def _splat(face_x, face_y, face_z, a, side, p, centre, extent, shape, spacing, periodic,
           material, w1, w2, pixel):
    """Spread the powers ``p`` (bands,) [W] of a ray tube leaving the box through face
    (``a``, ``side``) over the pixels its footprint covers, by area.

    ``centre`` (3,) [m] is where the ray's axis meets the face, ``extent`` (3,) [m] the
    footprint's widths along the two face axes and ``pixel`` (3,) holds, on entry, the voxel
    the ray leaves (it is then used as a buffer).  The part of the footprint beyond an edge of
    the face is light of the tube that leaves through the neighbouring face (:func:`_target`),
    so the split of a beam between two faces is that of its tubes, not of their axes.  Pixels
    in front of an object voxel get nothing (the object stands in the way): the others share
    the tube's power in proportion, and the pixel of the ray's axis takes it all when no other
    is lit."""
    u = 1 if a == 0 else 0
    w = 1 if a == 2 else 2
    own_i, own_k = pixel[u], pixel[w]
    i0, i1 = _box_weights(centre[u], extent[u], spacing[u], shape[u], w1)
    k0, k1 = _box_weights(centre[w], extent[w], spacing[w], shape[w], w2)
    total = 0.0
    for i in range(i0, i1 + 1):
        for k in range(k0, k1 + 1):
            weight = w1[i - i0] * w2[k - k0]
            if weight > 0.0:
                _target(a, side, i, k, shape, periodic, pixel)
                if material[pixel[0], pixel[1], pixel[2]] == 0:
                    total += weight
    if total <= 0.0:
        # only the pixel of the voxel the ray leaves
        axis, face_side = _target(a, side, own_i, own_k, shape, periodic, pixel)
        _add_face(face_x, face_y, face_z, axis, face_side, pixel, p, 1.0)
        return
    for i in range(i0, i1 + 1):
        for k in range(k0, k1 + 1):
            weight = w1[i - i0] * w2[k - k0]
            if weight > 0.0:
                axis, face_side = _target(a, side, i, k, shape, periodic, pixel)
                if material[pixel[0], pixel[1], pixel[2]] == 0:
                    _add_face(face_x, face_y, face_z, axis, face_side, pixel, p,
                              weight / total)


@numba.njit(cache=True)
def _trace_one(origin, direction, cell, p, spacing, sigma_t, material, periodic, deposit, track,
               moment, face_x, face_y, face_z, object_slot, object_hit, steps, t_next,
               t_delta, tube, shift, w1, w2, centre, extent, pixel):
    """Follow one ray of power ``p`` (bands,) [W] from ``origin`` in voxel ``cell`` (modified in
    place, as are ``p``, the walk buffers ``steps``, ``t_next``, ``t_delta``, the periodic
    offset ``shift`` and the splat buffers ``w1``, ``w2``, ``centre``, ``extent``,
    ``pixel``).  ``tube`` (3,) [m] is the width of
    the ray's tube along each axis where it starts (zero: a ray without a tube)."""
    nb = sigma_t.shape[0]
    for a in range(3):
        shift[a] = 0.0
    start(origin, direction, cell, spacing, steps, t_next, t_delta)
    for a in range(3):
        # a ray born on a voxel face must not step back over it
        if t_next[a] < 0.0:
            t_next[a] = 0.0
    p0 = p.copy()
    t = 0.0
    if material[cell[0], cell[1], cell[2]] != 0:
        return p
    for _ in range(MAX_STEPS):
        ci, cj, ck = cell[0], cell[1], cell[2]
        a, t_exit = step(cell, steps, t_next, t_delta)
        seg = t_exit - t
        alive = False
        tr_sum = 0.0
        for b in range(nb):
            s = sigma_t[b, ci, cj, ck]
            x = s * seg
            if x > 1e-12:
                lost = -math.expm1(-x)
                tr = p[b] * lost / s
                dep = p[b] * lost
            else:
                tr = p[b] * seg * (1.0 - 0.5 * x)
                dep = p[b] * x * (1.0 - 0.5 * x)
            deposit[b, ci, cj, ck] += dep
            track[b, ci, cj, ck] += tr
            tr_sum += tr
            p[b] -= dep
            if p[b] > CUTOFF * p0[b]:
                alive = True
        for c in range(3):
            moment[c, ci, cj, ck] += tr_sum * direction[c]
        if not alive:
            for b in range(nb):
                deposit[b, ci, cj, ck] += p[b]
                p[b] = 0.0
            return p
        t = t_exit
        nxt = cell[a]
        n_a = material.shape[a]
        if nxt < 0 or nxt >= n_a:
            if periodic[a]:
                cell[a] = nxt % n_a
                shift[a] += (n_a if nxt >= n_a else -n_a) * spacing[a]
            else:
                side = 1 if steps[a] > 0 else 0
                # the tube's footprint on the face: each of its widths carried along the ray
                # onto the face plane, ext_u = sum_q tube_q |[q = u] - [q = a] Omega_u / Omega_a|
                pixel[0], pixel[1], pixel[2] = ci, cj, ck
                if tube[0] + tube[1] + tube[2] > 0.0:
                    for c in range(3):
                        centre[c] = origin[c] + t * direction[c] - shift[c]
                        extent[c] = tube[c] + tube[a] * abs(direction[c] / direction[a])
                    _splat(face_x, face_y, face_z, a, side, p, centre, extent, material.shape,
                           spacing, periodic, material, w1, w2, pixel)
                else:
                    # a ray without a tube lands on the pixel of the voxel it leaves
                    _add_face(face_x, face_y, face_z, a, side, pixel, p, 1.0)
                for b in range(nb):
                    p[b] = 0.0
                return p
        if material[cell[0], cell[1], cell[2]] != 0:
            # the ray meets the object voxel's face that looks back along the ray
            f = 2 * a + (0 if steps[a] > 0 else 1)
            for b in range(nb):
                object_hit[f, b, object_slot[cell[0], cell[1], cell[2]]] += p[b]
                p[b] = 0.0
            return p
    for b in range(nb):
        deposit[b, cell[0], cell[1], cell[2]] += p[b]
        p[b] = 0.0
    return p


@numba.njit(cache=True, nogil=True)
def trace_rays(origins, dirs, cells, ray_power, band_power, spacing, sigma_t, material, periodic,
               entry_face, deposit, track, moment, face_x, face_y, face_z, object_slot,
               object_hit, tube):
    """Trace a bundle of rays, accumulating into one set of tally arrays.

    The kernel releases the GIL: :mod:`solver.transport.uncollided` traces contiguous chunks of
    rays on several threads at once, each into its own tallies (a serial kernel compiles in
    less than half the time of a ``parallel=True`` one).

    Parameters
    ----------
    origins : numpy.ndarray
        (R, 3) start points in [m].
    dirs : numpy.ndarray
        (R, 3) unit directions.
    cells : numpy.ndarray
        (R, 3) int64 start voxel indices (given, so rays starting on a face are unambiguous).
    ray_power : numpy.ndarray
        (R,) fraction of the band power each ray carries.
    band_power : numpy.ndarray
        (bands,) power of the bundle per band in [W].
    spacing : numpy.ndarray
        (3,) voxel edge lengths in [m].
    sigma_t : numpy.ndarray
        (bands, nx, ny, nz) extinction in [m^-1].
    material : numpy.ndarray
        (nx, ny, nz) int32, 0 for medium.
    periodic : numpy.ndarray
        (3,) bool: axis wraps.
    entry_face : int
        Box face the rays start on (beams), or -1 (point sources, which never start in an
        object).
    deposit, track : numpy.ndarray
        (bands, nx, ny, nz) outputs: power removed in [W], track integral in [W m].
    moment : numpy.ndarray
        (3, nx, ny, nz) output: band-summed track integral times direction, [W m].
    face_x, face_y, face_z : numpy.ndarray
        (2, bands, n1, n2) outputs: power arriving at each domain face pixel from inside, [W].
    object_slot : numpy.ndarray
        (nx, ny, nz) int64: the index of each object voxel in ``object_hit`` (-1 in the
        medium).
    object_hit : numpy.ndarray
        (6, bands, object voxels) output: power arriving on each face of each object voxel,
        [W].
    tube : numpy.ndarray
        (3,) [m] width along each axis of the tube of light each ray stands for where it
        starts (a beam's sub-pixel; zero along the entry axis), or zeros.  A ray that leaves
        the box spreads its power over the face pixels its tube's footprint covers, by area:
        the footprint of the oblique tubes of a regular grid of beam rays tiles the face, so
        face maps are free of the stripes that counting ray hits per pixel gives.
    """
    nb = band_power.shape[0]
    p = np.empty(nb)
    cell = np.empty(3, dtype=np.int64)
    steps = np.empty(3, dtype=np.int64)
    t_next = np.empty(3)
    t_delta = np.empty(3)
    shift = np.empty(3)
    # a footprint, clipped to three face widths, covers at most 3 n + 2 pixels along an axis
    span = 3 * max(material.shape[0], material.shape[1], material.shape[2]) + 3
    w1 = np.empty(span)
    w2 = np.empty(span)
    centre = np.empty(3)
    extent = np.empty(3)
    pixel = np.empty(3, dtype=np.int64)
    for r in range(origins.shape[0]):
        for b in range(nb):
            p[b] = ray_power[r] * band_power[b]
        i, j, k = cells[r, 0], cells[r, 1], cells[r, 2]
        if material[i, j, k] != 0:
            # a beam ray born where an object touches its entry face lands on that face
            for b in range(nb):
                object_hit[entry_face, b, object_slot[i, j, k]] += p[b]
            continue
        cell[0], cell[1], cell[2] = i, j, k
        _trace_one(origins[r], dirs[r], cell, p, spacing, sigma_t, material, periodic,
                   deposit, track, moment, face_x, face_y, face_z, object_slot, object_hit,
                   steps, t_next, t_delta, tube, shift, w1, w2, centre, extent, pixel)
