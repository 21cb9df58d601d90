"""Pure sea water: absorption (Pope & Fry 1997, Smith & Baker 1981 beyond 727.5 nm), scattering
(Morel 1974), phase function.

All coefficients are band means over the band edges of the scene's spectrum, in [m^-1].
"""

from __future__ import annotations

from functools import cache

import numpy as np

from solver._data import data_path
from solver.bands import band_average, band_average_function
from solver.optics.phase import PureWater

POPE_FRY_FILE = "pure_water_absorption_pope_fry_1997.csv"
SMITH_BAKER_FILE = "pure_water_absorption_smith_baker_1981.csv"
WATER_TABLE = "pure-water a_w (Pope & Fry 1997, Smith & Baker 1981)"

#: Pure sea water scattering at 500 nm [m^-1] and its spectral exponent (Morel 1974):
#: b_w(lambda) = 0.00288 (lambda / 500 nm)^-4.32 (S = 35-38 PSU).
B_SW_500 = 0.00288
B_SW_EXPONENT = -4.32


def read_csv_table(name: str) -> dict[str, np.ndarray]:
    """Columns of a shipped CSV table under ``datasets/optics``: ``#`` header block (the
    source), one row of column names, then numbers.

    Parameters
    ----------
    name : str
        File name.

    Returns
    -------
    dict
        Column name -> values, shape (rows,).
    """
    lines = [
        line for line in data_path("optics", name).read_text().splitlines()
        if line.strip() and not line.lstrip().startswith("#")
    ]
    names = [n.strip() for n in lines[0].split(",")]
    data = np.array([[float(v) for v in line.split(",")] for line in lines[1:]])
    return {n: data[:, i] for i, n in enumerate(names)}


@cache
def pope_fry_table() -> tuple[np.ndarray, np.ndarray]:
    """Pope & Fry (1997) pure-water absorption: wavelengths [nm] and a_w [m^-1] (380-727.5 nm)."""
    table = read_csv_table(POPE_FRY_FILE)
    return table["wavelength_nm"], table["a_w_per_m"]


@cache
def water_absorption_table() -> tuple[np.ndarray, np.ndarray]:
    """Pure-water absorption over 380-800 nm: wavelengths [nm] and a_w [m^-1].

    Pope & Fry (1997) to the end of their table (727.5 nm), then Smith & Baker (1981) from
    730 nm (the next row of their 10 nm table) to 800 nm, linear in between.  Where both
    tables overlap they differ by 5 % at 720 nm (1.231 against 1.169 m^-1) and 2 % at 700 nm;
    in the blue Smith & Baker are several times higher (their values come from the diffuse
    attenuation of clear natural waters), which is why Pope & Fry are kept wherever they
    reach.
    """
    lam_pf, a_pf = pope_fry_table()
    table = read_csv_table(SMITH_BAKER_FILE)
    beyond = table["wavelength_nm"] > lam_pf[-1]
    return (np.concatenate([lam_pf, table["wavelength_nm"][beyond]]),
            np.concatenate([a_pf, table["a_w_per_m"][beyond]]))


def table_band_average(
    wavelengths: np.ndarray, values: np.ndarray, edges: np.ndarray, *, table: str
) -> np.ndarray:
    """Band means of a tabulated spectrum (piecewise linear between rows).

    Every band centre must lie within the table; a band whose outer half reaches past the
    table's end is averaged with the end value held constant there (so the common 400-700 nm
    grid in 20 nm bands, edges 390-710 nm, can use a 400-700 nm table).

    Parameters
    ----------
    wavelengths, values : numpy.ndarray
        Table, shape (n,), wavelengths in [nm].
    edges : numpy.ndarray
        Band edges, shape (bands + 1,), in [nm].
    table : str
        Name of the table (for the message).

    Raises
    ------
    ValueError
        A band centre lies outside the table.
    """
    edges = np.asarray(edges, dtype=float)
    centres = 0.5 * (edges[1:] + edges[:-1])
    outside = (centres < wavelengths[0]) | (centres > wavelengths[-1])
    if np.any(outside):
        raise ValueError(
            f"band at {centres[outside][0]:g} nm lies outside the {table} table "
            f"({wavelengths[0]:g}-{wavelengths[-1]:g} nm)"
        )
    return band_average(wavelengths, values, edges, extrapolate=True)


def water_absorption(edges: np.ndarray) -> np.ndarray:
    """Pure-water absorption a_w per band (:func:`water_absorption_table`), in [m^-1].

    Parameters
    ----------
    edges : numpy.ndarray
        Band edges, shape (bands + 1,), in [nm], band centres within 380-800 nm.

    Returns
    -------
    numpy.ndarray
        Shape (bands,), [m^-1].

    Raises
    ------
    ValueError
        A band centre lies outside the table.
    """
    lam, a_w = water_absorption_table()
    return table_band_average(lam, a_w, edges, table=WATER_TABLE)


def seawater_scattering(edges: np.ndarray) -> np.ndarray:
    """Pure sea-water scattering b_w per band, Morel (1974) power law, in [m^-1].

    Parameters
    ----------
    edges : numpy.ndarray
        Band edges, shape (bands + 1,), in [nm].

    Returns
    -------
    numpy.ndarray
        Shape (bands,), [m^-1].
    """
    return band_average_function(lambda lam: B_SW_500 * (lam / 500.0) ** B_SW_EXPONENT, edges)


def water_phase() -> PureWater:
    """Phase function of pure sea water, Morel (1974): 0.06225 (1 + 0.835 cos^2 psi) [sr^-1]."""
    return PureWater()
