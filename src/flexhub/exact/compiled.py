"""Optional compiled kernels for long sweeps of θ/u and for the root search (numba:
``flexhub[fast]``).

The numpy path of θ/u on s = jω spends about as long on its ~40 elementwise multiply-adds
(one pass over memory each) as on the three transcendental calls it needs. The kernel here
does that arithmetic in one pass over the points, *after* numpy has computed the
transcendental values (e^{−λ}, cos λ, sin λ). Above λ = 1.5 it performs the same IEEE
operations in the same order as the numpy path (the scalar formulas are the numpy path's own
functions, compiled; no fastmath, so nothing is reassociated or fused into an FMA), so its
values are the numpy path's **bit for bit**: a test holds them equal with
``array_equal``. On the series range (λ ≤ 1.5) it sums the same two polynomials by Horner's
rule in the numpy path's order (:func:`~flexhub.exact.functions.horner_pair`), so there too:
θ/u on s = jω is the numpy path's bit for bit everywhere. At complex s there is no kernel:
numpy's complex multiply fuses multiply-adds (its SIMD loops), which a scalar loop does not
repeat, so a kernel's values would differ from the numpy path's in the last bits (up to
1.3e-15 relative, measured), and it bought 7 % over the in-place numpy formula
(:func:`~flexhub.exact.functions.hub_ratio_complex`). There, and for the fields (deflection,
slope, moment), the numpy paths run with the kernels on or off.

The root search of the natural frequencies evaluates Δ on a grid and refines each bracket by
Halley's method. On a hundred brackets the numpy path spends about 70 array operations a
Halley step, each costing more than its arithmetic, on the derivative table and the
bookkeeping; the kernel :func:`halley_brackets` takes one bracket at a time through the same
start, steps, stop test and bracket updates, and :func:`characteristic_one` evaluates the
search's first chunk of grid (up to 8192 points; beyond, at high λ, numpy's vectorised cosine
and sine cost less than scalar calls) on the same scalar formulas. They sum the numpy path's
polynomials by Horner's rule where numpy takes a matrix product, so a root may differ by an
ulp (tests hold the two within 2 ulps on every test system, and both to mpmath's roots).

Off unless asked for. The first use in a process imports numba (~0.3 s) and compiles the
kernel: θ/u's in ~0.6 s, not cached on disk (see :func:`_kernel`); the root search's in
2–3 s the first time, then loaded from numba's disk cache in ~0.4 s. That pays back only
over tens of millions of points (θ/u) or thousands of root searches (a design loop that asks
a new system for its first modes each time), so a short script is faster without it. Turn it on
with ``FLEXHUB_COMPILED=1`` in the environment or :func:`use`; ``FLEXHUB_COMPILED=0`` (or
unset) keeps the pure numpy paths. Asked for without numba installed, the first call that
would use it raises an ``ImportError`` that says how to install it.
"""

from __future__ import annotations

import math
import os
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..lti.roots import HALLEY_TOLERANCE, refine_brackets
from . import functions
from .functions import (
    HIGH_LAMBDA,
    SMALL_LAMBDA,
    _dc_real,
    _derivative_table,
    _df_real,
    _high_table,
    _tip_series_lists,
)

_ENV = "FLEXHUB_COMPILED"
_wanted: bool | None = None  # None: as the environment says
_kernels: dict[str, Any] = {}


def use(on: bool | None) -> None:
    """Use the compiled kernels (``True``), the numpy paths (``False``), or follow the
    environment variable ``FLEXHUB_COMPILED`` (``None``, the default)."""
    global _wanted
    if on is not None and not isinstance(on, bool):
        raise TypeError(f"on must be True, False or None, got {on!r}")
    _wanted = on


def wanted() -> bool:
    """Whether the compiled kernels are asked for (by :func:`use`, else the environment)."""
    if _wanted is not None:
        return _wanted
    value = os.environ.get(_ENV, "0").strip()
    if value not in ("", "0", "1"):
        raise ValueError(f"{_ENV} must be 0 or 1, got {value!r}")
    return value == "1"


def _numba() -> Any:
    try:
        import numba
    except ImportError as exc:  # asked for, not installed
        raise ImportError(
            f"compiled kernels were asked for ({_ENV}=1 or flexhub.exact.compiled.use(True)) "
            "but numba is not installed: pip install 'flexhub[fast]'"
        ) from exc
    return numba


# The kernels as plain Python over scalars, compiled on first use by :func:`_kernel`. They
# call the numpy path's own scalar formulas (_DC, _DF: _dc_real and _df_real compiled), so
# the operations and their order are the numpy path's.
_DC: Any = None
_DF: Any = None


def _hub_jw(
    w: Any,
    lam: Any,
    e: Any,
    c: Any,
    s: Any,
    r: Any,
    m: Any,
    j: Any,
    h: Any,
    scale: Any,
    wref: Any,
    cdet: Any,
    cden: Any,
    inertia: Any,
    small: Any,
    out: Any,
) -> None:
    k = 0  # the next point above `small`: e, c, s hold only those, in order
    for i in range(w.size):
        lm = lam[i]
        if lm > small:
            # _real_terms at one point: 2e^{−λ} and the products, scaled by 2e^{−λ}
            e1 = e[k]
            chs = e1 * e1
            shs = 1.0 - chs
            chs = chs + 1.0
            e1 = e1 * 2.0
            co = c[k]
            si = s[k]
            k += 1
            shc = shs * co
            chs_ = chs * si
            t = (e1, shc + chs_, shc - chs_, chs * co, shs * si)
            num = _DC(lm, t, r, m, j, h) * scale
            den = _DF(lm, t, r, m, j, h)
            out[i] = num / den if den != 0 else math.inf
            continue
        z = w[i] / wref
        mu = z * z
        if mu < 1e-200:  # the rigid double pole alone, as the numpy path
            out[i] = (-1.0 / inertia) / w[i] / w[i]
            continue
        det = cdet[-1]
        dp = cden[-1]
        for q in range(cdet.size - 2, -1, -1):  # Horner, as functions.horner_pair
            det = det * mu + cdet[q]
            dp = dp * mu + cden[q]
        out[i] = (scale * det) / (mu * dp) if dp != 0 else -math.inf


def _horner(row: Any, x: Any) -> Any:
    v = row[row.size - 1]
    for q in range(row.size - 2, -1, -1):
        v = v * x + row[q]
    return v


def _terms(x: Any) -> Any:
    """``2e^{−λ}`` and the scaled products of :func:`~flexhub.exact.functions._real_terms`
    at one λ, in its order of operations."""
    e1 = math.exp(-x)
    co, si = math.cos(x), math.sin(x)
    chs = e1 * e1
    shs = 1.0 - chs
    chs = chs + 1.0
    e1 = e1 * 2.0
    shc = shs * co
    chs_ = chs * si
    return e1, shc + chs_, shc - chs_, chs * co, shs * si


def _block(table: Any, b: int, x: Any, t: Any) -> Any:
    """Σᵢ pᵢ(λ) Tᵢ for the five polynomials of ``table`` from row ``b`` (Horner's rule)."""
    return (
        _HORNER(table[b], x) * t[0]
        + _HORNER(table[b + 1], x) * t[1]
        + _HORNER(table[b + 2], x) * t[2]
        + _HORNER(table[b + 3], x) * t[3]
        + _HORNER(table[b + 4], x) * t[4]
    )


def _pair(high: Any, b: int, x: Any, c: Any, s: Any) -> Any:
    """``A cos λ + B sin λ`` for the rows ``b``, ``b + 1`` of ``high``."""
    return _HORNER(high[b], x) * c + _HORNER(high[b + 1], x) * s


def _rows(x: Any, table: Any, high: Any, series: Any, small: Any, two: Any) -> Any:
    """``f, f′, f″, f‴`` of :func:`~flexhub.exact.functions.characteristic_one_derivatives`
    at one λ: the series in μ = λ⁴ and the chain rule at and below λ = 1.5; the five scaled
    terms with each polynomial of ``table``
    (:func:`~flexhub.exact.functions._derivative_table`) by Horner's rule below
    :data:`~flexhub.exact.functions.HIGH_LAMBDA`; ``A cos λ + B sin λ`` with the polynomials
    of ``high`` (:func:`~flexhub.exact.functions._high_table`) from there."""
    if x <= small:
        # functions._series_derivatives' operations in its order, copied rather than called:
        # a kernel cached on disk must not call another file's code (numba/numba#1833 would
        # keep a stale copy); the tests hold the two equal bit for bit
        u = x * x
        mu = u * u
        p0 = series[series.size - 1]
        p1 = 0.0 * x
        p2 = 0.0 * x
        p3 = 0.0 * x
        for q in range(series.size - 2, -1, -1):
            p3 = p3 * mu + p2
            p2 = p2 * mu + p1
            p1 = p1 * mu + p0
            p0 = p0 * mu + series[q]
        g1, g2, g3 = p1, 2.0 * p2, 6.0 * p3
        l3 = u * x
        return (
            -2.0 * p0,
            -8.0 * l3 * g1,
            -2.0 * (16.0 * (l3 * l3) * g2 + 12.0 * u * g1),
            -2.0 * (64.0 * (l3 * l3 * l3) * g3 + 144.0 * (mu * x) * g2 + 24.0 * x * g1),
        )
    if x >= two:
        c, s = math.cos(x), math.sin(x)
        return (
            _PAIR(high, 0, x, c, s),
            _PAIR(high, 2, x, c, s),
            _PAIR(high, 4, x, c, s),
            _PAIR(high, 6, x, c, s),
        )
    t = _TERMS(x)
    return (
        _BLOCK(table, 0, x, t),
        _BLOCK(table, 5, x, t),
        _BLOCK(table, 10, x, t),
        _BLOCK(table, 15, x, t),
    )


def _value(x: Any, table: Any, high: Any, series: Any, small: Any, two: Any) -> Any:
    """The first of :func:`_rows` alone, by the same operations (so the same double)."""
    if x <= small:  # (a few points of a grid)
        return _ROWS(x, table, high, series, small, two)[0]
    if x >= two:
        return _PAIR(high, 0, x, math.cos(x), math.sin(x))
    return _BLOCK(table, 0, x, _TERMS(x))


def _values(lam: Any, table: Any, high: Any, series: Any, small: Any, two: Any, out: Any) -> None:
    for i in range(lam.size):
        out[i] = _VALUE(lam[i], table, high, series, small, two)


def _inside(x: Any, lo: Any, up: Any) -> Any:
    """roots.py's ``_inside`` at one point: x if strictly inside (lo, up); one ulp inside an
    end that x is on or past by at most four ulps; else the midpoint."""
    if x > lo and x < up:
        return x
    if x >= up and x - up <= 4.0 * np.spacing(abs(up)):
        v = np.nextafter(up, lo)
        if v > lo and v < up:
            return v
    if x <= lo and lo - x <= 4.0 * np.spacing(abs(lo)):
        v = np.nextafter(lo, up)
        if v > lo and v < up:
            return v
    return 0.5 * (lo + up)


def _halley(
    lo_: Any,
    up_: Any,
    flo_: Any,
    fup_: Any,
    start: Any,
    table: Any,
    high: Any,
    series: Any,
    small: Any,
    two: Any,
    tolerance: Any,
    out: Any,
) -> None:
    """:func:`~flexhub.lti.roots.halley_brackets` one bracket at a time, on :func:`_rows`:
    the same start, steps, stop and bracket. Where 30 steps leave a bracket open, NaN, and
    the bracket as they left it (and f at its ends) in ``lo_``, ``up_``, ``flo_``, ``fup_``."""
    for i in range(lo_.size):
        lo, up, flo, fup = lo_[i], up_[i], flo_[i], fup_[i]
        pos_lo = flo > 0
        x = start[i]
        if not (x > lo and x < up):  # (NaN: no start given) the regula falsi point
            x = (lo * fup - up * flo) / (fup - flo)
        x = _INSIDE(x, lo, up)
        res = math.nan
        for _ in range(30):
            f, d1, d2, d3 = _ROWS(x, table, high, series, small, two)
            if f == 0.0:
                res = x
                break
            t = f / d1
            c2 = d2 / d1
            c2 *= 0.5
            step = t / (1.0 - t * c2)
            xn = x - step
            a = abs(step)
            tol = np.spacing(abs(x))
            left = abs(d3 / d1) * (1.0 / 6.0) + c2 * c2
            left *= a * a * a
            if (left <= tolerance * tol and a <= 2.0**-10) or a <= 4.0 * tol:
                res = xn
                break
            if (f > 0) == pos_lo:  # the root is in (x, up]
                lo, flo = x, f
            else:
                up, fup = x, f
            x = _INSIDE(xn, lo, up)
        out[i] = res
        if math.isnan(res):
            lo_[i], up_[i], flo_[i], fup_[i] = lo, up, flo, fup


_SOURCES = {"hub_jw": _hub_jw, "halley": _halley, "values": _values}
_CACHED = ("halley", "values")
_HORNER: Any = None
_TERMS: Any = None
_BLOCK: Any = None
_PAIR: Any = None
_ROWS: Any = None
_VALUE: Any = None
_INSIDE: Any = None


def _kernel(name: str) -> Any:
    """The compiled kernel ``name``, compiled on its first use in the process."""
    global _DC, _DF, _HORNER, _TERMS, _BLOCK, _PAIR, _ROWS, _VALUE, _INSIDE
    k = _kernels.get(name)
    if k is None:
        nb = _numba()
        if _DC is None:
            _DC = nb.njit(inline="always")(_dc_real)
            _DF = nb.njit(inline="always")(_df_real)
        if _ROWS is None:
            _HORNER = nb.njit(_horner)
            _TERMS = nb.njit(_terms)
            _BLOCK = nb.njit(_block)
            _PAIR = nb.njit(_pair)
            _ROWS = nb.njit(_rows)
            _VALUE = nb.njit(_value)
            _INSIDE = nb.njit(_inside)
        # no disk cache for θ/u's: numba's does not see a change in functions defined in
        # another file (numba/numba#1833), and it calls functions.py's formulas. The root
        # search's are this file's code alone (their tables and bounds are arguments), and
        # compiling them costs 2-3 s where loading them costs ~0.4
        k = _kernels[name] = nb.njit(nogil=True, cache=name in _CACHED)(_SOURCES[name])
    return k


def hub_angle_jw(
    w: NDArray[np.float64],
    lam: NDArray[np.float64],
    dims: tuple[float, float, float, float],
    scale: float,
    wref: float,
    coef: NDArray[np.float64],
    inertia: float,
) -> NDArray[np.complex128]:
    """θ̄/ū on s = jω, ω = ``w`` > 0 and λ = √(ω/ω_ref) = ``lam``, both branches in one pass.

    Above λ = 1.5: the product forms of ``ExactModel._hub_angle_axis`` on numpy's e^{−λ},
    cos λ and sin λ; at and below, the polynomials ``coef``
    (:func:`~flexhub.exact.functions.tip_series`, det and Den′ in μ) by Horner's rule as
    :func:`~flexhub.exact.functions.horner_pair` sums them: both **bit for bit** the numpy
    path's. ``scale`` is L/EI, ``inertia`` J (the rigid double pole −1/(Jω²) below
    μ = 1e-200).
    """
    w = np.ascontiguousarray(w, dtype=float).reshape(-1)
    lam = np.ascontiguousarray(lam, dtype=float).reshape(-1)
    big = lam[lam > SMALL_LAMBDA]
    e = np.exp(np.negative(big))
    c, s = np.cos(big), np.sin(big)
    out = np.empty(w.shape, dtype=complex)
    cdet, cden = (np.ascontiguousarray(v) for v in coef)
    _kernel("hub_jw")(w, lam, e, c, s, *dims, scale, wref, cdet, cden, inertia, SMALL_LAMBDA, out)
    return out


def _tables(
    dims: tuple[float, float, float, float], hub: str
) -> tuple[tuple[float, float, float, float], tuple[NDArray[np.float64], ...]]:
    r, m, j, h = (float(v) for v in dims)
    key = (r, m, j, h)
    series = np.asarray(_tip_series_lists(key)[0 if hub == "clamped" else 1])
    return key, (_derivative_table(key, hub), _high_table(key, hub), series)


def characteristic_one(
    lam: NDArray[np.float64], dims: tuple[float, float, float, float], hub: str
) -> NDArray[np.float64]:
    """:func:`~flexhub.exact.functions.characteristic_one` of one system at each λ (flat),
    one point at a time: the f that :func:`halley_brackets` steps on, to the last bit (the
    numpy function's in its last bits). What the first chunk of a root search's grid (up to
    8192 points) is evaluated on with the kernels on: beyond, at high λ, numpy's vectorised
    cosine and sine cost less than the scalar calls do."""
    _, (table, high, series) = _tables(dims, hub)
    lam = np.ascontiguousarray(lam, dtype=float).reshape(-1)
    out = np.empty(lam.size)
    _kernel("values")(lam, table, high, series, SMALL_LAMBDA, HIGH_LAMBDA, out)
    return out


def halley_brackets(
    dims: tuple[float, float, float, float],
    hub: str,
    lo: NDArray[np.float64],
    up: NDArray[np.float64],
    values: tuple[NDArray[np.float64], NDArray[np.float64]],
    start: NDArray[np.float64] | None = None,
) -> NDArray[np.float64]:
    """The root of :func:`~flexhub.exact.functions.characteristic_one` in each bracket, as
    :func:`~flexhub.lti.roots.halley_brackets` refines it on
    :func:`~flexhub.exact.functions.characteristic_one_derivatives`, compiled: one bracket
    at a time through the same start, steps, stop test and bracket updates, where the numpy
    path spends about 70 array operations a step (~1 us each on a hundred brackets) on the
    bookkeeping and the derivative table. Its f, f′, f″ and f‴ are the numpy path's on the
    series branch (λ ≤ 1.5) bit for bit; above, they sum the same polynomials by Horner's rule
    where numpy takes a matrix product, and take the two-term forms from λ = 64 on however
    the points are grouped, so they differ in the last bits and a root may differ by an ulp
    (tests hold the two to 2 ulps). A bracket that 30 steps leave open is finished by
    :func:`~flexhub.lti.roots.refine_brackets` from where they left it, as there.
    """
    # copies: the kernel leaves the brackets it could not close in them, narrowed
    lo = np.array(lo, dtype=float).reshape(-1)
    up = np.array(up, dtype=float).reshape(-1)
    flo, fup = (np.array(v, dtype=float).reshape(-1) for v in values)
    st = (
        np.full(lo.size, np.nan)
        if start is None
        else np.ascontiguousarray(start, dtype=float).reshape(-1)
    )
    key, tables = _tables(dims, hub)
    out = np.empty(lo.size)
    _kernel("halley")(
        lo, up, flo, fup, st, *tables, SMALL_LAMBDA, HIGH_LAMBDA, HALLEY_TOLERANCE, out
    )
    open_ = np.flatnonzero(np.isnan(out))
    if open_.size:
        out[open_] = refine_brackets(
            lambda z: functions.characteristic_one(z, key, hub),
            lo[open_],
            up[open_],
            values=(flo[open_], fup[open_]),
        )
    return out
