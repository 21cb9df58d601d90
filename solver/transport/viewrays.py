"""Compiled camera rays: the march of :mod:`solver.render` through the voxels.

Every pixel's ray walks the voxels with the shared walk of :mod:`solver.transport.voxelwalk`,
collecting the source toward the camera (gathered multiple scattering, inelastic emission,
single scattering of the uncollided light sampled along the path) attenuated back to the camera,
and the exitance of the Lambertian surface it ends on.  The arrays are cell-major with the band
(and direction) axis last; :mod:`solver.render` documents the terms and builds the inputs.
The march is compiled with numpy's floating-point error model (no check before each division,
which keeps the band loops free of branches); each of its divisions is guarded against a zero
divisor.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from solver.transport.fastexp import fast_exp
from solver.transport.voxelwalk import start, step

#: Face kinds of the camera rays: light leaves, wraps around, or is re-emitted by a wall.
VACUUM, PERIODIC, WALL = 0, 1, 2
#: Rays stop once their transmittance is below this in every band.
MIN_TRANSMITTANCE = 1e-7
_MAX_STEPS = 200_000
#: Rays a thread of :func:`march_rays` takes at a time.
RAY_BLOCK = 64


@numba.njit(cache=True, error_model="numpy", inline="always")
def _phase(table: np.ndarray, k: int, cosine: float) -> float:
    """Phase function k at a scattering-angle cosine, from its table on psi = pi u^2 [sr^-1]."""
    cosine = min(1.0, max(-1.0, cosine))
    u = math.sqrt(math.acos(cosine) / math.pi) * (table.shape[1] - 1)
    i = min(int(u), table.shape[1] - 2)
    f = u - i
    return (1.0 - f) * table[k, i] + f * table[k, i + 1]


@numba.njit(cache=True, parallel=True)
def nearest_direction(directions, table, out):
    """Index into ``table`` (T, 3) of the unit vector nearest each of ``directions`` (n, 3):
    the largest dot product, the first of equal ones; into ``out`` (n,) int64."""
    for n in numba.prange(directions.shape[0]):
        best = -np.inf
        index = 0
        for m in range(table.shape[0]):
            dot = (directions[n, 0] * table[m, 0] + directions[n, 1] * table[m, 1]
                   + directions[n, 2] * table[m, 2])
            if dot > best:
                best = dot
                index = m
        out[n] = index


@numba.njit(cache=True)
def _shadow_tau(origin, direction, length, cell, spacing, material, c, face_kind, target_face,
                tau, steps, t_next, t_delta):
    """Optical depth tau (bands,) from ``origin`` in voxel ``cell`` along unit ``direction``
    over ``length`` [m] (a point source) or, with ``target_face`` >= 0, until the path leaves
    the box through that face (a beam).  Returns False when the light is blocked: by an object,
    or by leaving through another non-periodic face.  ``cell`` and the walk buffers are
    overwritten."""
    tau[:] = 0.0
    start(origin, direction, cell, spacing, steps, t_next, t_delta)
    t = 0.0
    for _ in range(_MAX_STEPS):
        i, j, k = cell[0], cell[1], cell[2]
        a, t_exit = step(cell, steps, t_next, t_delta)
        end = t_exit >= length
        seg = (length if end else t_exit) - t
        for b in range(tau.shape[0]):
            tau[b] += c[i, j, k, b] * seg
        if end:
            return True
        t = t_exit
        n = material.shape[a]
        if cell[a] < 0 or cell[a] >= n:
            face = 2 * a + (1 if steps[a] > 0 else 0)
            if face_kind[face] != PERIODIC:
                return face == target_face
            cell[a] = 0 if cell[a] >= n else n - 1
        if material[cell[0], cell[1], cell[2]] != 0:
            return False
        if tau.min() > 50.0:
            return False
    return False


@numba.njit(cache=True, parallel=True)
def source_transmission(point_pos, beam_dir, beam_face, spacing, material, c_unc, face_kind,
                        kappa, visible):
    """The uncollided light of every source at every voxel corner (node), for the camera's
    single scattering: ``kappa`` (sources, nx + 1, ny + 1, nz + 1, bands), the mean extinction
    [m^-1] along the path from the source (a point source, then the beams: back to the face
    they enter) to the node, and ``visible`` (same without bands), 1 where the light gets there
    and 0 where an object or a non-periodic face stops it.  Filled in place."""
    nx, ny, nz = material.shape
    n_points = point_pos.shape[0]
    n_sources = n_points + beam_dir.shape[0]
    size = (nx * spacing[0], ny * spacing[1], nz * spacing[2])
    shape = (nx, ny, nz)
    for index in numba.prange((nx + 1) * (ny + 1) * (nz + 1)):
        k = index % (nz + 1)
        j = (index // (nz + 1)) % (ny + 1)
        i = index // ((nz + 1) * (ny + 1))
        node = np.array([i * spacing[0], j * spacing[1], k * spacing[2]])
        back = np.empty(3)
        x = np.empty(3)
        cell = np.empty(3, dtype=np.int64)
        steps = np.empty(3, dtype=np.int64)
        t_next = np.empty(3)
        t_delta = np.empty(3)
        tau = np.empty(c_unc.shape[3])
        for s in range(n_sources):
            visible[s, i, j, k] = 0.0
            kappa[s, i, j, k, :] = 0.0
            target = -1
            if s < n_points:
                for e in range(3):
                    back[e] = point_pos[s, e] - node[e]
                length = math.sqrt(back[0] ** 2 + back[1] ** 2 + back[2] ** 2)
            else:
                q = s - n_points
                target = beam_face[q]
                for e in range(3):
                    back[e] = -beam_dir[q, e]
                axis = target // 2
                plane = size[axis] if target % 2 == 1 else 0.0
                length = (plane - node[axis]) / back[axis] if back[axis] != 0.0 else 0.0
            if length <= 0.0:
                # the point source itself, or on the entry face of a beam
                visible[s, i, j, k] = 1.0
                continue
            if target < 0:
                for e in range(3):
                    back[e] /= length
            for e in range(3):
                # a corner is in the voxel the path from it runs through first
                x[e] = node[e] + 1e-9 * spacing[e] * back[e]
                cell[e] = min(max(int(math.floor(x[e] / spacing[e])), 0), shape[e] - 1)
            if material[cell[0], cell[1], cell[2]] != 0:
                continue
            if _shadow_tau(x, back, np.inf if target >= 0 else length, cell, spacing, material,
                           c_unc, face_kind, target, tau, steps, t_next, t_delta):
                visible[s, i, j, k] = 1.0
                for b in range(tau.shape[0]):
                    kappa[s, i, j, k, b] = tau[b] / length


@numba.njit(cache=True, error_model="numpy", inline="always")
def _single(x, i, j, k, v, spacing, b_k, phase_table, point_pos, point_power, beam_dir,
            beam_face, beam_irradiance, kappa, visible, box, weights, corners, phase, kap, out):
    """Single scattering of the uncollided light toward unit ``v`` at point ``x`` (3,) [m] in
    voxel (i, j, k), out (bands,) in [W m^-3 sr^-1].  The uncollided light's attenuation is
    exp(-kappa r) with the visible share and ``kappa`` interpolated trilinearly from the voxel
    corners (visible corners only) and r the exact distance to the source (for a beam, back
    to its entry face): exact in a homogeneous medium, and smooth across shadow edges.
    ``weights`` (8,), ``corners`` (8, 3) int64, ``phase`` (components,) and ``kap`` (bands,)
    are scratch."""
    nb = out.shape[0]
    out[:] = 0.0
    ncomp = b_k.shape[0]
    n_points = point_pos.shape[0]
    for e in range(3):
        u = x[e] / spacing[e]
        n = kappa.shape[1 + e] - 1
        lo = min(max(int(math.floor(u)), 0), n - 1)
        f = min(max(u - lo, 0.0), 1.0)
        for c in range(8):
            bit = (c >> (2 - e)) & 1
            corners[c, e] = lo + bit
            w = f if bit else 1.0 - f
            weights[c] = w if e == 0 else weights[c] * w
    for s in range(n_points + beam_dir.shape[0]):
        share = 0.0
        for c in range(8):
            share += weights[c] * visible[s, corners[c, 0], corners[c, 1], corners[c, 2]]
        if share <= 0.0:
            continue
        if s < n_points:
            rx, ry, rz = x[0] - point_pos[s, 0], x[1] - point_pos[s, 1], x[2] - point_pos[s, 2]
            r = math.sqrt(rx * rx + ry * ry + rz * rz)
            if r == 0.0:
                continue
            cosine = (rx * v[0] + ry * v[1] + rz * v[2]) / r
            geometric = 1.0 / (4.0 * math.pi * r * r)
        else:
            q = s - n_points
            axis = beam_face[q] // 2
            plane = box[axis] if beam_face[q] % 2 == 1 else 0.0
            r = (plane - x[axis]) / -beam_dir[q, axis]
            cosine = beam_dir[q, 0] * v[0] + beam_dir[q, 1] * v[1] + beam_dir[q, 2] * v[2]
            geometric = 1.0
        for q in range(ncomp):
            phase[q] = _phase(phase_table, q, cosine)
        kap[:] = 0.0
        for c in range(8):
            ii, jj, kk = corners[c, 0], corners[c, 1], corners[c, 2]
            w = weights[c] * visible[s, ii, jj, kk]
            if w > 0.0:
                for b in range(nb):
                    kap[b] += w * kappa[s, ii, jj, kk, b]
        depth = max(r, 0.0) / share
        for b in range(nb):
            kap[b] = fast_exp(-kap[b] * depth)
        for b in range(nb):
            power = point_power[s, b] if s < n_points else beam_irradiance[s - n_points, b]
            scale = power * geometric * share * kap[b]
            for q in range(ncomp):
                out[b] += b_k[q, i, j, k, b] * phase[q] * scale


@numba.njit(cache=True, error_model="numpy")
def _add_wall(wall, face, a, cell, x, spacing, n, transmittance, out):
    """Add the radiance exitance / pi of Lambertian box face ``face`` (normal axis ``a``) at
    the hit point ``x`` [m] of a ray in voxel ``cell``, interpolated bilinearly between the
    centres of the face pixels (held at the edge ones beyond them), attenuated by
    ``transmittance`` (bands,)."""
    u_axis = 1 if a == 0 else 0
    v_axis = 1 if a == 2 else 2
    lo = np.empty(2, dtype=np.int64)
    hi = np.empty(2, dtype=np.int64)
    f = np.empty(2)
    for q in range(2):
        e = u_axis if q == 0 else v_axis
        # the position within the (possibly wrapped) cell, in pixel units from pixel centres
        local = x[e] / spacing[e] - math.floor(x[e] / spacing[e])
        u = cell[e] + min(max(local, 0.0), 1.0) - 0.5
        i0 = int(math.floor(u))
        if i0 < 0:
            lo[q], hi[q], f[q] = 0, 0, 0.0
        elif i0 >= n[e] - 1:
            lo[q], hi[q], f[q] = n[e] - 1, n[e] - 1, 0.0
        else:
            lo[q], hi[q], f[q] = i0, i0 + 1, u - i0
    for b in range(out.shape[0]):
        value = ((1.0 - f[0]) * ((1.0 - f[1]) * wall[face, lo[0], lo[1], b]
                                 + f[1] * wall[face, lo[0], hi[1], b])
                 + f[0] * ((1.0 - f[1]) * wall[face, hi[0], lo[1], b]
                           + f[1] * wall[face, hi[0], hi[1], b]))
        out[b] += transmittance[b] * value / math.pi


@numba.njit(cache=True)
def _entry(o, d, size, face_kind):
    """Ray parameters where the ray along d from o enters and leaves the box [0, size] [m];
    periodic axes do not bound it (the layer is infinite along them)."""
    t0, t1 = -np.inf, np.inf
    for a in range(3):
        if face_kind[2 * a] == PERIODIC:
            continue
        if d[a] != 0.0:
            ta = (0.0 - o[a]) / d[a]
            tb = (size[a] - o[a]) / d[a]
            t0 = max(t0, min(ta, tb))
            t1 = min(t1, max(ta, tb))
        elif o[a] < 0.0 or o[a] > size[a]:
            return np.inf, -np.inf
    return max(t0, 0.0), t1


@numba.njit(cache=True, error_model="numpy")
def _march_one(o, d, pix, spacing, material, c, kappa, visible, gather, b_gather, b_single,
               psi, emission, phase_table, point_pos, point_power, beam_dir, beam_face,
               beam_irradiance, face_kind, wall, object_exitance, use, out):
    """Radiance (bands,) reaching the camera at ``o`` along the ray of pixel ``pix`` (travel
    direction -d), added to ``out`` [W m^-2 sr^-1]."""
    nx, ny, nz = material.shape
    nb = out.shape[0]
    size = np.array([nx * spacing[0], ny * spacing[1], nz * spacing[2]])
    t_in, t_out = _entry(o, d, size, face_kind)
    if t_in >= t_out:
        return
    cell = np.empty(3, dtype=np.int64)
    n = (nx, ny, nz)
    steps = np.zeros(3, dtype=np.int64)
    t_next = np.empty(3)
    t_delta = np.empty(3)
    nudge = min(t_out - t_in, 1.0) * 1e-9
    for a in range(3):
        unwrapped = int(math.floor((o[a] + (t_in + nudge) * d[a]) / spacing[a]))
        if face_kind[2 * a] != PERIODIC:
            unwrapped = min(max(unwrapped, 0), n[a] - 1)
        cell[a] = unwrapped
    start(o, d, cell, spacing, steps, t_next, t_delta)
    for a in range(3):
        cell[a] = cell[a] % n[a]
    if material[cell[0], cell[1], cell[2]] != 0:
        return
    transmittance = np.ones(nb)
    crossing = np.empty(nb)
    halfway = np.empty(nb)
    along = np.empty(nb)
    between = np.empty(nb)
    source = np.empty(nb)
    single = np.empty(nb)
    v = -d
    x = np.empty(3)
    weights = np.empty(8)
    corners = np.empty((8, 3), dtype=np.int64)
    phase = np.empty(b_single.shape[0])
    kap = np.empty(nb)
    has_sources = point_pos.shape[0] + beam_dir.shape[0] > 0
    t = t_in
    for _ in range(_MAX_STEPS):
        i, j, k = cell[0], cell[1], cell[2]
        a, t_exit = step(cell, steps, t_next, t_delta)
        seg = max(t_exit - t, 0.0)
        source[:] = 0.0
        if use[2]:
            for b in range(nb):
                source[b] += emission[i, j, k, b]
        if use[0]:
            for q in range(b_gather.shape[0]):
                for b in range(nb):
                    acc = 0.0
                    for m in range(gather.shape[2]):
                        acc += gather[q, pix, m] * psi[i, j, k, b, m]
                    source[b] += b_gather[q, i, j, k, b] * acc
        for b in range(nb):
            # the transmittance to the voxel's middle and across it
            half = fast_exp(-0.5 * c[i, j, k, b] * seg)
            halfway[b] = half
            crossing[b] = half * half
        for b in range(nb):
            if source[b] != 0.0:
                ct = c[i, j, k, b] * seg
                path = seg if ct < 1e-9 else (1.0 - crossing[b]) / c[i, j, k, b]
                out[b] += transmittance[b] * source[b] * path
        if use[1] and seg > 0.0 and has_sources and b_single[:, i, j, k, :].max() > 0.0:
            pieces = 1
            for s in range(point_pos.shape[0]):
                tm = t + 0.5 * seg
                ex = o[0] + tm * d[0] - point_pos[s, 0]
                ey = o[1] + tm * d[1] - point_pos[s, 1]
                ez = o[2] + tm * d[2] - point_pos[s, 2]
                r = max(math.sqrt(ex * ex + ey * ey + ez * ez) - 0.5 * seg, 1e-6 * seg)
                pieces = max(pieces, min(64, int(math.ceil(4.0 * seg / r))))
            h = seg / pieces
            for b in range(nb):
                # attenuation from the voxel's entry to the first sample, then per sample
                first = (halfway[b] if pieces == 1
                         else fast_exp(-c[i, j, k, b] * 0.5 * h))
                along[b] = transmittance[b] * first
                between[b] = first * first
            for p in range(pieces):
                ts = t + (p + 0.5) * h
                for e in range(3):
                    x[e] = o[e] + ts * d[e]
                _single(x, i, j, k, v, spacing, b_single, phase_table, point_pos, point_power,
                        beam_dir, beam_face, beam_irradiance, kappa, visible, size, weights,
                        corners, phase, kap, single)
                for b in range(nb):
                    out[b] += along[b] * single[b] * h
                    along[b] *= between[b]
        for b in range(nb):
            transmittance[b] *= crossing[b]
        if transmittance.max() < MIN_TRANSMITTANCE:
            return
        t = t_exit
        if cell[a] < 0 or cell[a] >= n[a]:
            face = 2 * a + (1 if steps[a] > 0 else 0)
            kind = face_kind[face]
            if kind == PERIODIC:
                cell[a] = 0 if cell[a] >= n[a] else n[a] - 1
            else:
                if kind == WALL and use[3]:
                    cell[a] = min(max(cell[a], 0), n[a] - 1)
                    for e in range(3):
                        x[e] = o[e] + t_exit * d[e]
                    _add_wall(wall, face, a, cell, x, spacing, n, transmittance, out)
                return
        if material[cell[0], cell[1], cell[2]] != 0:
            if use[3]:
                face = 2 * a + (0 if steps[a] > 0 else 1)
                for b in range(nb):
                    out[b] += (transmittance[b]
                               * object_exitance[face, cell[0], cell[1], cell[2], b] / math.pi)
            return


@numba.njit(cache=True, parallel=True, error_model="numpy")
def march_rays(o, dirs, spacing, material, c, kappa, visible, gather, b_gather, b_single, psi,
               emission, phase_table, point_pos, point_power, beam_dir, beam_face,
               beam_irradiance, face_kind, wall, object_exitance, use, out):
    """Every pixel's ray into ``out`` (pixels, bands) in [W m^-2 sr^-1].

    Parameters
    ----------
    o : numpy.ndarray
        (3,) camera position in [m].
    dirs : numpy.ndarray
        (pixels, 3) unit directions into the scene.
    spacing : numpy.ndarray
        (3,) voxel edge lengths in [m].
    material : numpy.ndarray
        (nx, ny, nz) int32, 0 for medium.
    c : numpy.ndarray
        (nx, ny, nz, bands) extinction along the view ray [m^-1].
    kappa, visible : numpy.ndarray
        The uncollided light at the voxel corners (:func:`source_transmission`).
    gather : numpy.ndarray
        (components, pixels, N) weights times phase cell means toward each view direction
        (a dummy with ``use[0]`` False: the multiple term is then part of ``emission``).
    b_gather, b_single : numpy.ndarray
        (components, nx, ny, nz, bands) scattering of the collided and of the uncollided light.
    psi : numpy.ndarray
        (nx, ny, nz, bands, N) collided radiance [W m^-2 sr^-1] (a dummy when not gathered).
    emission : numpy.ndarray
        (nx, ny, nz, bands) volume source toward the camera, constant in each voxel
        [W m^-3 sr^-1] (inelastic emission, and the multiple term where it is taken per voxel).
    phase_table : numpy.ndarray
        (components, nodes) phase function of first scattering on psi = pi u^2 [sr^-1].
    point_pos, point_power : numpy.ndarray
        (P, 3) positions [m] and (P, bands) powers [W] of point sources.
    beam_dir, beam_face, beam_irradiance : numpy.ndarray
        (B, 3) travel directions, (B,) entry faces and (B, bands) irradiances [W m^-2] of beams.
    face_kind : numpy.ndarray
        (6,) ``VACUUM``, ``PERIODIC`` or ``WALL`` per box face.
    wall : numpy.ndarray
        (6, n1max, n2max, bands) exitance of the Lambertian box faces [W m^-2].
    object_exitance : numpy.ndarray
        (6, nx, ny, nz, bands) exitance of every object voxel face [W m^-2].
    use : numpy.ndarray
        (4,) bool: the multiple term gathered per pixel, the single term, the volume source
        (``emission``), the surfaces.
    out : numpy.ndarray
        (pixels, bands) output, added to.
    """
    n_rays = dirs.shape[0]
    n_blocks = (n_rays + RAY_BLOCK - 1) // RAY_BLOCK
    stride = _coprime_stride(n_blocks)
    for q in numba.prange(n_blocks):
        # each thread's share of q spread over the whole image: rays near a lamp cost more
        block = (q * stride) % n_blocks
        for pix in range(block * RAY_BLOCK, min(n_rays, (block + 1) * RAY_BLOCK)):
            _march_one(o, dirs[pix], pix, spacing, material, c, kappa, visible, gather,
                       b_gather, b_single, psi, emission, phase_table, point_pos, point_power,
                       beam_dir, beam_face, beam_irradiance, face_kind, wall, object_exitance,
                       use, out[pix])


@numba.njit(cache=True, parallel=True)
def gather_voxels(radiance, rows, scale, out):
    """The collided radiance gathered toward the camera in every voxel, added to ``out``.

    Parameters
    ----------
    radiance : numpy.ndarray
        (bands, N, nx, ny, nz) collided radiance [W m^-2 sr^-1], in any memory order.
    rows : numpy.ndarray
        (nx * ny * nz, N) gather weights of each voxel's view direction (weights times the
        phase function's cell means) [sr sr^-1], voxels in C order.
    scale : numpy.ndarray
        (nx, ny, nz, bands) scattering coefficient of the gathered light [m^-1].
    out : numpy.ndarray
        (nx, ny, nz, bands) volume source toward the camera [W m^-3 sr^-1], added to.
    """
    nb, n, nx, ny, nz = radiance.shape
    for i in numba.prange(nx):
        for j in range(ny):
            for k in range(nz):
                v = (i * ny + j) * nz + k
                for b in range(nb):
                    acc = 0.0
                    for m in range(n):
                        acc += radiance[b, m, i, j, k] * rows[v, m]
                    out[i, j, k, b] += scale[i, j, k, b] * acc


@numba.njit(cache=True)
def _coprime_stride(n):
    """A stride near 0.618 n with no common factor with n (q -> q stride mod n permutes)."""
    stride = max(int(0.618 * n), 1)
    while True:
        a, b = stride, n
        while b:
            a, b = b, a % b
        if a == 1:
            return stride
        stride += 1
