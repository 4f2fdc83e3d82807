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

import functools
from math import factorial
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ._coefficients import coefficients as generated_coefficients

Array = NDArray[np.complex128]

# Number of series terms. Used only for |μ| <= SMALL_LAMBDA**4 (≈ 5): the 9th term is < 1e-30.
_NTERMS = 10
_COEF = np.array([[1.0 / factorial(4 * n + j) for n in range(_NTERMS)] for j in range(4)])
# h_j(t) = (f_j(t) - 1/j!) / t, used to take the rigid-body part out exactly.
_HCOEF = _COEF[:, 1:]

#: |λ| at or below which the Krylov power series are used, above which the scaled forms.
SMALL_LAMBDA = 1.5


def _horner_scalar(coef: list[float], t: Any) -> Any:
    out = coef[-1]
    for c in coef[-2::-1]:
        out = out * t + c
    return out


def _horner(coef: NDArray[np.float64], t: NDArray[Any]) -> NDArray[Any]:
    out = np.full_like(t, coef[-1])
    for c in coef[-2::-1]:
        out = out * t + c
    return out


# Terms needed for |μ| ≤ bound: the first neglected term |μ|ⁿ/(4n)! is below 2⁻⁶⁴ (f_0 ≈ 1).
_TERMS_FOR = [
    (next(n for n in range(1, _NTERMS) if r**n / factorial(4 * n) < 2.0**-64), r)
    for r in (0.25, 1.0, 2.0, SMALL_LAMBDA**4 * 1.0001, 10.0)
]


def _series_terms(mu: NDArray[Any]) -> int:
    r = float(np.max(np.abs(mu)))
    return next((n for n, bound in _TERMS_FOR if r <= bound), _NTERMS)


# f_0 … f_3 and h_0 … h_3 = f_4 … f_7 on one table of coefficients (rows), terms in columns
_ALL = np.vstack([_COEF, np.pad(_HCOEF, ((0, 0), (0, 1)))])
_ALL_LISTS = [row.tolist() for row in _ALL]


def _series(mu: NDArray[Any], rows: int, first: int = 0) -> tuple[NDArray[Any], ...]:
    """Rows ``first … rows−1`` of :data:`_ALL` summed at μ, by Horner or by one matrix product.

    On an array of float or complex μ, the powers ``μⁿ`` are formed once and the series
    summed as one real matrix product (on the real and imaginary parts alike, so that
    conjugate μ give conjugate values bit for bit), with as many terms as the largest |μ|
    needs. A Python scalar, or another dtype (mpmath objects), takes Horner's rule (on a
    Python float that costs a few microseconds where any array call costs more).
    """
    if isinstance(mu, float | complex):
        return tuple(_horner_scalar(_ALL_LISTS[j], mu) for j in range(first, rows))
    mu = np.asarray(mu)
    if not (mu.size and mu.dtype in (np.float64, np.complex128)):
        return tuple(_horner(_ALL[j], mu) for j in range(first, rows))
    nt = _series_terms(mu)
    f = real_matmul(_ALL[first:rows, :nt], powers(mu, nt))
    return tuple(row.reshape(mu.shape) for row in f)


def krylov(mu: NDArray[Any]) -> tuple[NDArray[Any], NDArray[Any], NDArray[Any], NDArray[Any]]:
    """``f_0 … f_3`` at ``μ`` (power series; accurate for |μ| ≲ 10); see :func:`_series`."""
    f0, f1, f2, f3 = _series(mu, 4)
    return f0, f1, f2, f3


def krylov_h(mu: NDArray[Any], count: int = 2) -> tuple[NDArray[Any], ...]:
    """``h_j = (f_j − 1/j!)/μ = f_{j+4}`` for j < count (2 or 4), without cancellation."""
    return _series(mu, 4 + count, 4)


def krylov_with_h(mu: NDArray[Any], count: int = 2) -> tuple[NDArray[Any], ...]:
    """``f_0 … f_3`` and ``h_0 … h_{count−1}`` at μ from one table of powers."""
    return _series(mu, 4 + count)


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


def canonical_lambda_of(z: Array, az: NDArray[np.float64] | None = None) -> Array:
    """:func:`canonical_lambda` of μ = −z² (z = s/ω_ref = x + iy), with one square root
    instead of two: ``λ = √(|y| + i|x|)``.

    Why: :func:`canonical_lambda` conjugates μ where Im μ = −2xy < 0 (its ``flip``), and then
    ``√μ = ±i z`` exactly, the one of the two in the closed first quadrant. Both cases give
    ``q = |y| + i|x|`` (Im μ ≥ 0 means xy ≤ 0), so λ = √q is in the sector 0 ≤ arg λ ≤ π/4
    and depends on neither the flip nor the signs of x and y: s, conj(s) and −s meet at the
    same λ bit for bit. ``az``: |z| (``np.abs(z)``), if the caller has it.
    """
    a, b = np.abs(z.imag), np.abs(z.real)  # q = a + ib, a ≥ 0 and b ≥ 0
    # √q in real arithmetic (numpy's complex sqrt costs twice as much): with q in the first
    # quadrant, Re √q = √((|q| + a)/2) has no cancellation and Im √q = b/(2 Re √q), where
    # |q| = |z|. In place: at a chunk of points each temporary is an allocation.
    re = np.abs(z) if az is None else az + a
    if az is None:
        re += a
    re *= 0.5
    np.sqrt(re, out=re)
    lam = np.empty(z.shape, dtype=complex)
    lam.real = re
    re *= 2.0
    if re.size and re.min() > 0:
        np.divide(b, re, out=lam.imag)
    else:  # q = 0: λ = 0
        lam.imag = np.divide(b, re, out=np.zeros(re.shape), where=re > 0)
    return lam


def _coefficients(
    lam: NDArray[Any] | float, rhat: float, mhat: Any, jhat: Any, hhat: Any
) -> tuple[tuple[Any, ...], tuple[Any, ...]]:
    """Polynomial coefficients of Δ_c and Δ_f, ordered (1, sh·c, ch·s, ch·c, sh·s).

    Generated by ``tools/characteristic_coefficients.py`` (sympy) into
    :mod:`flexhub.exact._coefficients`; Δ_c has no sh·s term. :func:`hub_ratio_real` is a
    hand-regrouped copy for the jω fast path, tested equal to this one.
    """
    dc, df = generated_coefficients(lam, rhat, mhat, jhat, hhat)
    return dc[:4], df


def small_tip(mu: Any, dims: tuple[Any, Any, Any, Any]) -> tuple[Any, Any, Any, Any]:
    """The Krylov 2×2 tip system with θ = 1, for small |μ| (the paper's exp[Qx] route).

    Unknowns are C = w''(0)·L and D = w'''(0)·L² (normalised); the rows are the tip shear and
    moment conditions multiplied by λ³ and λ². Returns det, N_C/μ, N_D/μ and Den/μ with
    Den = −Ĥμ·det + r̂·N_D − N_C, so that Δ_c = −2 det, Δ_f = −2 μ Den′ and
    θ̄/ū = (L/EI) det / (μ Den′): the factor μ of the rigid-body mode is taken out exactly.
    """
    return _tip(*krylov(mu), mu, dims)


def _tip(f0: Any, f1: Any, f2: Any, f3: Any, mu: Any, dims: Any) -> tuple[Any, Any, Any, Any]:
    """The body of :func:`small_tip` on given f_j: arrays, or truncated power series."""
    r, m, j, h = dims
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


class _Series:
    """A power series in μ, truncated after ``_NTERMS`` terms (exact up to that degree).

    Each operation wraps its result array as it is (:meth:`_wrap`): the copy into a fresh
    array of zeros that the constructor makes cost as much as the arithmetic, and a new
    system's :func:`tip_series` takes some 40 of them."""

    __slots__ = ("c",)

    def __init__(self, c: Any) -> None:
        self.c = np.zeros(_NTERMS)
        c = np.asarray(c, dtype=float)[:_NTERMS]
        self.c[: c.size] = c

    @classmethod
    def _wrap(cls, c: NDArray[np.float64]) -> _Series:
        """The series with coefficients ``c`` (already ``_NTERMS`` of them), not copied."""
        out = cls.__new__(cls)
        out.c = c
        return out

    @staticmethod
    def _of(o: Any) -> NDArray[np.float64]:
        return o.c if isinstance(o, _Series) else np.array([float(o)] + [0.0] * (_NTERMS - 1))

    def __add__(self, o: Any) -> _Series:
        return self._wrap(self.c + self._of(o))

    __radd__ = __add__

    def __sub__(self, o: Any) -> _Series:
        return self._wrap(self.c - self._of(o))

    def __rsub__(self, o: Any) -> _Series:
        return self._wrap(self._of(o) - self.c)

    def __neg__(self) -> _Series:
        return self._wrap(-self.c)

    def __mul__(self, o: Any) -> _Series:
        if isinstance(o, _Series):
            return self._wrap(np.convolve(self.c, o.c)[:_NTERMS])
        return self._wrap(self.c * float(o))

    __rmul__ = __mul__


@functools.lru_cache(maxsize=64)
def tip_series(dims: tuple[float, float, float, float]) -> NDArray[np.float64]:
    """Taylor coefficients in μ of :func:`small_tip`'s det and Den′, shape (2, n), n ≤ 10.

    Remembered per system (the array is read-only).

    The same formulas as :func:`small_tip`, applied to the power series of f_0 … f_3 (exact
    to degree 9, where the next term is below 1e-35 of the first at |μ| ≤ 1.5⁴). With them
    θ̄/ū on the series range is a ratio of two polynomials in μ: one table of powers and a
    (2 × n) matrix product a point instead of the four Krylov series and the 2×2 algebra.

    Trimmed to the terms that count on the series range: the terms dropped sum, at
    |μ| ≤ 1.5⁴, to below 2⁻⁶⁴ of the sum of the magnitudes of all of them, which is under
    1/2000 of the rounding a sum of those terms has in any case (8 terms for the paper's
    system, where the two dropped are below 1e-22 of the first).
    """
    f0, f1, f2, f3 = (_Series(_COEF[j]) for j in range(4))
    det, _, _, den = _tip(f0, f1, f2, f3, _Series([0.0, 1.0]), dims)
    out = np.array([det.c, den.c])
    mags = np.abs(out) * (SMALL_LAMBDA**4 * (1 + 1e-12)) ** np.arange(out.shape[1])
    tail = np.cumsum(mags[:, ::-1], axis=1)[:, ::-1]  # tail[:, k]: the terms k, k+1, … summed
    # the first k from which the tail is negligible in both rows (else all of them)
    negligible = np.flatnonzero(np.all(tail[:, 1:] <= 2.0**-64 * tail[:, :1], axis=0))
    keep = int(negligible[0]) + 1 if negligible.size else out.shape[1]
    out = np.ascontiguousarray(out[:, :keep])
    out.setflags(write=False)
    return out


@functools.lru_cache(maxsize=64)
def _tip_series_lists(dims: tuple[float, float, float, float]) -> tuple[list[float], list[float]]:
    """:func:`tip_series` as two lists of Python floats, remembered per system."""
    det, den = tip_series(dims)
    return det.tolist(), den.tolist()


def powers(mu: NDArray[Any], n: int) -> NDArray[Any]:
    """``μ⁰ … μⁿ⁻¹`` as rows, shape (n, μ.size); float or complex as μ is."""
    flat = np.asarray(mu)
    flat = flat.astype(complex if np.iscomplexobj(flat) else float, copy=False).reshape(-1)
    pw = np.empty((n, flat.size), dtype=flat.dtype)
    pw[0] = 1.0
    if n > 1:
        pw[1] = flat
    for k in range(2, n):
        np.multiply(pw[k - 1], flat, out=pw[k])
    return pw


def horner_pair(c: NDArray[np.float64], t: NDArray[np.float64]) -> tuple[NDArray[Any], ...]:
    """Both rows of ``c`` (coefficients of t⁰, t¹, …) at real ``t`` by Horner's rule.

    In place, one multiply and one add a term (as fast as the powers and a matrix product
    here), and in an order a compiled loop repeats bit for bit (no FMA can form across two
    numpy calls).
    """
    a = np.full(t.shape, c[0, -1])
    b = np.full(t.shape, c[1, -1])
    for q in range(c.shape[1] - 2, -1, -1):
        a *= t
        a += c[0, q]
        b *= t
        b += c[1, q]
    return a, b


def real_matmul(c: NDArray[np.float64], pw: NDArray[Any]) -> NDArray[Any]:
    """``c @ pw`` for real c, on the real and imaginary parts of a complex pw alike (so that
    conjugate columns give conjugate results bit for bit)."""
    if pw.dtype == np.complex128:
        out: NDArray[Any] = (c @ pw.view(np.float64)).view(np.complex128)
        return out
    return c @ pw


def characteristic_real(
    lam: NDArray[np.float64], rhat: Any, mhat: Any, jhat: Any, hhat: Any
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
        # the ratios may be arrays (one system per element, for sweeps): take the same points
        rhat, mhat, jhat, hhat = (
            np.broadcast_to(v, lam.shape)[small] if np.ndim(v) else v
            for v in (rhat, mhat, jhat, hhat)
        )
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
    lam: NDArray[np.float64], rhat: Any, mhat: Any, jhat: Any, hhat: Any
) -> dict[str, NDArray[np.float64]]:
    e2 = np.exp(-2.0 * lam)
    e1 = 2.0 * np.exp(-lam)
    c, s = np.cos(lam), np.sin(lam)
    # at one point on a Python float: the ~40 polynomial operations cost 4 us there
    # against 70 us on a one-element array
    one = lam.size == 1 and lam.dtype == np.float64 and not any(map(np.ndim, (mhat, jhat, hhat)))
    return large_forms(
        lam, float(lam.flat[0]) if one else lam, e2, e1, c, s, rhat, mhat, jhat, hhat
    )


def large_forms(
    lam: Any,
    lam_c: Any,
    e2: Any,
    e1: Any,
    c: Any,
    s: Any,
    rhat: Any,
    mhat: Any,
    jhat: Any,
    hhat: Any,
) -> dict[str, Any]:
    """The four scaled product forms of :func:`characteristic_real` above λ = 1.5, on given
    ``e2 = e^{−2λ}``, ``e1 = 2e^{−λ}``, ``c = cos λ``, ``s = sin λ``: arrays, or Python floats
    (:func:`flexhub.exact.modes.count_below_one` takes them from ``math``). ``lam_c``: λ as
    the polynomial coefficients take it (a float where λ is one point)."""
    chs, shs = 1.0 + e2, 1.0 - e2
    dc, df = _coefficients(lam_c, rhat, mhat, jhat, hhat)
    terms = (e1, shs * c, chs * s, chs * c, shs * s)
    # summed in order, term by term (what np.sum over the stacked list did, without the stack)
    Dc: NDArray[np.float64] = dc[0] * terms[0]
    for a, t in zip(dc[1:4], terms[1:4], strict=True):
        Dc = Dc + a * t
    Df: NDArray[np.float64] = df[0] * terms[0]
    for a, t in zip(df[1:], terms[1:], strict=True):
        Df = Df + a * t
    Dcc = e1 - chs * c
    P1 = chs * s + shs * c - mhat * lam * Dcc
    return {"Dc": Dc, "Df": Df, "Dcc": Dcc, "P1": P1}


def characteristic_complex(
    lam: Array, rhat: float, mhat: Any, jhat: Any, hhat: Any
) -> tuple[Array, Array]:
    """``(Δ_c, Δ_f)`` times ``4 e^{−λ} e^{iλ}`` for λ in the canonical sector."""
    E = np.exp(-lam)
    F = np.exp(1j * lam)
    E2, F2 = E * E, F * F
    chs, shs = 1.0 + E2, 1.0 - E2
    cs, ss = 1.0 + F2, 1j * (1.0 - F2)
    shc, chs_ = shs * cs, chs * ss
    # the terms of the real forms, each times 4e^{−λ}e^{iλ}: the same regrouped coefficients
    t = (4.0 * E * F, shc + chs_, shc - chs_, chs * cs, shs * ss)
    dims = (rhat, mhat, jhat, hhat)
    return _dc_real(lam, t, *dims), _df_real(lam, t, *dims)


def hub_ratio_complex(lam: Array, rhat: float, mhat: float, jhat: float, hhat: float) -> Any:
    """``(Δ_c, Δ_f)`` times ``4 e^{−λ} e^{iλ}`` for λ in the canonical sector, lean: the fast
    path of θ/u at complex s.

    :func:`characteristic_complex`'s terms and coefficients (tested equal to it within
    rounding), evaluated in place with the shared products formed once, and Δ_f summed by
    Horner's rule in λ⁴ over the three groups of its terms:

        Δ_c = e₁ + ch·c + ĵm̂λ⁴(e₁ − ch·c) + m̂λ·minus − ĵλ³·plus
        Δ_f = G₀ + λ⁴(G₁ + λ⁴G₂),  G₀ = λ·minus − pλ³·plus − zλ²·sh·s,
        G₁ = −ĥe₁ − k₄ch·c − qλ·minus + w₇λ³·plus + z₆λ²·sh·s,  G₂ = k₈ch·c − ĥĵm̂e₁

    (the constants as in :func:`_df_real`). At a chunk of points every temporary is an
    allocation, and the ~40 of :func:`characteristic_complex` cost as much as the two complex
    exponentials; here there are ten.
    """
    r, m, j, h = rhat, mhat, jhat, hhat
    p, q, w7 = 2 * m * r + r * r, h * m + j * m + 2 * j * r, h * j + j * m * r * r
    k4, k8, z, z6 = h + 2 * j + 2 * m * r * r, h * j * m, 2 * (m + r), 2 * (m + r) * j * r
    E = np.negative(lam)
    np.exp(E, out=E)
    F = lam * 1j
    np.exp(F, out=F)
    e1 = E * F
    e1 *= 4.0
    np.multiply(E, E, out=E)
    np.multiply(F, F, out=F)
    chs = 1.0 + E
    shs = np.subtract(1.0, E, out=E)
    cs = 1.0 + F
    ss = np.subtract(1.0, F, out=F)
    ss *= 1j
    plus = shs * cs
    t = chs * ss
    minus = plus - t
    plus += t
    chc = np.multiply(chs, cs, out=cs)
    shss = np.multiply(shs, ss, out=ss)
    u = lam * lam
    u2 = u * u
    a1 = np.multiply(lam, minus, out=minus)  # λ·minus
    np.multiply(u, lam, out=chs)
    b1 = np.multiply(chs, plus, out=plus)  # λ³·plus
    c1 = np.multiply(u, shss, out=shss)  # λ²·sh·s
    dc = np.subtract(e1, chc, out=u)
    dc *= u2
    dc *= j * m
    dc += e1
    dc += chc
    np.multiply(a1, m, out=t)
    dc += t
    np.multiply(b1, j, out=t)
    dc -= t
    df = np.multiply(chc, k8, out=chs)
    np.multiply(e1, h * j * m, out=t)
    df -= t
    df *= u2
    for term, k in ((e1, -h), (chc, -k4), (a1, -q), (b1, w7), (c1, z6)):
        np.multiply(term, k, out=t)
        df += t
    df *= u2
    df += a1
    np.multiply(b1, -p, out=t)
    df += t
    np.multiply(c1, -z, out=t)
    df += t
    return dc, df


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


def _real_terms(
    lam: NDArray[np.float64], out: NDArray[np.float64] | None = None
) -> tuple[NDArray[np.float64], ...]:
    """``2e^{−λ}`` and the scaled products ``sh·c ± ch·s``, ``ch·c``, ``sh·s`` (times 2e^{−λ}).

    Written in place where it can be: at a chunk of points each temporary is an allocation,
    and those (not the arithmetic) would cost as much as the three transcendental calls.
    Into the rows of ``out`` (shape (5, λ.size)) if given.
    """
    if out is None:
        e1 = np.negative(lam)
        c, s = np.cos(lam), np.sin(lam)
        chs = np.empty(lam.shape)
    else:
        e1, c, s, chs, shs = out
        np.negative(lam, out=e1)
        np.cos(lam, out=c)
        np.sin(lam, out=s)
    np.exp(e1, out=e1)
    np.multiply(e1, e1, out=chs)
    shs = np.subtract(1.0, chs, out=None if out is None else out[4])
    chs += 1.0
    e1 *= 2.0
    shc = shs * c
    chs_ = chs * s
    np.multiply(chs, c, out=chs)  # ch·c
    np.multiply(shs, s, out=shs)  # sh·s
    np.add(shc, chs_, out=c)  # sh·c + ch·s
    np.subtract(shc, chs_, out=s)  # sh·c − ch·s
    return e1, c, s, chs, shs


def _dc_real(lam: Any, t: tuple[Any, ...], r: Any, m: Any, j: Any, h: Any) -> Any:
    e1, plus, minus, chc, _ = t
    u = lam * lam
    jm2 = j * m * (u * u)
    return (1.0 + jm2) * e1 + m * lam * minus - j * lam * u * plus + (1.0 - jm2) * chc


def _df_real(lam: Any, t: tuple[Any, ...], r: Any, m: Any, j: Any, h: Any) -> Any:
    e1, plus, minus, chc, shss = t
    p, q, w7 = 2 * m * r + r * r, h * m + j * m + 2 * j * r, h * j + j * m * r * r
    k4, k8, z, z6 = h + 2 * j + 2 * m * r * r, h * j * m, 2 * (m + r), 2 * (m + r) * j * r
    u = lam * lam
    u2 = u * u
    return (
        -h * u2 * (1.0 + j * m * u2) * e1
        + lam * u * (w7 * u2 - p) * plus
        + lam * (1.0 - q * u2) * minus
        + u2 * (k8 * u2 - k4) * chc
        + u * (z6 * u2 - z) * shss
    )


def hub_ratio_real(
    lam: NDArray[np.float64], rhat: float, mhat: float, jhat: float, hhat: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``(Δ_c, Δ_f)`` times 2e^{−λ} on the real λ axis, lean: the fast path of θ/u on s = jω.

    The same product forms as :func:`characteristic_real`, with the polynomial coefficients
    regrouped in u = λ² so that a point costs three transcendental functions and ~40 flops.
    """
    t = _real_terms(lam)
    dims = (rhat, mhat, jhat, hhat)
    return _dc_real(lam, t, *dims), _df_real(lam, t, *dims)


def characteristic_one(lam: NDArray[np.float64], dims: Any, hub: str) -> NDArray[np.float64]:
    """Δ_f (free hub) or Δ_c (clamped), scaled as in :func:`characteristic_real`, alone.

    What the root finder evaluates: one function, three transcendental calls a point (the
    lean forms of :func:`hub_ratio_real`) instead of the four functions the count needs. The
    ratios in ``dims`` may be arrays broadcast against ``lam`` (one system per element).
    For one system (floats) and every λ ≥ :data:`HIGH_LAMBDA`, two transcendental calls a
    point: ``A(λ) cos λ + B(λ) sin λ`` (:func:`_high_table`).
    """
    lam = np.asarray(lam, dtype=float)
    flat = lam.reshape(-1)
    if (
        flat.size
        and (flat.size >= _HIGH_SPLIT_ONE or flat[0] >= HIGH_LAMBDA)
        and type(dims) is tuple
        and all(isinstance(v, float) for v in dims)
    ):
        k = _high_from(flat, _HIGH_SPLIT_ONE)
        if k < flat.size:  # cos and sin alone (one system) from k on
            f: NDArray[np.float64] = _high_rows(_high_table(dims, hub)[:2], flat[k:])[0]
            if k:
                f = np.concatenate([characteristic_one(flat[:k], dims, hub), f])
            return f.reshape(lam.shape)
    small = lam <= SMALL_LAMBDA
    one = _df_real if hub == "free" else _dc_real
    if not small.any():
        out: NDArray[np.float64] = one(lam, _real_terms(lam), *dims)
        return out
    idx = np.flatnonzero(small.reshape(-1))
    # up to 32 points (the low roots a refinement step carries, the first cells of a root
    # search's grid): Horner with the Taylor coefficients of det and Den′ (tip_series), on
    # Python floats (~3 us a point) up to 4 points and on the array above (~10 us), where
    # the Krylov route costs ~0.3 ms at any size
    few = idx.size <= 32 and all(isinstance(v, float | int) for v in dims)
    if few and idx.size == lam.size:
        out = np.empty(lam.shape)
    else:
        big = np.where(small, 2.0 * SMALL_LAMBDA, lam)
        out = one(big, _real_terms(big), *dims)
        if out.shape != lam.shape:
            out = np.array(np.broadcast_to(out, lam.shape))
    if few:
        flat = out.reshape(-1)
        coef = _tip_series_lists(tuple(float(v) for v in dims))[0 if hub == "clamped" else 1]
        if idx.size <= 4:
            for i, x in zip(idx.tolist(), lam.reshape(-1)[idx].tolist(), strict=True):
                flat[i] = -2.0 * _horner_scalar(coef, x**4)
        else:  # the same operations on an array (bit for bit: no FMA across numpy calls)
            flat[idx] = -2.0 * _horner(np.asarray(coef), lam.reshape(-1)[idx] ** 4)
        return out
    ra, ma, ja, ha = (np.broadcast_to(v, lam.shape)[small] if np.ndim(v) else v for v in dims)
    det, _, _, den = small_tip(lam[small] ** 4, (ra, ma, ja, ha))
    out[small] = -2.0 * (den if hub == "free" else det)
    return out


def characteristic_one_derivatives(
    lam: NDArray[np.float64], dims: tuple[float, float, float, float], hub: str
) -> NDArray[np.float64]:
    """:func:`characteristic_one` and its first three derivatives in λ, rows (f, f′, f″, f‴):
    what Halley's method on its roots steps with, and estimates its error from.

    Above λ = 1.5, f = Σ pᵢ(λ) Tᵢ over the scaled terms Tᵢ of :func:`_real_terms`, and the
    derivative of each Tᵢ is again a combination of the terms (:func:`_derivative_table`), so
    each derivative is Σ qᵢ(λ) Tᵢ with other polynomials qᵢ: the same three transcendental
    calls a point give all four, summed from one table of polynomials and one matrix product
    on the powers of λ, in cache-sized chunks of :data:`_TABLE_CHUNK` points. At and below
    λ = 1.5, the Taylor polynomial of :func:`tip_series` in μ = λ⁴ and the chain rule.
    ``dims``: one system (floats).
    """
    lam = np.asarray(lam, dtype=float).reshape(-1)
    key = dims if type(dims) is tuple else tuple(dims)  # floats, as the contract says
    k = (
        _high_from(lam, _HIGH_SPLIT)
        if lam.size >= _HIGH_SPLIT or (lam.size and lam[0] >= HIGH_LAMBDA)
        else lam.size
    )
    if k == 0:
        return _high_rows(_high_table(key, hub), lam)
    if k == lam.size:
        out = _full_rows(_derivative_table(key, hub), lam)
    else:  # a sorted array's high tail on its own path
        out = np.concatenate(
            [
                _full_rows(_derivative_table(key, hub), lam[:k]),
                _high_rows(_high_table(key, hub), lam[k:]),
            ],
            axis=1,
        )
    small = lam[:k] <= SMALL_LAMBDA
    if small.any():  # (λ ≤ 1.5 lies below any high tail)
        coef = _tip_series_lists(key)[0 if hub == "clamped" else 1]
        idx = np.flatnonzero(small)
        if idx.size <= 4:  # the one or two low roots a step carries: Python floats
            for i, x in zip(idx.tolist(), lam[idx].tolist(), strict=True):
                out[:, i] = _series_derivatives(coef, x)
        else:
            out[:, idx] = _series_derivatives(coef, lam[idx])
    return out


def _full_rows(table: NDArray[np.float64], lam: NDArray[np.float64]) -> NDArray[np.float64]:
    """Rows Σᵢ cₖᵢ(λ) Tᵢ for each block k of ``table``, in chunks of :data:`_TABLE_CHUNK`."""
    terms = np.empty((5, min(lam.size, _TABLE_CHUNK)))
    if lam.size <= _TABLE_CHUNK:
        return _full_sum(table, lam, terms)
    return np.concatenate(
        [
            _full_sum(table, x, terms[:, : x.size])
            for x in (lam[a : a + _TABLE_CHUNK] for a in range(0, lam.size, _TABLE_CHUNK))
        ],
        axis=1,
    )


def _full_sum(
    table: NDArray[np.float64], lam: NDArray[np.float64], terms: NDArray[np.float64]
) -> NDArray[np.float64]:
    _real_terms(lam, terms)
    c = (table @ powers(lam, table.shape[1])).reshape(-1, 5, lam.size)
    c *= terms
    out: NDArray[np.float64] = c.sum(axis=1)
    return out


#: λ from which :func:`characteristic_one` and :func:`characteristic_one_derivatives` take
#: the scaled terms as cos λ and sin λ alone. There e^{−2λ} < 2⁻¹⁸⁴, so the scaled
#: hyperbolic factors 1 ± e^{−2λ} are 1 exactly, and the term 2e^{−λ} ≤ 3.2e-28 is dropped
#: (its polynomial is of the size of the ch·c term's: ĥĵm̂λ⁸ + ĥλ⁴ against ĥĵm̂λ⁸ − k₄λ⁴
#: free, 1 + ĵm̂λ⁴ against 1 − ĵm̂λ⁴ clamped). So ``f⁽ᵏ⁾ = Aₖ(λ) cos λ + Bₖ(λ) sin λ``: two
#: transcendental calls a point and 2 polynomials a row, where the five terms take three
#: calls and 5. The two forms agree to rounding (7e-15 of the rows' size at most, on 300
#: random systems of the wide test ranges, λ from 64 to 3e4).
HIGH_LAMBDA = 64.0

#: Points on the two-term path at once (side by side on 1e5 points, derivatives: 4096
#: cost 1, 2048 1.2, 8192 1.2; the function alone: 4096 and 8192 alike, 2048 1.2).
_HIGH_CHUNK = 4096

#: Fewest points at λ ≥ HIGH_LAMBDA, at the end of an array, that go to the two-term path
#: when the points before them do not, for the derivatives and for the function alone:
#: fewer cost more in calls than the path saves (side by side on the first n roots, the
#: derivatives gain from n = 600 on, the function from n = 4000).
_HIGH_SPLIT = 512
_HIGH_SPLIT_ONE = 2048


def _high_from(lam: NDArray[np.float64], least: int) -> int:
    """Index from which ``lam`` (flat) takes the two-term path: 0 if every λ ≥
    :data:`HIGH_LAMBDA`; else the start of a tail of at least ``least`` points where all
    are, when all the rest are below (a sorted array, such as a root search's); else
    ``lam.size`` (none). Callers skip it (four numpy calls) where neither can hold: fewer
    than ``least`` points and the first below HIGH_LAMBDA."""
    high = lam >= HIGH_LAMBDA
    k = lam.size - int(np.count_nonzero(high))
    if k == 0 or (lam.size - k >= least and high[k:].all()):
        return k
    return lam.size


@functools.lru_cache(maxsize=64)
def _high_table(dims: tuple[float, float, float, float], hub: str) -> NDArray[np.float64]:
    """Coefficients (columns λ⁰ … λ⁸) of Aₖ, Bₖ with f⁽ᵏ⁾ = Aₖ cos λ + Bₖ sin λ for
    λ ≥ :data:`HIGH_LAMBDA`, rows (A₀, B₀, A₁, B₁, …, B₃).

    There the scaled terms of :func:`_real_terms` are ``(sh c + ch s, sh c − ch s, ch c,
    sh s) = (cos + sin, cos − sin, cos, sin)`` (the hyperbolic factors are 1) and 2e^{−λ}
    is dropped, so each block of :func:`_derivative_table` folds to A = c₁ + c₂ + c₃ and
    B = c₁ − c₂ + c₄. Remembered per system (read-only).
    """
    full = _derivative_table(dims, hub).reshape(4, 5, -1)
    a = full[:, 1] + full[:, 2] + full[:, 3]
    b = full[:, 1] - full[:, 2] + full[:, 4]
    out = np.stack([a, b], axis=1).reshape(8, -1)
    out.setflags(write=False)
    return out


def _high_rows(table: NDArray[np.float64], lam: NDArray[np.float64]) -> NDArray[np.float64]:
    """Rows ``Aₖ cos λ + Bₖ sin λ`` for each (A, B) pair of rows of ``table`` (λ ≥ 64)."""
    if lam.size <= _HIGH_CHUNK:
        return _high_sum(table, lam)
    return np.concatenate(
        [_high_sum(table, lam[a : a + _HIGH_CHUNK]) for a in range(0, lam.size, _HIGH_CHUNK)],
        axis=1,
    )


def _high_sum(table: NDArray[np.float64], lam: NDArray[np.float64]) -> NDArray[np.float64]:
    ab = (table @ powers(lam, table.shape[1])).reshape(-1, 2, lam.size)
    out: NDArray[np.float64] = ab[:, 0] * np.cos(lam)
    b = ab[:, 1]
    b *= np.sin(lam)
    out += b
    return out


def _series_derivatives(coef: list[float], lam: Any) -> Any:
    """f = −2 g(λ⁴) and f′, f″, f‴ from the Taylor coefficients of g (floats or an array).

    Horner's rule carries g and its first three derivatives in μ = λ⁴ at once; then
    ``f′ = −8λ³g′``, ``f″ = −2(16λ⁶g″ + 12λ²g′)``, ``f‴ = −2(64λ⁹g‴ + 144λ⁵g″ + 24λg′)``.
    """
    u = lam * lam
    mu = u * u
    p0, p1, p2, p3 = coef[-1], 0.0 * lam, 0.0 * lam, 0.0 * lam
    for ck in coef[-2::-1]:
        p3 = p3 * mu + p2
        p2 = p2 * mu + p1
        p1 = p1 * mu + p0
        p0 = p0 * mu + ck
    g1, g2, g3 = p1, 2.0 * p2, 6.0 * p3
    l3 = u * lam
    return (
        -2.0 * p0,
        -8.0 * l3 * g1,
        -2.0 * (16.0 * (l3 * l3) * g2 + 12.0 * u * g1),
        -2.0 * (64.0 * (l3 * l3 * l3) * g3 + 144.0 * (mu * lam) * g2 + 24.0 * lam * g1),
    )


#: Points :func:`characteristic_one_derivatives` sums its five-term table on at once: its
#: (20, n) temporaries stay in the 1 MB L2 cache (side by side on 1e4 and 1e5 points, 2048
#: cost 1, 1024 1.17–1.21, 4096 1.18–1.24 and 8192 1.26–2.05).
_TABLE_CHUNK = 2048


def _derivative(poly: NDArray[np.float64]) -> NDArray[np.float64]:
    """d/dλ of Σ pᵢ(λ) Tᵢ as the polynomials of the same five terms: rows i of ``poly`` (and
    of the result) are pᵢ's coefficients of λ⁰, λ¹, ….

    Each Tᵢ is 2e^{−λ} times an unscaled term whose derivative is again a term,
    ``(sh c + ch s)′ = 2 ch c``, ``(sh c − ch s)′ = −2 sh s``, ``(ch c)′ = sh c − ch s``,
    ``(sh s)′ = sh c + ch s`` (and 1′ = 0), and 2e^{−λ} gives −1 times the whole: so the new
    polynomials are ``pᵢ′ − pᵢ`` plus those the derivatives of the terms move in. On the
    whole table at once (numpy's ``polyder`` row by row cost 0.1 ms a derivative, three of
    them a quarter of a new system's first root search).
    """
    out = np.zeros_like(poly)
    out[:, :-1] = poly[:, 1:] * np.arange(1, poly.shape[1])  # pᵢ′ (one degree less)
    out -= poly
    out[1] += poly[4]  # (sh s)′ = sh c + ch s
    out[2] += poly[3]  # (ch c)′ = sh c − ch s
    out[3] += 2.0 * poly[1]  # (sh c + ch s)′ = 2 ch c
    out[4] -= 2.0 * poly[2]  # (sh c − ch s)′ = −2 sh s
    return out


@functools.lru_cache(maxsize=64)
def _derivative_table(dims: tuple[float, float, float, float], hub: str) -> NDArray[np.float64]:
    """Coefficients (rows; columns λ⁰ … λ⁸) of the polynomials with f⁽ᵏ⁾ = Σ cᵢ Tᵢ, rows
    5k … 5k + 4 for k = 0 … 3, Tᵢ the scaled terms of :func:`_real_terms`.

    f's are those of :func:`_df_real` (free) or :func:`_dc_real` (clamped); each next block
    is :func:`_derivative` of the one before (the degree never grows past 8). Remembered per
    system (read-only).
    """
    r, m, j, h = dims
    if hub == "free":
        p, q, w7 = 2 * m * r + r * r, h * m + j * m + 2 * j * r, h * j + j * m * r * r
        k4, k8, z, z6 = h + 2 * j + 2 * m * r * r, h * j * m, 2 * (m + r), 2 * (m + r) * j * r
        terms = [{4: -h, 8: -h * j * m}, {3: -p, 7: w7}, {1: 1.0, 5: -q}, {4: -k4, 8: k8}]
        terms.append({2: -z, 6: z6})
    else:
        terms = [{0: 1.0, 4: j * m}, {3: -j}, {1: m}, {0: 1.0, 4: -j * m}, {}]
    blocks = [np.array([[c.get(k, 0.0) for k in range(9)] for c in terms])]
    for _ in range(3):
        blocks.append(_derivative(blocks[-1]))
    out = np.concatenate(blocks)
    out.setflags(write=False)
    return out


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


def characteristic_analytic(lam: NDArray[Any], dims: Any, hub: str) -> NDArray[Any]:
    """Δ_f (free) or Δ_c (clamped), scaled as in :func:`characteristic_real`, for any dtype.

    The same functions of λ and the ratios, without the casts and masks of the real fast path,
    so that a complex step ``Im Δ(x + ih)/h`` gives the exact derivative (sensitivities).
    Each element takes the branch its real part falls in.
    """
    lam = np.asarray(lam)
    small = lam.real <= SMALL_LAMBDA
    dims = tuple(np.broadcast_to(np.asarray(d), lam.shape) for d in dims)
    out = np.empty(lam.shape, dtype=np.result_type(lam, *dims, float))
    if (~small).any():
        big = _characteristic_large(lam[~small], *(d[~small] for d in dims))
        out[~small] = big["Df" if hub == "free" else "Dc"]
    if small.any():
        mu = lam[small] ** 4
        det, _, _, den = small_tip(mu, tuple(d[small] for d in dims))
        out[small] = -2.0 * (den if hub == "free" else det)
    return out
