"""Coefficients of Δ_c and Δ_f on (1, sh·c, ch·s, ch·c, sh·s): GENERATED, DO NOT EDIT.

Written by tools/characteristic_coefficients.py (sympy); see its docstring for the
derivation. tests/test_coefficients.py checks these against the hand-factored copies in
flexhub/exact/functions.py.
"""

from typing import Any


def coefficients(
    lam: Any, r: float, m: float, j: float, h: float
) -> tuple[tuple[Any, ...], tuple[Any, ...]]:
    """(Δ_c, Δ_f) coefficients, ordered (1, sh·c, ch·s, ch·c, sh·s)."""
    dc = (
        j*lam**4*m + 1,
        lam*(-j*lam**2 + m),
        lam*(-j*lam**2 - m),
        -j*lam**4*m + 1,
        0,
    )
    df = (
        lam**4*(-h*j*lam**4*m - h),
        lam*(lam**2*(lam**2*(-h*m - j*m - 2*j*r + lam**2*(h*j + j*m*r**2)) + r*(-2*m - r)) + 1),
        lam*(lam**2*(lam**2*(h*m + j*m + 2*j*r + lam**2*(h*j + j*m*r**2)) + r*(-2*m - r)) - 1),
        lam**4*(h*j*lam**4*m - h - 2*j - 2*m*r**2),
        lam**2*(lam**4*r*(2*j*m + 2*j*r) - 2*m - 2*r),
    )
    return dc, df
