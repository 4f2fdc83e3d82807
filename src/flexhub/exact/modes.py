"""Exact natural frequencies, certified mode counting, mode shapes and modal models.

Counting (Wittrick–Williams)
----------------------------
For real ω the assembled dynamic stiffness matrix of hub + beam + tip is real symmetric. The
number of natural frequencies below ω is ``J = J₀ + s{K(ω)}``: J₀ counts the beam's
clamped–clamped frequencies (closed form in :func:`functions.clamped_clamped_count`) and s{K}
is the number of negative eigenvalues of K(ω). With the hub held fixed, K is the 2×2 tip
matrix (DOFs w(L), w'(L)), whose pivots have the signs of ``P1·Dcc`` and ``Δ_c·P1``. With the
hub free, the hub DOF adds one pivot, the Schur complement, which is the hub torque per unit
hub rotation ``T = (EI/L) Δ_f/Δ_c``. Sylvester's law of inertia turns these signs into the
exact count. The rigid-body mode at ω = 0 is not counted.

Roots
-----
The scaled Δ_f (free) or Δ_c (clamped) is evaluated on a grid in λ, chunk by chunk of cells;
if exactly J(top) cells show a sign change, each holds one root and no other cell any (the
certificate: one count). Otherwise every cell is counted and the crowded ones are split until
each holds one. The cells are π/32 wide below 8π and π/2 above; past the first chunk, where
the roots are π apart but for a phase drifting as a/λ, the grid points are the midpoints
between predicted roots (one a root, :func:`_phase_aligned`) for as long as every cell shows
its sign change. Each root is refined to the last bit by Halley's method kept in its bracket
(:func:`~flexhub.lti.roots.halley_brackets`, on f and its first three derivatives, which also
say when the last step has left an error far below an ulp; safeguarded regula falsi,
Anderson–Björck, for any bracket it leaves open). Δ is continuous (the scaled function is Δ
times a positive factor, which jumps at λ = 1.5 where the series takes over, so its sign is
Δ's) and changes sign once in each such cell, so no root is skipped or found twice, at any
mode number: the scaled forms neither overflow nor cancel. With the compiled kernels on
(:mod:`~flexhub.exact.compiled`), the first chunk's grid and every Halley step run in them,
the rest as above.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..lti.modal import ModalModel
from ..lti.roots import halley_brackets, refine_brackets
from ..model import Hub, Model, ModeShapes
from ..system import HubBeam
from . import bvp, compiled
from .functions import (
    SMALL_LAMBDA,
    characteristic_one,
    characteristic_one_derivatives,
    characteristic_real,
    clamped_clamped_count,
    large_forms,
)

Dims = tuple[float, float, float, float]
FArray = NDArray[np.float64]


def count_below(dims: Dims, lam: FArray, hub: Hub) -> NDArray[np.int64]:
    """Number of flexible natural frequencies with wavenumber below λ (λ = kL ≥ 0)."""
    lam = np.asarray(lam, dtype=float)
    c = characteristic_real(lam, *dims)
    jc = (
        clamped_clamped_count(lam)
        + (c["P1"] * c["Dcc"] < 0).astype(np.int64)
        + (c["Dc"] * c["P1"] < 0).astype(np.int64)
    )
    if hub == "free":
        jc = jc + (c["Df"] * c["Dc"] < 0).astype(np.int64) - 1
    return np.where(lam > 0, jc, 0)


def count_below_one(dims: Dims, lam: float, hub: Hub) -> int:
    """:func:`count_below` at one λ > 1.5 on Python floats: the count at the top of a root
    search, ~10 us where the same formulas on a one-element array cost ~75.

    The product forms of :func:`~flexhub.exact.functions.characteristic_real`
    (:func:`~flexhub.exact.functions.large_forms`, the same operations) on ``math``'s
    exponentials and cosine, and the closed form of
    :func:`~flexhub.exact.functions.clamped_clamped_count`.
    """
    if not lam > SMALL_LAMBDA:
        return int(count_below(dims, np.array([lam]), hub)[0])
    r, m, j, h = (float(v) for v in dims)
    e2, e1 = math.exp(-2.0 * lam), 2.0 * math.exp(-lam)
    c = large_forms(lam, lam, e2, e1, math.cos(lam), math.sin(lam), r, m, j, h)
    Dc, Df, Dcc, P1 = c["Dc"], c["Df"], c["Dcc"], c["P1"]
    # clamped_clamped_count's closed form; its 2e^{−λ} − (1 + e^{−2λ}) cos λ is Dcc itself
    i = math.floor(lam / math.pi)
    j0 = i - (1 - (1 if i % 2 == 0 else -1) * (1 if Dcc >= 0 else -1)) // 2
    count = j0 + int(P1 * Dcc < 0) + int(Dc * P1 < 0)
    if hub == "free":
        count += int(Df * Dc < 0) - 1
    return count


#: Points a characteristic function is evaluated on at once: its ~30 temporaries of this
#: many doubles stay in cache (on 2e5 points at once it costs 3.5x what it does on 1e5).
_CHUNK = 8192


def _char(dims: Dims, lam: FArray, hub: Hub) -> FArray:
    """:func:`characteristic_one` in cache-sized chunks of ``lam`` (one system)."""
    if lam.size <= _CHUNK:
        return characteristic_one(lam, dims, hub)
    return np.concatenate(
        [characteristic_one(lam[i : i + _CHUNK], dims, hub) for i in range(0, lam.size, _CHUNK)]
    )


#: Width of the cells whose ends are compared (roots are about π apart at high λ).
_CELL = np.pi / 2


def natural_lambdas(dims: Dims, n: int, hub: Hub) -> FArray:
    """Wavenumbers λ₁ < … < λₙ of the first n flexible modes.

    The certificate is the mode count J(hi) at the top of a grid of cells: if exactly J(hi)
    cells show a sign change of Δ (whose zeros are the natural frequencies), each of them
    holds exactly one root and no other cell holds any, since a sign change means at least
    one root in its cell. That costs one evaluation of Δ per grid point and the count at one
    point; where it does not hold (two roots in a cell, a double root, a root on the grid),
    :func:`_isolated_by_counting` counts every cell and splits those that hold several.
    """
    hi = (n + 2) * np.pi
    while (top := count_below_one(dims, hi, hub)) < n:
        hi *= 1.5
    # cells of π/32 below 8π, where the low modes curve the most over a cell (from there
    # Halley's first step leaves them within reach of a second, as it does the rest), and
    # of _CELL above
    fine = min(8 * np.pi, hi)
    grid = _grid(fine, hi)
    # chunk by chunk of cells, each refined as soon as its signs are known: every temporary
    # stays cache-sized, and off fresh pages (at 1e5 roots, page faults on the large
    # temporaries took a quarter of the time here)
    roots: list[FArray] = []
    changes = 0
    g = np.empty(0)  # Δ on the chunk before
    # up to _TWO_PHASE_CELLS cells (~2000 roots) one chunk, where the calls of a second
    # phase would cost more than they save; beyond, a short first chunk and then one grid
    # point a root
    first = _FIRST_CHUNK if grid.size - 1 > _TWO_PHASE_CELLS else _CHUNK
    ends = [*range(first, grid.size - 1, _CHUNK), grid.size - 1]
    for a, e in zip([0, *ends[:-1]], ends, strict=True):
        found = sum(r.size for r in roots)
        if a and found >= _PHASE_FIT:
            # past the first chunk: one grid point a root, between predicted roots, for as
            # long as every cell shows its sign change; then cells of _CELL again
            aligned = _phase_aligned(dims, n, hub, np.concatenate(roots), grid[a], g[-1], hi)
            if aligned is None:
                return _isolated_by_counting(dims, n, hub, grid)
            new, more, start = aligned
            roots.append(new)
            changes += more
            if start < hi:
                rest = np.linspace(start, hi, int(np.ceil((hi - start) / _CELL)) + 1)
                for b in range(0, rest.size - 1, _CHUNK):
                    if (more := _search(dims, n, hub, rest[b : b + _CHUNK + 1], roots)) < 0:
                        return _isolated_by_counting(dims, n, hub, grid)
                    changes += more
            break
        gs = grid[a : e + 1]
        g = (compiled.characteristic_one if compiled.wanted() else characteristic_one)(
            gs, dims, hub
        )
        if (more := _search(dims, n, hub, gs, roots, g)) < 0:
            return _isolated_by_counting(dims, n, hub, grid)
        changes += more
    if changes != top:
        return _isolated_by_counting(dims, n, hub, grid)
    return np.concatenate(roots)


def _grid(fine: float, hi: float) -> FArray:
    """256 cells from 0 to ``fine``, and cells of about :data:`_CELL` from there to ``hi``:
    ``np.linspace``'s points to the last bit (its steps, as scaled integers), in three array
    operations where two calls of it and a concatenation take ~15 us."""
    cells = int(np.ceil((hi - fine) / _CELL))
    grid = np.arange(257.0 + cells)
    grid[:256] *= fine / 256
    if cells:
        top = grid[256:]
        top -= 256.0
        top *= (hi - fine) / cells
        top += fine
    grid[-1] = hi
    return grid


def _search(
    dims: Dims, n: int, hub: Hub, gs: FArray, roots: list[FArray], g: FArray | None = None
) -> int:
    """The cells of ``gs`` whose ends differ in sign, refined (up to n roots in all) and
    appended to ``roots``; the number of such cells, or −1 if Δ is 0 at a grid point.
    ``g``: Δ on ``gs`` where the caller has it."""
    if g is None:
        g = characteristic_one(gs, dims, hub)
    sg = np.sign(g)
    if not np.all(sg):
        return -1
    cells = np.flatnonzero(sg[:-1] * sg[1:] < 0)
    i = cells[: n - sum(r.size for r in roots)]
    if i.size:
        roots.append(_refine(dims, hub, gs[i], gs[i + 1], (g[i], g[i + 1])))
    return int(cells.size)


def _refine(
    dims: Dims,
    hub: Hub,
    lo: FArray,
    up: FArray,
    values: tuple[FArray, FArray],
    start: FArray | None = None,
) -> FArray:
    """The root in each bracket by Halley's method on Δ and its derivatives: the numpy path
    (:func:`~flexhub.lti.roots.halley_brackets`), or its compiled twin
    (:func:`~flexhub.exact.compiled.halley_brackets`) where the kernels are asked for."""
    if compiled.wanted():
        return compiled.halley_brackets(dims, hub, lo, up, values, start)
    return halley_brackets(
        lambda lam: characteristic_one_derivatives(lam, dims, hub),
        lo,
        up,
        values=values,
        start=start,
    )


#: Roots found before the grid goes over to one point a root (:func:`_phase_aligned`); the
#: phase is fitted over the last half of them.
_PHASE_FIT = 256

#: Cells of the first chunk where the grid has more than _TWO_PHASE_CELLS: ~500 roots, up
#: to λ ≈ 1600, before one point a root. Side by side at 1e4 roots (in pairs of processes):
#: 1024 cells 4.75–4.86× one function, 2048 5.1–5.3×, 8192 5.5×; at 1e5 4.2, 4.35 and 4.35×.
_FIRST_CHUNK = 1024

#: Cells from which the search has two phases. Side by side with one chunk, in pairs of
#: processes: 1000 roots 8.5–9.7× one function against 7.6× (with a first chunk of 1024 or
#: 2048 cells), 1500 alike, 2000 6.4–6.8× against 6.8–7.0×, 3000 5.9× against 6.6×.
_TWO_PHASE_CELLS = 4096


def _phase_aligned(
    dims: Dims, n: int, hub: Hub, found: FArray, start: float, fstart: float, hi: float
) -> tuple[FArray, int, float] | None:
    """Roots above ``start`` (a grid point past the last root found) on a grid of one point
    a root: the roots, the number of cells with a sign change, and where the grid stopped
    (``hi``, or the start of the first chunk where a cell did not change sign, from which
    the caller goes on with cells of π/2). None if Δ is 0 at a grid point.

    At high λ the roots are π apart but for a phase that drifts as a/λ (the next terms of the
    asymptotic expansion are of order 1/λ²): a is fitted to the last root found and the one 128
    before it, again after each chunk, which predicts the 4096 roots after λ ≈ 1600 to within
    7e-7 for most test systems (4e-5 for the SI one, 3e-3 for the soft hub), and those after λ ≈
    1.3e4 to within 5e-10 (2e-7, 1e-5). The grid points are the midpoints between predicted
    roots, one a root where cells of π/2 take two, and each bracket's Halley iteration starts at
    its predicted root, from where one step finishes it. A chunk is kept only if every one of
    its cells changes sign (each then holds an odd number of roots, and the caller's count at
    ``hi`` makes it one); where the expansion does not hold yet (a phase still turning, as with
    a tip inertia that only counts at λ ~ 1e4), a cell without a sign change ends it. The
    certificate is the caller's, unchanged: a poor prediction costs Halley steps or cells of
    π/2, never a root.
    """
    m = _PHASE_FIT // 2
    last = float(found[-1])
    prev = float(found[-1 - m])
    drift = (last - prev - m * np.pi) / (1.0 / last - 1.0 / prev)
    k = np.arange(1.0, _CHUNK // 2 + 1)
    roots: list[FArray] = []
    left = n - found.size
    changes = 0
    while True:
        base = last + k * np.pi
        pred = base + drift * (1.0 / base - 1.0 / last)
        mid = pred + 0.5 * np.pi  # between each predicted root and the next
        end = np.searchsorted(mid, hi)
        points = np.append(mid[:end], hi) if end < mid.size else mid
        g = characteristic_one(points, dims, hub)
        if not (np.all(g) and fstart):
            return None
        lo_g = np.concatenate([[fstart], g[:-1]])
        cells = np.flatnonzero((lo_g > 0) != (g > 0))
        if cells.size < points.size:  # not one root a cell: cells of π/2 from here
            break
        changes += cells.size
        i = cells[:left]
        if i.size:
            lo_pts = np.concatenate([[start], points[:-1]])
            roots.append(_refine(dims, hub, lo_pts[i], points[i], (lo_g[i], g[i]), pred[i]))
            left -= i.size
        start, fstart = float(points[-1]), float(g[-1])
        if end < mid.size:
            break
        if i.size == points.size > m:  # the phase again, from this chunk's roots
            last, prev = float(roots[-1][-1]), float(roots[-1][-1 - m])
            drift = (last - prev - m * np.pi) / (1.0 / last - 1.0 / prev)
        else:  # (no roots needed any more) on from this chunk's last predicted root
            last = float(pred[-1])
    return (np.concatenate(roots) if roots else np.empty(0)), changes, start


def _isolated_by_counting(dims: Dims, n: int, hub: Hub, grid: FArray) -> FArray:
    """The first n roots, each isolated by counting every cell and splitting the crowded."""
    cnt = count_below(dims, grid, hub)
    lo, up = grid[:-1], grid[1:]
    clo, cup = cnt[:-1], cnt[1:]
    keep = (cup > clo) & (clo < n)
    lo, up, clo, cup = lo[keep], up[keep], clo[keep], cup[keep]
    # Split cells holding several roots until each holds exactly one.
    for _ in range(200):
        multi = cup - clo > 1
        if not multi.any():
            break
        mid = 0.5 * (lo[multi] + up[multi])
        cm = count_below(dims, mid, hub)
        lo = np.concatenate([lo[~multi], lo[multi], mid])
        up = np.concatenate([up[~multi], mid, up[multi]])
        clo_new = np.concatenate([clo[~multi], clo[multi], cm])
        cup = np.concatenate([cup[~multi], cm, cup[multi]])
        clo = clo_new
        keep = cup > clo
        lo, up, clo, cup = lo[keep], up[keep], clo[keep], cup[keep]
    else:  # pragma: no cover - would need two roots closer than 2**-200 π
        raise RuntimeError("could not isolate the natural frequencies")
    order = np.argsort(clo)
    lo, up, clo = lo[order], up[order], clo[order]
    lo, up = lo[:n], up[:n]
    if lo.size < n or not np.array_equal(clo[:n], np.arange(n)):
        raise RuntimeError("mode counting is inconsistent")  # pragma: no cover
    return refine_brackets(lambda lam: _char(dims, lam, hub), lo, up)


@dataclass(frozen=True)
class _Modes:
    lam: FArray  # (n,)
    coef: NDArray[np.complex128]  # (n, 5) mass-normalised, normalised units
    small: NDArray[np.bool_]  # which modes use the Krylov basis


def _basis(lam: FArray, small: bool) -> bvp.Basis:
    lc = lam.astype(complex)
    return bvp.KrylovBasis(lc**4) if small else bvp.ExpBasis(lc)


def _exact_modes(system: HubBeam, n: int, hub: Hub) -> _Modes:
    dims = system.dimensionless
    lam = natural_lambdas(dims, n, hub)
    small = lam <= SMALL_LAMBDA
    coef = np.empty((n, 5), dtype=complex)
    for flag in (True, False):
        idx = np.flatnonzero(small == flag)
        if idx.size == 0:
            continue
        basis = _basis(lam[idx], flag)
        A = bvp.system_matrix(basis, lam[idx].astype(complex) ** 4, dims)
        if hub == "clamped":
            A = A.copy()
            A[:, :, 4] = 0.0
            A[:, 4, :] = 0.0
            A[:, 4, 4] = 1.0  # θ = 0
        A = A / np.abs(A).max(axis=2)[:, :, None]
        _, _, vh = np.linalg.svd(A)
        coef[idx] = vh[:, -1, :].conj()
    # The null vector is real up to a complex phase: fix it from the largest of a few samples.
    probe = _evaluate(lam, small, coef, np.linspace(0.0, 1.0, 17), 0)
    ref = probe[np.arange(n), np.abs(probe).argmax(axis=1)]
    coef = coef / (ref / np.abs(ref))[:, None]
    # Mass-normalise: I_hub θ² + ρ∫w² + m w(L)² + I_tip w'(L)² = 1 (w = L w̃, normalised units).
    # ∫w̃² is exact: a closed-form Gram matrix in the exponential basis, Gauss–Legendre (exact
    # to rounding for these polynomial-like functions) in the Krylov basis of the low modes.
    w2 = np.empty(n)
    big = np.flatnonzero(~small)
    if big.size:
        c = coef[big, :4]
        gram = bvp.ExpBasis(lam[big].astype(complex)).gram()
        w2[big] = np.einsum("ni,nij,nj->n", c, gram, c).real
    low = np.flatnonzero(small)
    if low.size:
        xq, wq = np.polynomial.legendre.leggauss(48)
        wl = _evaluate(lam[low], small[low], coef[low], 0.5 * (xq + 1.0), 0).real
        w2[low] = wl**2 @ (0.5 * wq)
    end = _evaluate(lam, small, coef, np.array([1.0]), 0)[:, 0].real
    end1 = _evaluate(lam, small, coef, np.array([1.0]), 1)[:, 0].real
    th = coef[:, 4].real
    L = system.length
    mass = (
        system.hub_inertia * th**2
        + system.linear_density * L**3 * w2
        + system.tip_mass * L**2 * end**2
        + system.tip_inertia * end1**2
    )
    # Sign convention: hub rotation positive; where there is none (clamped hub, or a mode
    # that leaves the hub still), tip deflection positive.
    still = np.abs(th) < 1e-14 * np.abs(probe).max(axis=1)
    sign = np.where(still, np.where(end < 0, -1.0, 1.0), np.where(th < 0, -1.0, 1.0))
    coef = coef * (sign / np.sqrt(mass))[:, None]
    return _Modes(lam, coef, small)


def _evaluate(
    lam: FArray, small: NDArray[np.bool_], coef: NDArray[np.complex128], xhat: FArray, order: int
) -> NDArray[np.complex128]:
    out = np.empty((lam.size, xhat.size), dtype=complex)
    for flag in (True, False):
        idx = np.flatnonzero(small == flag)
        if idx.size:
            out[idx] = bvp.evaluate(_basis(lam[idx], flag), coef[idx], xhat, order)
    return out


def _values(system: HubBeam, modes: _Modes, kind: str, x: FArray) -> FArray:
    """Deflection ȳ, slope ȳ', bending moment EI w'' or shear EI w''' of each mode at x."""
    L = system.length
    xhat = np.asarray(x, dtype=float).reshape(-1) / L
    th = modes.coef[:, 4].real[:, None]
    if kind == "deflection":
        w = _evaluate(modes.lam, modes.small, modes.coef, xhat, 0).real
        return L * w - (system.hub_radius + L * xhat[None, :]) * th
    if kind == "slope":
        return _evaluate(modes.lam, modes.small, modes.coef, xhat, 1).real - th
    if kind == "bending_moment":
        w2 = _evaluate(modes.lam, modes.small, modes.coef, xhat, 2).real
        return system.bending_stiffness * w2 / L
    if kind == "shear_force":
        w3 = _evaluate(modes.lam, modes.small, modes.coef, xhat, 3).real
        return system.bending_stiffness * w3 / L**2
    raise ValueError(f"unknown output kind {kind!r}")


def mode_shapes(system: HubBeam, n: int, x: FArray, hub: Hub) -> ModeShapes:
    modes = _exact_modes(system, n, hub)
    omega = system.frequency_scale * modes.lam**2
    th = modes.coef[:, 4].real if hub == "free" else np.zeros(n)
    ei = system.bending_stiffness
    return ModeShapes(
        omega,
        x,
        th,
        _values(system, modes, "deflection", x),
        _values(system, modes, "slope", x),
        _values(system, modes, "bending_moment", x) / ei,
    )


def hub_laurent_constant(model: Model, radius: float) -> float:
    """a₀ of θ/u = a₋₁/s² + a₀ + a₁ s² + …, by the trapezoidal rule on |s²| = radius."""
    p = radius * np.exp(2j * np.pi * (np.arange(64) + 0.5) / 64)
    g = model.hub_angle(np.sqrt(p))
    return float(np.mean(g).real)


def clamped_modes(system: HubBeam, n: int) -> tuple[FArray, Callable[[str, FArray], FArray]]:
    """The first n clamped-hub modes of one appendage: ω and their values at x (ModeValues)."""
    modes = _exact_modes(system, n, "clamped")
    modes = _Modes(modes.lam, modes.coef * np.array([1, 1, 1, 1, 0]), modes.small)

    def values(kind: str, x: FArray) -> FArray:
        xa = np.asarray(x, dtype=float)
        return _values(system, modes, kind, xa.reshape(-1)).reshape((n, *xa.shape))

    return system.frequency_scale * modes.lam**2, values


def modal_data(
    model: Model,
    n: int,
    damping: Any,
    static_correction: bool,
    base: ModalModel | None = None,
) -> ModalModel:
    """The exact modal model of n modes, or ``base`` (same modes) with the static correction."""
    values: Callable[[str, FArray], FArray]
    if base is None:
        system = model.system
        modes = _exact_modes(system, n, "free")
        omega = system.frequency_scale * modes.lam**2
        theta = modes.coef[:, 4].real

        def _modal_values(kind: str, x: FArray) -> FArray:
            return _values(system, modes, kind, x)

        values = _modal_values
        family: tuple[str, ...] = ("coupled",) * n
    else:
        omega, theta, values, family = base.omega, base.theta, base.mode_values, base.family

    static = None
    if static_correction:
        hub0 = hub_laurent_constant(model, 0.5 * omega[0] ** 2)
        hub_corr = hub0 - float(np.sum(theta**2 / omega**2))

        def static(kind: str, x: FArray | None) -> FArray:
            if kind == "hub_angle":
                return np.asarray(hub_corr)
            xa = np.asarray(x, dtype=float)
            full = model.field(kind, 0.0, xa).real  # type: ignore[arg-type]
            kept = (theta[:, None] * values(kind, xa) / omega[:, None] ** 2).sum(axis=0)
            return full - kept.reshape(xa.shape)

    return ModalModel(
        model.system,
        omega,
        theta,
        values,
        model.system.total_inertia,
        damping,
        static,
        name=f"exact modal ({n} modes{' + static' if static_correction else ''})",
        family=family,
    )
