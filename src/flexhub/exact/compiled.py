"""Optional compiled kernels for long sweeps of θ/u (numba: ``flexhub[fast]``).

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

Off unless asked for. The first use in a process imports numba (~0.3 s) and compiles the
kernel (~0.6 s; not cached on disk, see :func:`_kernel`); that pays back only over tens of
millions of points, so a short script is faster without it. Turn it on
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

from .functions import SMALL_LAMBDA, _dc_real, _df_real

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


_SOURCES = {"hub_jw": _hub_jw}


def _kernel(name: str) -> Any:
    """The compiled kernel ``name``, compiled on its first use in the process."""
    global _DC, _DF
    k = _kernels.get(name)
    if k is None:
        nb = _numba()
        if _DC is None:
            _DC = nb.njit(inline="always")(_dc_real)
            _DF = nb.njit(inline="always")(_df_real)
        # no disk cache: numba's does not see a change in functions defined in another file
        # (numba/numba#1833), and these call functions.py's formulas
        k = _kernels[name] = nb.njit(nogil=True)(_SOURCES[name])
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
