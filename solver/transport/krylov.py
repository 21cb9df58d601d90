"""Restarted GMRES for a batch of independent systems solved in lockstep.

Each band of a batch has its own system ``(I - K_b) x_b = r_b``, its own Arnoldi basis and
Hessenberg matrix; one application of the batched operator advances every band at once.  A band
whose residual has dropped below its tolerance stops: its next basis vector is zero, so the
operator leaves it at zero and its solution no longer changes.

The basis is stored in the working precision of the sweeps (float32 in single precision, half
the memory of a float64 basis); the dot products and norms that build the Hessenberg matrices
accumulate in float64 (compiled kernels below, run on row blocks by
:mod:`solver.transport.threads`).
"""

from __future__ import annotations

import numba
import numpy as np

from solver.transport.threads import run_blocks

#: Rows of the state per block of the compiled products: a block of ``w`` stays in cache while
#: every basis vector streams past it once.
BLOCK = 2048


@numba.njit(nogil=True, cache=True)
def _project_bands(lo, hi, basis, count, w):
    nb = w.shape[1]
    out = np.zeros((count, nb))
    acc = np.zeros(nb)
    for start in range(lo, hi, BLOCK):
        stop = min(hi, start + BLOCK)
        for i in range(count):
            acc[:] = 0.0
            for u in range(start, stop):
                for b in range(nb):
                    acc[b] += np.float64(basis[i, u, b]) * np.float64(w[u, b])
            for b in range(nb):
                out[i, b] += acc[b]
    return out


@numba.njit(nogil=True, cache=True, fastmath={"reassoc", "contract"})
def _project_rows(lo, hi, basis, count, w):
    out = np.zeros((count, 1))
    for start in range(lo, hi, BLOCK):
        stop = min(hi, start + BLOCK)
        for i in range(count):
            acc = 0.0
            for u in range(start, stop):
                acc += np.float64(basis[i, u]) * np.float64(w[u])
            out[i, 0] += acc
    return out


def project(basis: np.ndarray, count: int, w: np.ndarray) -> np.ndarray:
    """Dot products of ``w`` (unknowns, bands) with the first ``count`` vectors of ``basis``
    (restart + 1, unknowns, bands), per band, accumulated in float64: (count, bands)."""
    if w.shape[1] == 1:
        parts = run_blocks(_project_rows, w.shape[0], (basis[..., 0], count, w[:, 0]))
    else:
        parts = run_blocks(_project_bands, w.shape[0], (basis, count, w))
    return np.sum(parts, axis=0)


@numba.njit(nogil=True, cache=True)
def _subtract_bands(lo, hi, basis, count, c, w):
    nb = w.shape[1]
    acc = np.zeros(nb)
    for u in range(lo, hi):
        for i in range(count):
            for b in range(nb):
                w[u, b] -= c[i, b] * basis[i, u, b]
        for b in range(nb):
            acc[b] += np.float64(w[u, b]) * np.float64(w[u, b])
    return acc


@numba.njit(nogil=True, cache=True, fastmath={"reassoc", "contract"})
def _subtract_rows(lo, hi, basis, count, c, w):
    acc = 0.0
    for start in range(lo, hi, BLOCK):
        stop = min(hi, start + BLOCK)
        for i in range(count):
            ci = c[i]
            for u in range(start, stop):
                w[u] -= ci * basis[i, u]
        for u in range(start, stop):
            acc += np.float64(w[u]) * np.float64(w[u])
    return np.array([acc])


def subtract(basis: np.ndarray, count: int, c: np.ndarray, w: np.ndarray) -> np.ndarray:
    """``w -= sum_i c_i v_i`` per band, in place (``c`` (count, bands) in the type of ``w``);
    returns ``|w|^2`` per band, accumulated in float64."""
    if w.shape[1] == 1:
        parts = run_blocks(_subtract_rows, w.shape[0],
                           (basis[..., 0], count, np.ascontiguousarray(c[:, 0]), w[:, 0]))
    else:
        parts = run_blocks(_subtract_bands, w.shape[0], (basis, count, c, w))
    return np.sum(parts, axis=0)


@numba.njit(nogil=True, cache=True)
def _difference_squares(lo, hi, a, b, subtract):
    nb = a.shape[1]
    acc = np.zeros(nb)
    for u in range(lo, hi):
        for k in range(nb):
            d = np.float64(a[u, k])
            if subtract:
                d -= np.float64(b[u, k])
            acc[k] += d * d
    return acc


@numba.njit(nogil=True, cache=True, fastmath={"reassoc", "contract"})
def _difference_squares_rows(lo, hi, a, b, subtract):
    acc = 0.0
    for u in range(lo, hi):
        d = np.float64(a[u])
        if subtract:
            d -= np.float64(b[u])
        acc += d * d
    return np.array([acc])


def difference_norms(a: np.ndarray, b: np.ndarray | None) -> np.ndarray:
    """Euclidean norm of each column of ``a - b`` (``a`` when ``b`` is None), arrays
    (unknowns, bands), accumulated in float64: (bands,)."""
    subtract = b is not None
    b = a if b is None else b
    if a.shape[1] == 1:
        parts = run_blocks(_difference_squares_rows, a.shape[0], (a[:, 0], b[:, 0], subtract))
    else:
        parts = run_blocks(_difference_squares, a.shape[0], (a, b, subtract))
    return np.sqrt(np.sum(parts, axis=0))


def norms(x: np.ndarray) -> np.ndarray:
    """Euclidean norm of each column of ``x`` (unknowns, bands), accumulated in float64."""
    return difference_norms(x, None)


@numba.njit(nogil=True, cache=True)
def _combine_bands(lo, hi, basis, count, y, x):
    nb = x.shape[1]
    for u in range(lo, hi):
        for i in range(count):
            for b in range(nb):
                x[u, b] += y[i, b] * basis[i, u, b]


@numba.njit(nogil=True, cache=True)
def _combine_rows(lo, hi, basis, count, y, x):
    for start in range(lo, hi, BLOCK):
        stop = min(hi, start + BLOCK)
        for i in range(count):
            yi = y[i]
            for u in range(start, stop):
                x[u] += yi * basis[i, u]


def combine(basis: np.ndarray, count: int, y: np.ndarray, x: np.ndarray) -> None:
    """``x += sum_i y_i v_i`` per band, in place (``y`` (count, bands) float64)."""
    if x.shape[1] == 1:
        run_blocks(_combine_rows, x.shape[0],
                   (basis[..., 0], count, np.ascontiguousarray(y[:, 0]), x[:, 0]))
    else:
        run_blocks(_combine_bands, x.shape[0], (basis, count, y, x))


@numba.njit(nogil=True, cache=True)
def _scaled_difference(lo, hi, a, b, inv, out):
    nb = a.shape[1]
    for u in range(lo, hi):
        for k in range(nb):
            out[u, k] = (a[u, k] - b[u, k]) * inv[k]


def scaled_difference(a, b, scale, out):
    """``out = (a - b) / scale`` per band (0 where ``scale`` is 0), cast to the type of
    ``out``; returns ``out``."""
    scale = np.asarray(scale, dtype=np.float64)
    inv = np.where(scale > 0, 1.0 / np.where(scale > 0, scale, 1.0), 0.0)
    run_blocks(_scaled_difference, a.shape[0], (a, b, inv, out))
    return out


@numba.njit(nogil=True, cache=True)
def _add_scaled(lo, hi, x, d, scale):
    nb = x.shape[1]
    for u in range(lo, hi):
        for k in range(nb):
            x[u, k] += d[u, k] * scale[k]


def add_scaled(x, d, scale):
    """``x += d * scale`` per band, in place, in the type of ``x``."""
    run_blocks(_add_scaled, x.shape[0], (x, d, np.asarray(scale, dtype=np.float64)))


@numba.njit(nogil=True, cache=True)
def _scale_columns(lo, hi, x, factor, out):
    nb = x.shape[1]
    for u in range(lo, hi):
        for k in range(nb):
            out[u, k] = x[u, k] * factor[k]


def scale_columns(x: np.ndarray, factor: np.ndarray, out: np.ndarray) -> np.ndarray:
    """``out = x * factor`` per band (``factor`` (bands,) float64), cast to the type of
    ``out``; ``out`` may be ``x``."""
    run_blocks(_scale_columns, x.shape[0], (x, np.asarray(factor, dtype=np.float64), out))
    return out


def _precondition(preconditioners, v: np.ndarray) -> np.ndarray:
    """``M_b^-1 v_b`` for every band that has a preconditioner (a copy; ``v`` is left alone)."""
    if preconditioners is None:
        return v
    out = v.copy()
    for b, apply in enumerate(preconditioners):
        if apply is not None:
            out[:, b] = apply(v[:, b])
    return out


def gmres(matvec, rhs: np.ndarray, *, tolerance: np.ndarray, max_iterations: int,
          restart: int, preconditioners=None, callback=None, out: np.ndarray | None = None,
          basis: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Restarted, right-preconditioned GMRES for ``A x_b = rhs_b`` on every band, from x = 0.

    Classical Gram-Schmidt (one pass over the whole basis per iteration); the caller checks the
    true residual afterwards.

    Parameters
    ----------
    matvec : callable
        ``(v, out)``: writes ``A v`` into ``out``, arrays (unknowns, bands), band by band.
    rhs : numpy.ndarray
        (unknowns, bands) right-hand sides; their type is the type of the basis.
    tolerance : numpy.ndarray
        (bands,) stop a band when ``|rhs_b - A x_b| <= tolerance_b |rhs_b|``.
    max_iterations : int
        Operator applications allowed.
    restart : int
        Krylov basis size before a restart.
    preconditioners : list of callable or None, optional
        Per band, ``v_b -> M_b^-1 v_b`` on a band's state (unknowns,), or None: GMRES then
        solves ``A M^-1 u = rhs`` and returns ``x = M^-1 u``.  Default: none.
    callback : callable, optional
        Called with the (bands,) relative residuals after each iteration (NaN for bands that
        have stopped).
    out : numpy.ndarray, optional
        (unknowns, bands) buffer for the solution (overwritten).
    basis : numpy.ndarray, optional
        (restart + 1, unknowns, bands) buffer for the basis, in the type of ``rhs``.

    Returns
    -------
    x : numpy.ndarray
        (unknowns, bands) solutions, in the type of ``rhs``.
    iterations : numpy.ndarray
        (bands,) operator applications each band took part in.
    """
    rows, nb = rhs.shape
    dtype = rhs.dtype
    x = np.empty_like(rhs) if out is None else out
    x.fill(0.0)
    b_norm = norms(rhs)
    active = b_norm > 0
    used = np.zeros(nb, dtype=np.int64)
    total = 0
    if basis is None:
        basis = np.empty((restart + 1, rows, nb), dtype=dtype)
    r = rhs
    beta = b_norm.copy()
    while np.any(active) and total < max_iterations:
        scale = np.where(active, 1.0 / np.where(active, beta, 1.0), 0.0)
        scale_columns(r, scale, basis[0])
        h = np.zeros((restart + 1, restart, nb))
        cs = np.zeros((restart, nb))
        sn = np.zeros((restart, nb))
        e = np.zeros((restart + 1, nb))
        e[0] = np.where(active, beta, 0.0)
        steps = np.zeros(nb, dtype=np.int64)
        running = active.copy()
        for j in range(restart):
            w = basis[j + 1]
            matvec(_precondition(preconditioners, basis[j]), w)
            total += 1
            used += running
            c = project(basis, j + 1, w)
            c[:, ~running] = 0.0
            w_norm = np.sqrt(np.maximum(subtract(basis, j + 1, c.astype(dtype), w), 0.0))
            h[: j + 1, j] = c
            h[j + 1, j] = w_norm
            inv = np.where(running & (w_norm > 0), 1.0 / np.where(w_norm > 0, w_norm, 1.0), 0.0)
            scale_columns(w, inv, w)
            for i in range(j):
                t = cs[i] * h[i, j] + sn[i] * h[i + 1, j]
                h[i + 1, j] = -sn[i] * h[i, j] + cs[i] * h[i + 1, j]
                h[i, j] = t
            denom = np.hypot(h[j, j], h[j + 1, j])
            safe = np.where(denom == 0, 1.0, denom)
            cs[j] = np.where(denom == 0, 1.0, h[j, j] / safe)
            sn[j] = np.where(denom == 0, 0.0, h[j + 1, j] / safe)
            h[j, j] = cs[j] * h[j, j] + sn[j] * h[j + 1, j]
            h[j + 1, j] = 0.0
            e[j + 1] = -sn[j] * e[j]
            e[j] = cs[j] * e[j]
            steps[running] = j + 1
            res = np.abs(e[j + 1]) / np.where(b_norm > 0, b_norm, 1.0)
            if callback is not None:
                callback(np.where(running, res, np.nan))
            running &= ~((res <= tolerance) | (w_norm == 0))
            if not np.any(running) or total >= max_iterations:
                break
        y = np.zeros((restart, nb))
        for b in np.nonzero(active)[0]:
            k = steps[b]
            if k:
                y[:k, b] = np.linalg.lstsq(np.triu(h[:k, :k, b]), e[:k, b], rcond=None)[0]
        k = int(steps.max())
        if preconditioners is None:
            combine(basis, k, y[:k], x)
        else:
            update = np.zeros_like(x)
            combine(basis, k, y[:k], update)
            x += _precondition(preconditioners, update)
        converged = active & ~running & (np.abs(e[steps, np.arange(nb)]) <= tolerance * b_norm)
        active &= ~converged
        if not np.any(active) or total >= max_iterations:
            break
        # restart the bands still running from their true residual
        r = np.empty_like(rhs)
        matvec(x, r)
        np.subtract(rhs, r, out=r)
        total += 1
        used += active
        beta = norms(r)
        active &= beta > tolerance * b_norm
    return x, used
