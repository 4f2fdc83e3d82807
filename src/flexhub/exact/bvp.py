"""The hub–beam–tip boundary-value problem at one complex frequency, in two bases.

These are the seed's equations of motion and boundary conditions, Laplace-transformed
(Eqs. 6–7 and 10–11), in the absolute deflection w = ȳ + (r + x)θ of the errata.

Unknowns are the four coefficients of the beam solution and the hub angle θ; the five
equations are the two root conditions ``w(0) = rθ, w'(0) = θ``, the two tip conditions
(shear against the tip mass, moment against the tip inertia) and the hub's equation of motion
``I_hub s² θ + EI (r w'''(0) − w''(0)) = u`` (errata, "The model").

* :class:`ExpBasis` — ``e^{−λx̂}, e^{−λ(1−x̂)}, e^{iλx̂}, e^{iλ(1−x̂)}`` with λ in the canonical
  sector (see :func:`functions.canonical_lambda`). Each function has modulus ≤ 1 on [0, 1]
  and equals 1 at one end, so the 5×5 system is well scaled at any |λ| and nothing overflows.
  It degenerates as λ → 0 (the four functions tend to 1), so it is used only for |λ| > 1.5.
* :class:`KrylovBasis` — ``x̂ʲ f_j(μ x̂⁴)``, the paper's exp[Qx] columns. Exact at λ = 0 and
  accurate for small |λ|, but it cancels catastrophically at large |λ|.

Derivatives are stored normalised by ``d**n`` (d = λ or 1) so the rows stay O(1).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .functions import krylov

Array = NDArray[np.complex128]

# φ_j^{(n)} / λ^n = P[j]**n φ_j for the exponential basis.
_P = np.array([-1.0, 1.0, 1j, -1j])


@dataclass(frozen=True)
class ExpBasis:
    lam: Array  # shape (N,)

    @property
    def d(self) -> Array:
        return self.lam

    def at_ends(self) -> tuple[Array, Array]:
        """Normalised derivatives 0..3 at x̂ = 0 and 1, shape (N, 4 derivs, 4 functions)."""
        E = np.exp(-self.lam)
        F = np.exp(1j * self.lam)
        one = np.ones_like(E)
        v0 = np.stack([one, E, one, F], axis=-1)
        v1 = np.stack([E, one, F, one], axis=-1)
        powers = _P[None, :] ** np.arange(4)[:, None]  # (4 derivs, 4 functions)
        return powers * v0[:, None, :], powers * v1[:, None, :]

    def values(self, xhat: NDArray[np.float64], order: int) -> Array:
        """Normalised ``order``-th derivative of each function at x̂; shape (N, X, 4)."""
        return exp_values(self.lam[:, None], xhat[None, :], order)

    def moment_integrals(self, rhat: float) -> Array:
        """``∫₀¹ (r̂ + x̂) φ_j dx̂`` for each function, shape (N, 4); bounded (φ = e^{a + bx̂})."""
        lam = self.lam[:, None]
        zero = np.zeros_like(lam)
        a = np.concatenate([zero, -lam, zero, 1j * lam], axis=1)
        b = np.concatenate([-lam, lam, 1j * lam, -1j * lam], axis=1)
        e0, e1 = np.exp(a), np.exp(a + b)
        return rhat * (e1 - e0) / b + (e1 * (b - 1.0) + e0) / b**2

    def gram(self) -> Array:
        """``G[i, j] = ∫₀¹ φ_i φ_j dx̂`` in closed form (no conjugation), shape (N, 4, 4).

        Each φ is ``exp(a + b x̂)``; a product integrates to ``(e^{A+B} − e^A)/B`` (``e^A`` for
        B = 0). Both exponents have non-positive real part in the canonical sector, so
        nothing overflows, and B is either 0 or of size |λ| > 1.5, so nothing cancels.
        """
        lam = self.lam[:, None]
        zero = np.zeros_like(lam)
        a = np.concatenate([zero, -lam, zero, 1j * lam], axis=1)
        b = np.concatenate([-lam, lam, 1j * lam, -1j * lam], axis=1)
        A = a[:, :, None] + a[:, None, :]
        B = b[:, :, None] + b[:, None, :]
        flat = B == 0
        Bs = np.where(flat, 1.0, B)
        return np.where(flat, np.exp(A), (np.exp(A + B) - np.exp(A)) / Bs)


def exp_values(lam: Array, x: NDArray[np.float64], order: int) -> Array:
    """Exponential-basis functions (normalised derivative ``order``) at broadcast (λ, x̂)."""
    phi = np.stack(
        [
            np.exp(-lam * x),
            np.exp(-lam * (1.0 - x)),
            np.exp(1j * lam * x),
            np.exp(1j * lam * (1.0 - x)),
        ],
        axis=-1,
    )
    return phi * _P**order


@dataclass(frozen=True)
class KrylovBasis:
    mu: Array  # shape (N,)

    @property
    def d(self) -> Array:
        return np.ones_like(self.mu)

    def at_ends(self) -> tuple[Array, Array]:
        n = self.mu.shape[0]
        d0 = np.broadcast_to(np.eye(4, dtype=complex), (n, 4, 4)).copy()
        f = krylov(self.mu)
        d1 = np.empty((n, 4, 4), dtype=complex)
        for order in range(4):
            for j in range(4):
                k = j - order
                d1[:, order, j] = f[k] if k >= 0 else self.mu * f[k + 4]
        return d0, d1

    def values(self, xhat: NDArray[np.float64], order: int) -> Array:
        mu = self.mu[:, None]
        x = xhat[None, :]
        f = krylov(mu * x**4)
        out = np.empty((*np.broadcast_shapes(mu.shape, x.shape), 4), dtype=complex)
        for j in range(4):
            k = j - order
            if k >= 0:
                out[..., j] = x**k * f[k]
            else:
                out[..., j] = mu * x ** (k + 4) * f[k + 4]
        return out


Basis = ExpBasis | KrylovBasis


def system_matrix(
    basis: Basis,
    mu: Array,
    dims: tuple[float, float, float, float],
    damped: tuple[Array, ...] | None = None,
) -> Array:
    """The 5×5 matrix of the boundary-value problem, rows scaled to unit max-norm.

    Row 5 (the hub) has right-hand side ``1/d⁴`` for a unit normalised torque ``ũ = uL/EI``;
    :func:`rhs` gives it with the same scaling.

    ``damped = (κ, a, b, μh, ν)`` per point gives the damped problem of
    :mod:`flexhub.exact.damped` in its variable ``w = ȳ + κ(r + x)θ``: root conditions
    ``w(0) = κrθ, w'(0) = κθ``, tip loads ``a = m̂·g``, ``b = ĵ·g`` acting on the absolute
    tip motion ``w + (1 − κ)(r + x)θ``, hub term ``μh`` and the reaction of the viscous
    load on the hub, ``−ν∫(r̂ + x̂)ȳ dx̂``. Undamped: κ = 1, a = m̂μ, b = ĵμ, μh = ĥμ, ν = 0.
    Only the exponential basis supports ν ≠ 0.
    """
    rhat, mhat, jhat, hhat = dims
    nu = None
    if damped is None:
        one = np.ones_like(mu)
        kappa, a, b, muh = one, mhat * mu, jhat * mu, hhat * mu
    else:
        kappa, a, b, muh, nu = damped
    d = basis.d
    d0, d1 = basis.at_ends()
    n = mu.shape[0]
    A = np.zeros((n, 5, 5), dtype=complex)
    A[:, 0, :4] = d0[:, 0]
    A[:, 0, 4] = -rhat * kappa
    A[:, 1, :4] = d0[:, 1]
    A[:, 1, 4] = -kappa / d
    A[:, 2, :4] = d1[:, 3] + (a / d**3)[:, None] * d1[:, 0]
    A[:, 3, :4] = d1[:, 2] - (b / d)[:, None] * d1[:, 1]
    A[:, 4, :4] = (rhat / d)[:, None] * d0[:, 3] - (1.0 / d**2)[:, None] * d0[:, 2]
    A[:, 4, 4] = -muh / d**4
    if damped is not None:
        A[:, 2, 4] = (1.0 - kappa) * a * (rhat + 1.0) / d**3
        A[:, 3, 4] = -(1.0 - kappa) * b / d**2
    if nu is not None and np.any(nu != 0):
        if not isinstance(basis, ExpBasis):
            raise ValueError("the viscous hub reaction needs the exponential basis")
        A[:, 4, :4] -= (nu / d**4)[:, None] * basis.moment_integrals(rhat)
        ir = ((rhat + 1.0) ** 3 - rhat**3) / 3.0
        A[:, 4, 4] += nu * kappa * ir / d**4
    return A


def solve(
    basis: Basis,
    mu: Array,
    dims: tuple[float, float, float, float],
    damped: tuple[Array, ...] | None = None,
) -> Array:
    """Coefficients and θ (last entry) for a unit normalised torque; shape (N, 5)."""
    A = system_matrix(basis, mu, dims, damped)
    b = np.zeros(A.shape[:2], dtype=complex)
    b[:, 4] = 1.0 / basis.d**4
    scale = np.abs(A).max(axis=2)
    A = A / scale[:, :, None]
    b = b / scale
    try:
        return np.linalg.solve(A, b[..., None])[..., 0]
    except np.linalg.LinAlgError:
        out = np.empty_like(b)
        for i in range(A.shape[0]):
            try:
                out[i] = np.linalg.solve(A[i], b[i])
            except np.linalg.LinAlgError:
                out[i] = complex(np.inf, 0.0)
        return out


def evaluate(basis: Basis, coef: Array, xhat: NDArray[np.float64], order: int) -> Array:
    """``d^order w̃/dx̂^order`` at x̂ for each coefficient row; shape (N, X)."""
    vals = basis.values(xhat, order)
    return np.einsum("nxj,nj->nx", vals, coef[:, :4]) * (basis.d[:, None] ** order)
