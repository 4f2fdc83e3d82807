"""The seed's generalized state space (GSS) and its closed-form solution (Sections III–IV.A).

This module follows the paper step by step, with the errata's corrections:

* States (Eq. 12): ``z₁ = ∫∫ȳ, z₂ = ∫ȳ, z₃ = ȳ, z₄ = ȳ', z₅ = ȳ'', z₆ = ȳ'''`` and
  ``Z' = A Z + b`` (Eq. 14) with ``A`` 6×6 — super-diagonal ones and ``A[5, 2] = −β`` — and
  ``b = [0, 0, 0, 0, 0, −β (x + r) θ̄]``, ``β = s² ρ / EI`` (the paper writes μ² for s²).
* Boundary conditions (Eq. 13): ``Z(0) = [0, 0, 0, 0, z₅(0), z₆(0)]``;
  ``z₅(L) = −α (z₄(L) + θ̄)``, ``z₆(L) = γ (z₃(L) + (r + L) θ̄)``,
  ``α = s² I_tip / EI``, ``γ = s² m / EI``.
* The fundamental function (Eq. 19/24) is ``f(x) = (cos σx + cosh σx)/2`` with σ⁴ = −β — the
  entire function ``Σ (−β)ⁿ x⁴ⁿ/(4n)!`` — not the printed ``Re{cos σx}``, which is right only
  for real β > 0. The family ``F₀ = f, F₁ = ∫F₀, …, F₇`` closes every formula:
  ``f' = −βF₃, f'' = −βF₂, f''' = −βF₁`` and ``F₄ = (1 − f)/β, F₅ = (x − F₁)/β``, … .
* ``exp(Qx)[j, k] = F_{k−j}`` for k ≥ j and ``−β F_{4+k−j}`` below (Eq. 18), and
  ``exp(Ax)`` adds the rows ``z₁ = [1, x, F₂, F₃, F₄, F₅]``, ``z₂ = [0, 1, F₁, F₂, F₃, F₄]``
  (Eq. 20).
* The convolution integrals (Eqs. 23, 26) are ``∫₀ˣ (r + τ) F_m(x − τ) dτ = r F_{m+1} + F_{m+2}``,
  so ``I_j = −β (r F_{7−j} + F_{8−j})`` for j = 1…6 — the printed Eq. 26 once f is corrected.

Accuracy: the closed form evaluates cosh/sinh directly and solves the tip conditions by a 2×2
solve (Eq. 28) whose entries grow like e^{|σ|L} while the answer does not, so it cancels: in
double precision the relative error grows roughly as ``1e-16 · e^{1.5 |σ|L}`` (measured on the
paper's system: 1e-11 at |σ|L = 8, 1e-9 at 10, 1e-7 at 12, 1e-1 at 20, nothing left beyond
25; on s = jω, |σ|L = kL = λ). It holds to 1e-10 for |σ|L ≤ 8, and a ``GSSAccuracyWarning``
is raised past that. It is kept as the paper's formulation; the production path, accurate at
every s, is :class:`~flexhub.ExactModel`.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from math import factorial

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..model import check_x
from ..system import HubBeam

CArray = NDArray[np.complex128]

#: |σ|L up to which the closed form holds to 1e-10 (see the module docstring).
MAX_SIGMA_L = 8.0


class GSSAccuracyWarning(UserWarning):
    """The GSS closed form is evaluated where cancellation spoils it (|σ|L > 8)."""


_NT = 14
_SER = np.array([[1.0 / factorial(4 * n + j) for n in range(_NT)] for j in range(8)])


def _series(j: int, t: CArray) -> CArray:
    out = np.full_like(t, _SER[j, -1])
    for c in _SER[j, -2::-1]:
        out = out * t + c
    return out


def fundamental_family(beta: ArrayLike, x: ArrayLike) -> CArray:
    """``F₀ … F₇`` at (β, x), shape ``(8,) + broadcast(β, x).shape``; F₀ = f of Eq. 19.

    ``F_j(x) = x^j Σₙ (−βx⁴)ⁿ / (4n + j)!``; summed as a series for |σx| ≤ 3 and from
    cos/cosh of σx (σ⁴ = −β) above, where the series would lose digits.
    """
    b = np.asarray(beta, dtype=complex)
    xa = np.asarray(x, dtype=float)
    b, xa = np.broadcast_arrays(b, xa)
    shape = b.shape
    b, xa = b.reshape(-1), xa.reshape(-1)
    t = -b * xa**4  # (σx)⁴
    out = np.empty((8, t.size), dtype=complex)
    small = np.abs(t) <= 81.0
    if small.any():
        ts, xs = t[small], xa[small]
        for j in range(8):
            out[j][small] = xs**j * _series(j, ts)
    big = ~small
    if big.any():
        bb, xb = b[big], xa[big]
        sig = np.sqrt(np.sqrt(-bb))
        z = sig * xb
        c, ch, s_, sh = np.cos(z), np.cosh(z), np.sin(z), np.sinh(z)
        F = [(c + ch) / 2, (s_ + sh) / (2 * sig), (ch - c) / (2 * sig**2), (sh - s_) / (2 * sig**3)]
        F += [(1 - F[0]) / bb, (xb - F[1]) / bb, (xb**2 / 2 - F[2]) / bb, (xb**3 / 6 - F[3]) / bb]
        for j in range(8):
            out[j][big] = F[j]
    return out.reshape((8, *shape))


def fundamental_seed(beta: ArrayLike, x: ArrayLike) -> CArray:
    """The printed Eq. 24, ``Re{cos(σx)}`` with σ = √(i√β) (principal roots).

    Equal to the fundamental function for real β > 0 only; wrong on s = jω (β < 0).
    """
    b = np.asarray(beta, dtype=complex)
    sig = np.sqrt(1j * np.sqrt(b))
    return np.real(np.cos(sig * np.asarray(x, dtype=float))).astype(complex)


def _seed_family(beta: CArray, x: NDArray[np.float64]) -> CArray:
    """The family built as the paper does, from cos(σx) and its derivatives (Eq. 25)."""
    b, xa = np.broadcast_arrays(np.asarray(beta, dtype=complex), np.asarray(x, dtype=float))
    sig = np.sqrt(1j * np.sqrt(b))
    z = sig * xa
    f, f1, f2, f3 = np.cos(z), -sig * np.sin(z), -(sig**2) * np.cos(z), sig**3 * np.sin(z)
    F = [f, -f3 / b, -f2 / b, -f1 / b]
    F += [(1 - F[0]) / b, (xa - F[1]) / b, (xa**2 / 2 - F[2]) / b, (xa**3 / 6 - F[3]) / b]
    # "only the real part ... should be extracted" (after Eq. 29)
    return np.real(np.array(F)).astype(complex)


@dataclass(frozen=True)
class PaperCheck:
    """Closed form against numerical integration of z₃(x) (the data of Figs. 2 and 3)."""

    s: complex
    theta: float
    x: NDArray[np.float64]
    closed_form: CArray
    integrated: CArray

    @property
    def error(self) -> NDArray[np.float64]:
        return np.abs(self.closed_form - self.integrated)


class GSS:
    """The paper's generalized state space of a :class:`~flexhub.HubBeam`, solved in closed form.

    Parameters
    ----------
    system
        The physical system (default: the seed's Table 1).

    Notes
    -----
    ``s`` is the Laplace variable in rad/s (any complex value); the paper's μ² is s². The
    closed form cancels for |σ|L > 8 (see the module docstring); :class:`~flexhub.ExactModel`
    is the production path.
    """

    def __init__(self, system: HubBeam | None = None) -> None:
        self.system = HubBeam.paper() if system is None else system
        p = self.system
        self._EI, self._rho = p.bending_stiffness, p.linear_density

    # --------------------------------------------------------------- Eqs. 12–16
    def beta(self, s: ArrayLike) -> CArray:
        """β = s² ρ / EI (Eq. 12)."""
        return np.asarray(np.asarray(s, dtype=complex) ** 2 * self._rho / self._EI, complex)

    def alpha_gamma(self, s: ArrayLike) -> tuple[CArray, CArray]:
        """α = s² I_tip / EI and γ = s² m / EI (Eq. 13)."""
        s2 = np.asarray(s, dtype=complex) ** 2
        p = self.system
        return (
            np.asarray(s2 * p.tip_inertia / self._EI, complex),
            np.asarray(s2 * p.tip_mass / self._EI, complex),
        )

    def A(self, s: complex) -> CArray:
        """The 6×6 GSS matrix of Eq. 14."""
        a = np.diag(np.ones(5, dtype=complex), 1)
        a[5, 2] = -self.beta(s)
        return a

    def b(self, s: complex, x: ArrayLike, theta: complex = 1.0) -> CArray:
        """Forcing of Eq. 14, shape ``(6,) + x.shape``."""
        xa = np.asarray(x, dtype=float)
        out = np.zeros((6, *xa.shape), dtype=complex)
        out[5] = -self.beta(s) * (xa + self.system.hub_radius) * theta
        return out

    def Q(self, s: complex) -> CArray:
        """The 4×4 beam sub-problem of Eq. 15."""
        return self.A(s)[2:, 2:]

    def eigen(self, s: complex) -> tuple[CArray, CArray, CArray]:
        """Eigenvalues (Eq. 16) and right/left eigenvectors with V_R exp(Dx) V_Lᴴ = exp(Qx).

        The eigenvalues are Eq. 16's ``β^{1/4} (−1/√i, −√i, 1/√i, √i)``, the four roots of
        λ⁴ = −β; V_R is their Vandermonde matrix and V_Lᴴ its inverse,
        ``(V_Lᴴ)[k, j] = λ_k^{−j}/4`` (the roots differ by powers of i).
        """
        b4 = np.sqrt(np.sqrt(complex(self.beta(s))))
        ri = np.sqrt(1j)
        lam = b4 * np.array([-1 / ri, -ri, 1 / ri, ri])
        vr = lam[None, :] ** np.arange(4)[:, None]
        vlh = lam[:, None] ** (-np.arange(4))[None, :] / 4.0
        return lam, vr, vlh.conj().T

    def expQ(self, s: complex, x: float) -> CArray:
        """exp(Qx) in closed form (Eq. 18)."""
        F = fundamental_family(self.beta(s), x)
        beta = complex(self.beta(s))
        out = np.empty((4, 4), dtype=complex)
        for j in range(4):
            for k in range(4):
                out[j, k] = F[k - j] if k >= j else -beta * F[4 + k - j]
        return out

    def expA(self, s: complex, x: float) -> CArray:
        """exp(Ax) in closed form (Eq. 20)."""
        F = fundamental_family(self.beta(s), x)
        out = np.zeros((6, 6), dtype=complex)
        out[0, :] = [1, x, F[2], F[3], F[4], F[5]]
        out[1, 1:] = [1, F[1], F[2], F[3], F[4]]
        out[2:, 2:] = self.expQ(s, x)
        return out

    # --------------------------------------------------------------- Eqs. 21–29
    def convolution(self, s: ArrayLike, x: ArrayLike, family: CArray | None = None) -> CArray:
        """``I₁ … I₆`` of Eq. 26 per unit θ̄, shape ``(6,) + broadcast(s, x).shape``."""
        beta = self.beta(s)
        F = fundamental_family(beta, x) if family is None else family
        r = self.system.hub_radius
        return np.stack([-beta * (r * F[7 - j] + F[8 - j]) for j in range(1, 7)])

    def sigma_L(self, s: ArrayLike) -> NDArray[np.float64]:
        """|σ|L, the growth exponent of the closed form (σ⁴ = −β)."""
        return np.abs(self.beta(s)) ** 0.25 * self.system.length

    def _solve(self, s: ArrayLike, seed: bool = False) -> tuple[CArray, CArray]:
        """``(z₅(0), z₆(0))`` per unit θ̄ from the tip conditions (Eq. 28)."""
        p = self.system
        L, r = p.length, p.hub_radius
        if np.any(self.sigma_L(s) > MAX_SIGMA_L):
            warnings.warn(
                f"GSS closed form at |σ|L = {np.max(self.sigma_L(s)):.3g} > {MAX_SIGMA_L:g}: "
                "cancellation spoils it there; use ExactModel",
                GSSAccuracyWarning,
                stacklevel=3,
            )
        beta = self.beta(s)
        alpha, gamma = self.alpha_gamma(s)
        F = _seed_family(beta, np.asarray(L)) if seed else fundamental_family(beta, L)
        I = self.convolution(s, L, F)  # noqa: E741 - the paper's symbol
        # columns 5 and 6 of exp(AL): rows z₃…z₆
        e3 = (F[2], F[3])
        e4 = (F[1], F[2])
        e5 = (F[0], F[1])
        e6 = (-beta * F[3], F[0])
        # z₅(L) + α z₄(L) = −α θ − I₅ − α I₄ ;  z₆(L) − γ z₃(L) = γ (r+L) θ − I₆ + γ I₃
        a11, a12 = e5[0] + alpha * e4[0], e5[1] + alpha * e4[1]
        a21, a22 = e6[0] - gamma * e3[0], e6[1] - gamma * e3[1]
        r1 = -alpha - I[4] - alpha * I[3]
        r2 = gamma * (r + L) - I[5] + gamma * I[2]
        det = a11 * a22 - a12 * a21
        return (r1 * a22 - a12 * r2) / det, (a11 * r2 - a21 * r1) / det

    def tip_states(self, s: ArrayLike) -> tuple[CArray, CArray, CArray, CArray]:
        """``z₅(0), z₆(0), z₃(L), z₄(L)`` per unit θ̄ (Eqs. 28–29)."""
        z5, z6 = self._solve(s)
        Z = self.states(s, self.system.length)
        return z5, z6, Z[2], Z[3]

    def states(self, s: ArrayLike, x: ArrayLike, theta: complex = 1.0) -> CArray:
        """All six states (Eqs. 27, 30), shape ``(6,) + broadcast(s, x).shape``."""
        return self._states(s, x, theta, seed=False)

    def states_seed(self, s: ArrayLike, x: ArrayLike, theta: complex = 1.0) -> CArray:
        """The states as printed: f = Re{cos σx} (Eq. 24) and the real part taken (Eq. 29).

        Right for real s (β > 0, the paper's own check at μ² = 4); wrong on s = jω.
        """
        return self._states(s, x, theta, seed=True)

    def _states(self, s: ArrayLike, x: ArrayLike, theta: complex, seed: bool) -> CArray:
        sa = np.asarray(s, dtype=complex)
        xa = check_x(self.system, x)
        sb, xb = np.broadcast_arrays(sa, xa)
        beta = self.beta(sb)
        z5, z6 = self._solve(sb, seed=seed)
        F = _seed_family(beta, xb) if seed else fundamental_family(beta, xb)
        I = self.convolution(sb, xb, F)  # noqa: E741
        hom = np.stack(
            [
                F[4] * z5 + F[5] * z6,
                F[3] * z5 + F[4] * z6,
                F[2] * z5 + F[3] * z6,
                F[1] * z5 + F[2] * z6,
                F[0] * z5 + F[1] * z6,
                -beta * F[3] * z5 + F[0] * z6,
            ]
        )
        Z = (hom + I) * theta
        return np.real(Z).astype(complex) if seed else Z

    # --------------------------------------------------------------- numerical check
    def integrate(
        self,
        s: ArrayLike,
        x: ArrayLike,
        theta: complex = 1.0,
        rtol: float = 1e-12,
        atol: float = 1e-14,
    ) -> CArray:
        """The six states by RK45 integration of Eq. 14 with the conditions of Eq. 13.

        Shooting: the response is linear in (z₅(0), z₆(0)), so the forced solution and the two
        homogeneous ones, integrated together from 0 to L in one RK45 run, give the states
        at every x once the tip conditions fix the combination.
        """
        sa = np.asarray(s, dtype=complex)
        xa = check_x(self.system, x)
        shape = np.broadcast_shapes(sa.shape, xa.shape)
        sb = np.broadcast_to(sa, shape).reshape(-1)
        xb = np.broadcast_to(xa, shape).reshape(-1)
        out = np.empty((6, sb.size), dtype=complex)
        for si in np.unique(sb):
            sel = sb == si
            out[:, sel] = self._integrate_one(complex(si), xb[sel], theta, rtol, atol)
        return out.reshape((6, *shape))

    def _integrate_one(
        self, s: complex, x: NDArray[np.float64], theta: complex, rtol: float, atol: float
    ) -> CArray:
        p = self.system
        L, r = p.length, p.hub_radius
        A = self.A(s)
        beta = complex(self.beta(s))
        alpha, gamma = (complex(v) for v in self.alpha_gamma(s))

        def rhs(xx: float, z: CArray) -> CArray:
            # three solutions side by side: the forced one from rest, and the homogeneous
            # ones from z₅(0) = 1 and from z₆(0) = 1
            dz = (A @ z.reshape(6, 3)).reshape(-1)
            dz[15] += -beta * (xx + r) * theta  # the torque term of z₆′, forced column only
            return dz

        z0 = np.zeros((6, 3), dtype=complex)
        z0[4, 1] = z0[5, 2] = 1.0
        order = np.argsort(x)
        xs = x[order]
        n = xs.size
        if n == 0 or xs[-1] < L:  # the tip conditions need the states at L
            xs = np.append(xs, L)
        # one integration of the three (RK45 picks its steps for all of them at once); the
        # response is linear in (z₅(0), z₆(0)), so the tip conditions fix the combination
        from scipy.integrate import solve_ivp  # 0.45 s to import: only this check needs it

        sol = solve_ivp(
            rhs, (0.0, L), z0.reshape(-1), method="RK45", rtol=rtol, atol=atol, t_eval=xs
        )
        ys = sol.y.reshape(6, 3, -1)
        zp, z5, z6 = ys[:, 0], ys[:, 1], ys[:, 2]

        def tip(z: CArray, th: complex) -> tuple[complex, complex]:
            return (z[4] + alpha * (z[3] + th), z[5] - gamma * (z[2] + (r + L) * th))

        c0 = tip(zp[:, -1], theta)
        c5, c6 = tip(z5[:, -1], 0.0), tip(z6[:, -1], 0.0)
        M = np.array([[c5[0], c6[0]], [c5[1], c6[1]]])
        a, b = np.linalg.solve(M, -np.array(c0))
        out = np.empty((6, x.size), dtype=complex)
        out[:, order] = (zp + a * z5 + b * z6)[:, :n]
        return out

    # --------------------------------------------------------------- Eqs. 31–33
    def _bracket(self, s: ArrayLike) -> CArray:
        """``J + m(r+L)g₃(L) + I_tip g₄(L) + ρ((r+L)g₂(L) − g₁(L))`` of Eq. 31."""
        p = self.system
        L, r = p.length, p.hub_radius
        g = self.states(s, L)
        return (
            p.total_inertia
            + p.tip_mass * (r + L) * g[2]
            + p.tip_inertia * g[3]
            + p.linear_density * ((r + L) * g[1] - g[0])
        )

    def hub_angle(self, s: ArrayLike) -> CArray:
        """θ̄/ū of Eq. 31."""
        sa = np.asarray(s, dtype=complex)
        return 1.0 / (sa**2 * self._bracket(sa))

    def deflection(self, s: ArrayLike, x: ArrayLike) -> CArray:
        """ȳ(x)/ū of Eq. 33."""
        sa = np.asarray(s, dtype=complex)
        return self.states(sa, x)[2] * self.hub_angle(sa)

    def paper_check(self, s: complex = 2.0, theta: float = 0.1, n: int = 201) -> PaperCheck:
        """Figs. 2–3: z₃(x) from the closed form and from RK45, x from 0 to L.

        The paper's own case is μ² = 4 (s = 2, real) and θ̄ = 0.1.
        """
        x = np.linspace(0.0, self.system.length, n)
        z_cf = self.states(s, x, theta)[2]
        z_num = self.integrate(s, x, theta)[2]
        return PaperCheck(complex(s), theta, x, z_cf, z_num)
