"""Fundamental functions of the beam equation and the exact characteristic functions.

Everything here is dimensionless. With ``x̂ = x/L``, the absolute deflection
``w(x, s) = ȳ(x, s) + (r + x) θ̄(s)`` satisfies ``w'''' = μ w`` (derivatives in x̂), where

    μ = λ⁴ = −s² ρ L⁴ / EI = −β L⁴          (β of Eq. 12).

On the frequency axis s = jω, μ = (ω / ω_ref)² > 0 and λ = kL is the usual real wavenumber.

Two representations are used, each where it is accurate:

* The **Krylov functions** ``f_j(μ) = Σₙ μⁿ / (4n + j)!`` (j = 0…3). ``f_0(μ x̂⁴)`` is the
  paper's fundamental function f of Eq. 19/24 — written, as the errata require, as the entire
  function ``(cos σx + cosh σx)/2`` with σ⁴ = −β, so it has no branch cut. Their power series
  are summed directly for small |λ|, where the trigonometric–hyperbolic forms cancel.
* The **characteristic functions** ``Δ_c`` (clamped hub) and ``Δ_f`` (free hub) as
  combinations ``a₀ + a₁ sinhλ cosλ + a₂ coshλ sinλ + a₃ coshλ cosλ + a₄ sinhλ sinλ`` with
  polynomial coefficients in λ. These were obtained symbolically from the 2×2 tip system of the
  Krylov formulation after reducing with cosh² − sinh² = 1 and cos² + sin² = 1, so every term
  has degree ≤ 1 in the hyperbolic and in the trigonometric functions. That is what makes the
  exponential scaling possible: multiplying by ``4 e^{−λ} e^{iλ}`` (or ``2 e^{−λ}`` for real λ)
  makes every term bounded, so nothing overflows and nothing cancels catastrophically at high
  frequency or high mode number.

The transfer function of the hub angle is ``θ̄/ū = (L/EI) Δ_c / Δ_f``: its zeros are the
clamped-hub frequencies and its poles the free-hub ones.
"""

from __future__ import annotations

from math import factorial
from typing import Any

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.complex128]

# Number of series terms. Used only for |μ| <= SMALL_LAMBDA**4 (≈ 5): the 9th term is < 1e-30.
_NTERMS = 10
_COEF = np.array([[1.0 / factorial(4 * n + j) for n in range(_NTERMS)] for j in range(4)])
# h_j(t) = (f_j(t) - 1/j!) / t, used to take the rigid-body part out exactly.
_HCOEF = _COEF[:, 1:]

#: |λ| at or below which the Krylov power series are used, above which the scaled forms.
SMALL_LAMBDA = 1.5


def _horner(coef: NDArray[np.float64], t: NDArray[Any]) -> NDArray[Any]:
    out = np.full_like(t, coef[-1])
    for c in coef[-2::-1]:
        out = out * t + c
    return out


def krylov(mu: NDArray[Any]) -> tuple[NDArray[Any], NDArray[Any], NDArray[Any], NDArray[Any]]:
    """``f_0 … f_3`` at ``μ`` (power series; accurate for |μ| ≲ 10)."""
    return (
        _horner(_COEF[0], mu),
        _horner(_COEF[1], mu),
        _horner(_COEF[2], mu),
        _horner(_COEF[3], mu),
    )


def krylov_h(mu: NDArray[Any]) -> tuple[NDArray[Any], NDArray[Any]]:
    """``h_0 = (f_0 − 1)/μ`` and ``h_1 = (f_1 − 1)/μ``, without cancellation."""
    return _horner(_HCOEF[0], mu), _horner(_HCOEF[1], mu)


def canonical_lambda(mu: Array) -> tuple[Array, NDArray[np.bool_]]:
    """The root λ of λ⁴ = μ in the sector 0 ≤ arg λ ≤ π/4, and where it was conjugated.

    The solution is an entire function of μ with real coefficients, so for a root with
    arg λ < 0 we evaluate at conj(μ) and conjugate the answer. In the sector,
    |e^{−λ}| ≤ 1 and |e^{iλ}| ≤ 1, which is what the scaled formulas need.
    """
    # Decide on the sign bit of Im μ, not of Im λ: then s and conj(s) always meet at the same
    # canonical λ (even when Im μ is subnormal or a signed zero) and G(conj s) = conj G(s)
    # holds bit for bit. With Im μ ≥ +0 both principal square roots keep 0 ≤ arg ≤ π/4.
    flip = np.signbit(mu.imag)
    return np.sqrt(np.sqrt(np.where(flip, mu.conj(), mu))), flip


def _coefficients(
    lam: NDArray[Any], rhat: float, mhat: float, jhat: float, hhat: float
) -> tuple[tuple[NDArray[Any], ...], tuple[NDArray[Any], ...]]:
    """Polynomial coefficients of Δ_c and Δ_f, ordered (1, sh·c, ch·s, ch·c, sh·s)."""
    l2 = lam * lam
    l4 = l2 * l2
    l6 = l4 * l2
    jm4 = jhat * mhat * l4
    dc = (1.0 + jm4, lam * (mhat - jhat * l2), -lam * (mhat + jhat * l2), 1.0 - jm4)
    r, m, j, h = rhat, mhat, jhat, hhat
    df = (
        -h * l4 * (1.0 + jm4),
        lam
        * (
            h * j * l6
            - h * m * l4
            + j * m * r * r * l6
            - jm4
            - 2 * j * r * l4
            - 2 * m * r * l2
            - r * r * l2
            + 1.0
        ),
        lam
        * (
            h * j * l6
            + h * m * l4
            + j * m * r * r * l6
            + jm4
            + 2 * j * r * l4
            - 2 * m * r * l2
            - r * r * l2
            - 1.0
        ),
        l4 * (h * jm4 - h - 2 * j - 2 * m * r * r),
        2 * l2 * (m + r) * (j * r * l4 - 1.0),
    )
    return dc, df


def small_tip(mu: Any, dims: tuple[float, float, float, float]) -> tuple[Any, Any, Any, Any]:
    """The Krylov 2×2 tip system with θ = 1, for small |μ| (the paper's exp[Qx] route).

    Unknowns are C = w''(0)·L and D = w'''(0)·L² (normalised); the rows are the tip shear and
    moment conditions multiplied by λ³ and λ². Returns det, N_C/μ, N_D/μ and Den/μ with
    Den = −Ĥμ·det + r̂·N_D − N_C, so that Δ_c = −2 det, Δ_f = −2 μ Den′ and
    θ̄/ū = (L/EI) det / (μ Den′): the factor μ of the rigid-body mode is taken out exactly.
    """
    r, m, j, h = dims
    f0, f1, f2, f3 = krylov(mu)
    m11 = mu * (f3 + m * f2)
    m12 = f0 + m * mu * f3
    m21 = f0 - j * mu * f1
    m22 = f1 - j * mu * f2
    rhs1 = -((r * f1 + f2) + m * (r * f0 + f1))
    rhs2 = -((r * f2 + f3) - j * (r * mu * f3 + f0))
    det = m11 * m22 - m12 * m21
    nc = rhs1 * m22 - m12 * rhs2
    nd = m11 * rhs2 - rhs1 * m21
    den = -h * det + r * nd - nc
    return det, nc, nd, den


def characteristic_real(
    lam: NDArray[np.float64], rhat: float, mhat: float, jhat: float, hhat: float
) -> dict[str, NDArray[np.float64]]:
    """Characteristic functions on the real λ axis (s = jω), each times a positive factor.

    Returns ``Dc`` (clamped hub), ``Df`` (free hub), ``Dcc`` (clamped–clamped beam,
    1 − cosh λ cos λ) and ``P1`` (the first pivot of the tip dynamic-stiffness matrix), which the
    Wittrick–Williams count needs. For λ > 1.5 the factor is 2e^{−λ} (scaled product forms);
    below, the series forms are used with the factors λ, μ of the small-λ behaviour taken out,
    because there the product forms cancel and their signs would be noise.
    """
    shape = np.shape(lam)
    lam = np.atleast_1d(np.asarray(lam, dtype=float))
    small = lam <= SMALL_LAMBDA
    out = _characteristic_large(np.where(small, 2.0 * SMALL_LAMBDA, lam), rhat, mhat, jhat, hhat)
    if small.any():
        mu = lam[small] ** 4
        det, _, _, den = small_tip(mu, (rhat, mhat, jhat, hhat))
        f0, f1, f2, f3 = krylov(mu)
        dcc = f2 * f2 - f1 * f3  # (1 − cosh cos) / (2μ)
        series = {
            "Dc": -2.0 * det,
            "Df": -2.0 * den,  # Δ_f / μ
            "Dcc": dcc,
            "P1": f0 * f1 - mu * f2 * f3 - mhat * mu * dcc,  # P1 / (2λ)
        }
        for key, val in series.items():
            out[key][small] = val
    return {key: val.reshape(shape) for key, val in out.items()}


def _characteristic_large(
    lam: NDArray[np.float64], rhat: float, mhat: float, jhat: float, hhat: float
) -> dict[str, NDArray[np.float64]]:
    e2 = np.exp(-2.0 * lam)
    e1 = 2.0 * np.exp(-lam)
    chs, shs = 1.0 + e2, 1.0 - e2
    c, s = np.cos(lam), np.sin(lam)
    dc, df = _coefficients(lam, rhat, mhat, jhat, hhat)
    terms = (e1, shs * c, chs * s, chs * c, shs * s)
    Dc: NDArray[np.float64] = np.sum([a * t for a, t in zip(dc, terms[:4], strict=True)], axis=0)
    Df: NDArray[np.float64] = np.sum([a * t for a, t in zip(df, terms, strict=True)], axis=0)
    Dcc = e1 - chs * c
    P1 = chs * s + shs * c - mhat * lam * Dcc
    return {"Dc": Dc, "Df": Df, "Dcc": Dcc, "P1": P1}


def characteristic_complex(
    lam: Array, rhat: float, mhat: float, jhat: float, hhat: float
) -> tuple[Array, Array]:
    """``(Δ_c, Δ_f)`` times ``4 e^{−λ} e^{iλ}`` for λ in the canonical sector."""
    E = np.exp(-lam)
    F = np.exp(1j * lam)
    E2, F2 = E * E, F * F
    chs, shs = 1.0 + E2, 1.0 - E2
    cs, ss = 1.0 + F2, 1j * (1.0 - F2)
    terms = (4.0 * E * F, shs * cs, chs * ss, chs * cs, shs * ss)
    dc, df = _coefficients(lam, rhat, mhat, jhat, hhat)
    Dc = sum(a * t for a, t in zip(dc, terms[:4], strict=True))
    Df = sum(a * t for a, t in zip(df, terms, strict=True))
    return Dc, Df


def clamped_clamped_count(lam: NDArray[np.float64]) -> NDArray[np.int64]:
    """J₀: how many clamped–clamped beam frequencies lie below λ (roots of cosλ coshλ = 1).

    Closed form (Williams & Wittrick): ``J₀ = i − (1 − (−1)^i sgn(1 − cosh λ cos λ))/2`` with
    ``i = floor(λ/π)``; the sign is taken from the scaled form so it never overflows.
    """
    lam = np.asarray(lam, dtype=float)
    i = np.floor(lam / np.pi).astype(np.int64)
    dcc = 2.0 * np.exp(-lam) - (1.0 + np.exp(-2.0 * lam)) * np.cos(lam)
    sgn = np.where(dcc >= 0, 1, -1)
    parity = np.where(i % 2 == 0, 1, -1)
    return i - (1 - parity * sgn) // 2


def hub_ratio_real(
    lam: NDArray[np.float64], rhat: float, mhat: float, jhat: float, hhat: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``(Δ_c, Δ_f)`` times 2e^{−λ} on the real λ axis, lean: the fast path of θ/u on s = jω.

    The same product forms as :func:`characteristic_real`, with the polynomial coefficients
    regrouped in u = λ² so that a point costs three transcendental functions and ~40 flops.
    """
    r, m, j, h = rhat, mhat, jhat, hhat
    p, q, w7 = 2 * m * r + r * r, h * m + j * m + 2 * j * r, h * j + j * m * r * r
    k4, k8, z, z6 = h + 2 * j + 2 * m * r * r, h * j * m, 2 * (m + r), 2 * (m + r) * j * r
    e1 = np.exp(-lam)
    e2 = e1 * e1
    e1 *= 2.0
    c, s = np.cos(lam), np.sin(lam)
    chs = 1.0 + e2
    shs = 1.0 - e2
    shc = shs * c
    chs_ = chs * s
    chc = chs * c
    u = lam * lam
    u2 = u * u
    jm = j * m
    dc = (
        (1.0 + jm * u2) * e1
        + m * lam * (shc - chs_)
        - j * lam * u * (shc + chs_)
        + (1.0 - jm * u2) * chc
    )
    A = lam * u * (w7 * u2 - p)
    B = lam * (1.0 - q * u2)
    df = (
        -h * u2 * (1.0 + jm * u2) * e1
        + A * (shc + chs_)
        + B * (shc - chs_)
        + u2 * (k8 * u2 - k4) * chc
        + u * (z6 * u2 - z) * (shs * s)
    )
    return dc, df


def characteristic_scaled(
    mu: Array, dims: tuple[float, float, float, float]
) -> tuple[Array, Array, Array]:
    """``(d_c, d_f, ℓ)`` with ``Δ_c = d_c e^ℓ`` and ``Δ_f = d_f e^ℓ`` at any complex μ.

    Δ_c and Δ_f are entire functions of μ (hence of s). For |λ| ≤ 1.5 they come from the
    series (``Δ_c = −2 det``, ``Δ_f = −2μ Den′`` of :func:`small_tip`) with ℓ = 0; above, from
    the scaled product forms, ``ℓ = −log 4 + (1 − i)λ`` for λ in the canonical sector (and the
    conjugate where μ was conjugated). d_c, d_f stay bounded by polynomials in λ while ℓ
    carries the exponential growth, so ``log Δ = log d + ℓ`` is finite at any |λ|: this is
    what the argument principle and Newton's method on the closed-loop characteristic
    function work with. The two branches agree at |λ| = 1.5 to rounding.
    """
    mu = np.asarray(mu, dtype=complex)
    dc = np.empty(mu.shape, dtype=complex)
    df = np.empty(mu.shape, dtype=complex)
    ell = np.zeros(mu.shape, dtype=complex)
    small = np.abs(mu) <= SMALL_LAMBDA**4
    if small.any():
        det, _, _, den = small_tip(mu[small], dims)
        dc[small] = -2.0 * det
        df[small] = -2.0 * mu[small] * den
    big = ~small
    if big.any():
        lam, flip = canonical_lambda(mu[big])
        c, f = characteristic_complex(lam, *dims)
        e = -np.log(4.0) + (1.0 - 1j) * lam
        dc[big] = np.where(flip, c.conj(), c)
        df[big] = np.where(flip, f.conj(), f)
        ell[big] = np.where(flip, e.conj(), e)
    return dc, df, ell
