"""Modal models: the modal expansion of the transfer functions and its state-space form.

With mass-normalised modes (hub rotation θ_k, deflection ȳ_k(x)) and the rigid-body mode
(θ₀ = 1/√J, ȳ₀ = 0), the torque-to-output transfer functions are

    θ̄/ū = 1/(J s²) + Σₖ θ_k² / (s² + 2ζω_k s + ω_k²)
    ȳ(x)/ū = Σₖ θ_k ȳ_k(x) / (s² + 2ζω_k s + ω_k²)

A truncated sum can carry a static correction: the missing modes' contribution at s = 0,
added as a feed-through D.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..model import Hub, Model, ModeShapes, Output, check_hub, check_x
from ..system import HubBeam
from .statespace import StateSpaceModel

ModeValues = Callable[[str, NDArray[np.float64]], NDArray[np.float64]]
Static = Callable[[str, NDArray[np.float64] | None], NDArray[np.float64]]


def inverse_square(s: NDArray[np.complex128]) -> NDArray[np.complex128]:
    """``1/s²`` with complex infinity (inf + 0j) at s = 0 and no warnings."""
    out = np.full(s.shape, complex(np.inf, 0.0))
    nz = s != 0
    inv = 1.0 / s[nz]
    out[nz] = inv * inv
    return out


class ModalModel(Model):
    """A model given by its natural frequencies and mass-normalised modes.

    Parameters
    ----------
    system
        The physical system (for positions and names).
    omega
        Flexible natural frequencies (rad/s), ascending.
    theta
        Hub rotation of each mass-normalised flexible mode.
    mode_values
        ``mode_values(kind, x)`` returns the deflection, slope or bending moment (EI w'') of each
        mode at positions x, shape ``(n,) + x.shape``.
    rigid_inertia
        Inertia J of the rigid-body mode (mass of the mode).
    damping
        Modal damping ratio ζ ≥ 0 applied to every flexible mode.
    static
        ``static(kind, x)``: the static correction for the modes left out, or None.
    """

    def __init__(
        self,
        system: HubBeam,
        omega: ArrayLike,
        theta: ArrayLike,
        mode_values: ModeValues,
        rigid_inertia: float,
        damping: float = 0.0,
        static: Static | None = None,
        name: str = "modal",
    ) -> None:
        if not (np.isfinite(damping) and damping >= 0):
            raise ValueError(f"damping = {damping!r} is out of range: it must be >= 0")
        self.system = system
        self.omega = np.asarray(omega, dtype=float)
        self.theta = np.asarray(theta, dtype=float)
        self._values = mode_values
        self.rigid_inertia = float(rigid_inertia)
        self.damping = float(damping)
        self._static = static
        self._name = name

    @property
    def name(self) -> str:
        return self._name

    def _den(self, s: NDArray[np.complex128]) -> NDArray[np.complex128]:
        w = self.omega
        return s[..., None] ** 2 + 2.0 * self.damping * w * s[..., None] + w**2

    def hub_angle(self, s: ArrayLike) -> NDArray[np.complex128]:
        sa = np.asarray(s, dtype=complex)
        flex = (self.theta**2 / self._den(sa)).sum(axis=-1)
        out = inverse_square(sa) / self.rigid_inertia + flex
        if self._static is not None:
            out = out + self._static("hub_angle", None)
        return out

    def _field(self, kind: str, s: ArrayLike, x: ArrayLike) -> NDArray[np.complex128]:
        sa = np.asarray(s, dtype=complex)
        xa = check_x(self.system, x)
        shape = np.broadcast_shapes(sa.shape, xa.shape)
        sb = np.broadcast_to(sa, shape)
        xb = np.broadcast_to(xa, shape)
        vals = self._values(kind, xb.reshape(-1))  # (n, P)
        resid = self.theta[:, None] * vals / self._den(sb.reshape(-1)).T
        out = resid.sum(axis=0).reshape(shape)
        if self._static is not None:
            out = out + self._static(kind, xb)
        return out

    def deflection(self, s: ArrayLike, x: ArrayLike) -> NDArray[np.complex128]:
        return self._field("deflection", s, x)

    def slope(self, s: ArrayLike, x: ArrayLike) -> NDArray[np.complex128]:
        return self._field("slope", s, x)

    def bending_moment(self, s: ArrayLike, x: ArrayLike) -> NDArray[np.complex128]:
        return self._field("bending_moment", s, x)

    def natural_frequencies(self, n: int | None = None, hub: Hub = "free") -> NDArray[np.float64]:
        if check_hub(hub) != "free":
            raise ValueError("a modal model holds the free-hub modes only: use hub='free'")
        return self.omega[:n].copy()

    def mode_shapes(self, n: int, x: ArrayLike, hub: Hub = "free") -> ModeShapes:
        if check_hub(hub) != "free":
            raise ValueError("a modal model holds the free-hub modes only: use hub='free'")
        xa = check_x(self.system, x).reshape(-1)
        ei = self.system.bending_stiffness
        return ModeShapes(
            self.omega[:n],
            xa,
            self.theta[:n],
            self._values("deflection", xa)[:n],
            self._values("slope", xa)[:n],
            self._values("bending_moment", xa)[:n] / ei,
        )

    def output_row(self, output: Output) -> tuple[NDArray[np.float64], float]:
        """Modal output coefficients (rigid mode first) and the static feed-through."""
        if output.kind == "hub_angle":
            row = np.concatenate([[1.0 / np.sqrt(self.rigid_inertia)], self.theta])
        else:
            vals = self._values(output.kind, np.array([output.x], dtype=float))[:, 0]
            row = np.concatenate([[0.0], vals])
        d = 0.0
        if self._static is not None:
            x = None if output.x is None else np.array(output.x)
            d = float(np.real(self._static(output.kind, x)))
        return row, d

    def residues(self, output: str | Output = "hub") -> NDArray[np.float64]:
        """Modal residues ``c_k b_k`` of one output, rigid-body mode first.

        ``G(s) = r₀/s² + Σ_k r_k / (s² + 2ζω_k s + ω_k²)`` (+ static correction), with
        ``b_k = θ_k`` the modal input of the hub torque and ``c_k`` the output of mode k.
        """
        out = Output.parse(output, self.system)
        row, _ = self.output_row(out)
        b = np.concatenate([[1.0 / np.sqrt(self.rigid_inertia)], self.theta])
        return row * b

    def state_space(
        self, outputs: tuple[str | Output, ...] = ("hub",), damping: float | None = None
    ) -> StateSpaceModel:
        """Modal state space: states are the modal displacements, then their rates."""
        zeta = self.damping if damping is None else float(damping)
        if not (np.isfinite(zeta) and zeta >= 0):
            raise ValueError(f"damping = {damping!r} is out of range: it must be >= 0")
        n = self.omega.size + 1
        w = np.concatenate([[0.0], self.omega])
        A = np.zeros((2 * n, 2 * n))
        A[:n, n:] = np.eye(n)
        A[n:, :n] = -np.diag(w**2)
        A[n:, n:] = -np.diag(2.0 * zeta * w)
        b = np.concatenate([[1.0 / np.sqrt(self.rigid_inertia)], self.theta])
        B = np.concatenate([np.zeros(n), b])[:, None]
        outs = [Output.parse(o, self.system) for o in outputs]
        rows, ds = zip(*(self.output_row(o) for o in outs), strict=True)
        C = np.hstack([np.array(rows), np.zeros((len(outs), n))])
        D = np.array(ds, dtype=float)[:, None]
        states = tuple(f"q{k}" for k in range(n)) + tuple(f"q{k}_dot" for k in range(n))
        return StateSpaceModel(A, B, C, D, ("u",), tuple(o.label for o in outs), states)
