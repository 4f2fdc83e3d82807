"""Gain, phase and delay margins on the loop gain L(jω), with its jω-axis poles indented.

The undamped structure puts poles of L on the jω axis (the rigid body at 0 and every
flexible mode). There L passes through infinity, and its phase turns by −180° along the small
indentation to the right of the pole, as the Nyquist contour does; a crossing of the negative
real axis there happens at infinite magnitude and is not a finite gain margin. So the axis is
cut at those poles (certified by mode counting for the exact model) into open intervals on
which L is analytic; in each, crossings are bracketed on a grid clustered towards both ends
and then solved to machine precision on the exact L, all brackets at once, by the
safeguarded Illinois iteration that refines the natural frequencies:

* gain crossovers: |L(jω)| = 1; phase margin ``PM = mod(∠L, 360°) − 180°`` (python-control's
  convention), delay margin ``PM/ω`` where PM > 0;
* phase crossovers: Im L(jω) = 0 with Re L < 0; gain margin ``1/|L|``;
* the stability (vector) margin ``min |1 + L(jω)|`` over the range.

An undamped structure crosses |L| = 1 near every resonance, however high, so the crossings
are listed up to ``omega_max`` (default: past the tenth flexible mode); the headline margins
are python-control's choices among them (smallest |PM|, the GM nearest 1 on a log scale).
"""

from __future__ import annotations

import itertools
import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import minimize_scalar

from ..exact.transfer import DampedSystemWarning
from ..lti.roots import refine_brackets

FArray = NDArray[np.float64]

#: Grid points per interval between consecutive axis poles (clustered towards the ends).
POINTS_PER_INTERVAL = 40


@dataclass(frozen=True)
class Margins:
    """Stability margins of a loop gain, as python-control's ``stability_margins``.

    Parameters
    ----------
    gain_margin
        Headline gain margin (factor; inf if no finite phase crossover).
    phase_margin
        Headline phase margin (deg).
    delay_margin
        Smallest ``PM/ω_c`` over crossovers with PM > 0 (s); inf if none.
    stability_margin
        ``min |1 + L(jω)|`` over the range.
    phase_crossover
        ω of the headline gain margin (rad/s; nan if none).
    gain_crossover
        ω of the headline phase margin (rad/s; nan if none).
    gain_crossovers, phase_margins
        Every gain crossover in the range (rad/s) and its phase margin (deg).
    phase_crossovers, gain_margins
        Every phase crossover (rad/s) and its gain margin.
    axis_poles
        The jω-axis poles (rad/s) at which L was indented.
    omega_max
        Upper end of the range searched (rad/s).
    """

    gain_margin: float
    phase_margin: float
    delay_margin: float
    stability_margin: float
    phase_crossover: float
    gain_crossover: float
    gain_crossovers: FArray
    phase_margins: FArray
    phase_crossovers: FArray
    gain_margins: FArray
    axis_poles: FArray
    omega_max: float

    def as_dict(self) -> dict[str, Any]:
        """Plain floats and lists (JSON-ready; inf and nan become None)."""

        def clean(v: Any) -> Any:
            if isinstance(v, np.ndarray):
                return [clean(x) for x in v.tolist()]
            v = float(v)
            return v if np.isfinite(v) else None

        return {k: clean(v) for k, v in self.__dict__.items()}


def _grid(a: float, b: float, n: int) -> FArray:
    """Points in the open interval (a, b), clustered geometrically towards both ends."""
    u = 0.5 * (1.0 - np.cos(np.linspace(0.0, np.pi, n + 2)[1:-1]))  # Chebyshev–Lobatto
    # a second level of clustering: the ends are where L grows without bound
    u = np.concatenate([u, 10.0 ** -np.arange(3, 13, 1.0), 1.0 - 10.0 ** -np.arange(3, 13, 1.0)])
    u = np.unique(np.clip(u, 1e-13, 1 - 1e-13))
    return a + (b - a) * u


def _solve(f: Any, lo: FArray, up: FArray) -> FArray:
    """The sign change of f in every bracket [lo, up] at once, to the last bit.

    f is called as ``f(x, idx)``: the brackets still open and their indices into lo/up.
    """
    if lo.size == 0:
        return np.zeros(0)
    return refine_brackets(lambda x, idx: np.asarray(f(x, idx), dtype=float), lo, up, indexed=True)


def margins(loop: Any, omega_max: float | None = None) -> Margins:
    """The stability margins of ``loop`` (a :class:`~flexhub.feedback.ClosedLoop`).

    Parameters
    ----------
    loop
        The closed loop; its ``loop_gain`` and ``axis_poles`` are used.
    omega_max
        Upper end of the range (rad/s); default 1.2 times the tenth flexible frequency (or
        the model's highest).
    """
    model = loop.model
    if omega_max is None:
        with warnings.catch_warnings():  # undamped frequencies set the range, damped or not
            warnings.simplefilter("ignore", DampedSystemWarning)
            try:
                w = model.natural_frequencies(10)
            except ValueError:
                w = model.natural_frequencies(None)
        omega_max = 1.2 * float(w[-1])
    wmax = float(omega_max)
    if not (np.isfinite(wmax) and wmax > 0):
        raise ValueError(f"omega_max = {omega_max!r} is out of range: it must be > 0 (rad/s)")
    poles = loop.axis_poles(wmax)
    poles = poles[poles <= wmax]
    edges = np.unique(np.concatenate([poles, [wmax]]))
    if edges[0] > 0:
        edges = np.concatenate([[0.0], edges])

    def lg(w: FArray) -> NDArray[np.complex128]:
        return np.asarray(loop.loop_gain(1j * np.asarray(w, dtype=float)), dtype=complex)

    # bracket on the grids of every interval at once, then solve all brackets together
    grids = []
    for a, b in itertools.pairwise(edges):
        lo = a if a > 0 else b * 1e-6  # below the rigid pole at 0: start well inside
        w = _grid(lo, b, POINTS_PER_INTERVAL)
        if b == wmax and not np.any(np.isclose(poles, wmax)):
            w = np.concatenate([w, [wmax]])
        grids.append(w)
    w_all = np.concatenate(grids)
    g_all = lg(w_all)
    seg = np.concatenate([np.full(w.size, i) for i, w in enumerate(grids)])
    ok = np.isfinite(g_all)
    same = (seg[:-1] == seg[1:]) & ok[:-1] & ok[1:]  # neighbours within one interval
    mag = np.log(np.abs(np.where(ok, g_all, 1.0)))
    i_c = np.flatnonzero(same & (np.sign(mag[:-1]) * np.sign(mag[1:]) < 0))
    im = g_all.imag
    neg = (g_all.real[:-1] < 0) | (g_all.real[1:] < 0)
    i_p = np.flatnonzero(same & neg & (np.sign(im[:-1]) * np.sign(im[1:]) < 0))
    # both kinds of crossing in one vectorised solve: log|L| = 0 first, then Im L = 0
    nc = i_c.size

    def crossing(x: FArray, idx: FArray) -> FArray:
        # brackets [0, nc) are gain crossings (log|L| = 0), the rest phase crossings (Im L = 0)
        v = lg(x)
        gain = idx < nc
        return np.where(gain, np.log(np.abs(np.where(gain, v, 1.0))), v.imag)

    both = _solve(crossing, w_all[np.r_[i_c, i_p]], w_all[np.r_[i_c, i_p] + 1])
    wc_a, wp_a = both[:nc], both[nc:]
    if wp_a.size:
        lp = lg(wp_a)
        ref = np.maximum(np.abs(g_all[i_p]), np.abs(g_all[i_p + 1]))
        # L through the origin (a zero of G) is not a crossing of the negative real axis
        wp_a = wp_a[(lp.real < 0) & (np.abs(lp) > 1e-9 * ref)]
    d = np.where(ok, np.abs(1.0 + g_all), np.inf)
    j = int(np.argmin(d))
    sm_best = (float(d[j]), float(w_all[j]))
    lo_j, hi_j = w_all[max(j - 1, 0)], w_all[min(j + 1, w_all.size - 1)]
    if hi_j > lo_j and seg[max(j - 1, 0)] == seg[min(j + 1, w_all.size - 1)]:
        r = minimize_scalar(
            lambda x: float(np.abs(1.0 + lg(np.array([x]))[0])),
            bounds=(lo_j, hi_j),
            method="bounded",
            options={"xatol": 1e-12 * hi_j},
        )
        sm_best = min(sm_best, (float(r.fun), float(r.x)))
    wc_a, wp_a = np.sort(wc_a), np.sort(wp_a)
    pm = np.remainder(np.degrees(np.angle(lg(wc_a))), 360.0) - 180.0 if wc_a.size else np.zeros(0)
    gm = 1.0 / np.abs(lg(wp_a)) if wp_a.size else np.zeros(0)
    if pm.size:
        k = int(np.argmin(np.abs(pm)))
        pm_h, wc_h = float(pm[k]), float(wc_a[k])
    else:
        pm_h, wc_h = float("inf"), float("nan")
    if gm.size:
        k = int(np.argmin(np.abs(np.log(gm))))
        gm_h, wp_h = float(gm[k]), float(wp_a[k])
    else:
        gm_h, wp_h = float("inf"), float("nan")
    pos = pm > 0
    dm = float(np.min(np.radians(pm[pos]) / wc_a[pos])) if pos.any() else float("inf")
    return Margins(gm_h, pm_h, dm, float(sm_best[0]), wp_h, wc_h, wc_a, pm, wp_a, gm, poles, wmax)
