"""Text tables of runs for the terminal: the energy balance per band and a comparison of runs."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from solver import Result
from solver.fields import BALANCE_FIELDS


def aligned(rows: Sequence[Sequence[str]], *, indent: str = "") -> list[str]:
    """Rows of cells as lines, every column right-aligned to its widest cell."""
    widths = [max(len(row[i]) for row in rows) for i in range(len(rows[0]))]
    return [indent + "  ".join(t.rjust(w) for t, w in zip(row, widths, strict=True))
            for row in rows]


def ratio(numerator: float, denominator: float) -> str:
    """``numerator / denominator`` in ``.2e``, or ``-`` when the denominator is zero."""
    return f"{numerator / denominator:.2e}" if denominator != 0 else "-"


def format_balance(result: Result) -> str:
    """Energy balance per band as a text table, with totals over the spectrum.

    Parameters
    ----------
    result : Result

    Returns
    -------
    str
        Columns: band centre [nm]; emitted, inelastic in (when any), absorbed by the medium,
        absorbed by surfaces and escaped power [W]; residual relative to the power put in.
    """
    zero = np.zeros(result.nbands)
    columns = ("emitted", "inelastic_in", "absorbed_medium", "absorbed_surfaces", "escaped",
               "residual")
    column = {k: np.asarray(result.balance.get(k, zero), dtype=float) for k in columns}
    shown = ["emitted", "absorbed_medium", "absorbed_surfaces", "escaped"]
    if np.any(column["inelastic_in"] != 0):
        shown.insert(1, "inelastic_in")
    put_in = column["emitted"] + column["inelastic_in"]
    header = ["band [nm]"] + [f"{n} [{BALANCE_FIELDS[n].unit}]" for n in shown]
    header += ["residual/input"]
    rows = []
    for band, wavelength in enumerate(result.wavelengths):
        cells = [f"{wavelength:g}"] + [f"{column[n][band]:.6e}" for n in shown]
        rows.append(cells + [ratio(column["residual"][band], put_in[band])])
    total = ["total"] + [f"{column[n].sum():.6e}" for n in shown]
    rows.append(total + [ratio(column["residual"].sum(), put_in.sum())])
    head, *lines = aligned([header, *rows])
    rule = "-" * len(head)
    table = "\n".join([head, rule, *lines[:-1], rule, lines[-1]])
    table += "\n" + format_convergence(result)
    errors = format_errors(result)
    return table if errors is None else table + "\n\n" + errors


def format_convergence(result: Result) -> str:
    """One line on the iteration of every band: converged or not, sweeps, largest residual.

    Parameters
    ----------
    result : Result
        A solve's result (``info["bands"]`` with ``converged``, ``iterations``, ``residual``).

    Returns
    -------
    str
        ``converged: all 16 bands (...)`` or ``2 of 16 bands did not converge: 440, 460 nm
        (...)``; ``convergence: not recorded`` for runs saved before it was recorded.
    """
    bands = [b for b in result.info.get("bands", []) if "converged" in b]
    if not bands:
        return "convergence: not recorded"
    worst = max(b["residual"] for b in bands)
    sweeps = f"{min(b['iterations'] for b in bands)}-{max(b['iterations'] for b in bands)}"
    detail = f"largest residual {worst:.2e}, {sweeps} sweeps per band"
    short = [b for b in bands if not b["converged"]]
    if not short:
        return f"converged: all {len(bands)} bands ({detail})"
    names = ", ".join(f"{b['wavelength_nm']:g}" for b in short)
    return f"{len(short)} of {len(bands)} bands did not converge: {names} nm ({detail})"


def format_errors(result: Result) -> str | None:
    """The estimated discretisation errors (``solve(..., error_estimate=True)``) per band and
    quantity as a text table, relative to the power put in; None without an estimate."""
    record = result.info.get("error_estimate")
    if not record:
        return None
    names = [n for n in record["quantities"] if f"error_{n}" in result.balance]
    put_in = (np.asarray(result.balance["emitted"], dtype=float)
              + np.asarray(result.balance.get("inelastic_in", 0.0), dtype=float))
    header = ["band [nm]"] + [f"±{n}" for n in names]
    rows = []
    for band, wavelength in enumerate(result.wavelengths):
        rows.append([f"{wavelength:g}"] + [
            ratio(float(result.balance[f"error_{n}"][band]), float(put_in[band]))
            for n in names])
    parts = []
    for part in ("angular", "spatial"):
        entry = record.get(part, {})
        if "left_out" in entry:
            parts.append(f"{part}: left out ({entry['left_out']})")
        elif entry:
            parts.append(f"{part}: {entry['directions']} directions, grid {entry['shape']}")
    head, *lines = aligned([header, *rows])
    title = "estimated discretisation error / power put in (" + "; ".join(parts) + ")"
    return "\n".join([title, head, "-" * len(head), *lines])


def format_comparison(title: str, wavelengths: np.ndarray, a: np.ndarray, b: np.ndarray) -> str:
    """Per-band values of runs A and B, B - A and (B - A) / A, with a total row.

    Parameters
    ----------
    title : str
        Quantity and unit, e.g. ``absorbed [W]``.
    wavelengths : numpy.ndarray
        Band centres, shape (bands,), in [nm].
    a, b : numpy.ndarray
        Values per band, shape (bands,).
    """
    header = [title, "A", "B", "B - A", "(B - A)/A"]
    rows = [
        [f"{w:g} nm", f"{x:.6e}", f"{y:.6e}", f"{y - x:+.6e}", ratio(y - x, x)]
        for w, x, y in zip(wavelengths, a, b, strict=True)
    ]
    sa, sb = float(np.sum(a)), float(np.sum(b))
    rows.append(["total", f"{sa:.6e}", f"{sb:.6e}", f"{sb - sa:+.6e}", ratio(sb - sa, sa)])
    return "\n".join(aligned([header, *rows]))
