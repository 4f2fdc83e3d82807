"""The interface every model answers, exact or approximate, under the same names.

A comparison of models is one loop::

    for model in (ExactModel(sys), AssumedModesModel(sys, 20), FiniteElementModel(sys, 40)):
        print(model.natural_frequencies(6), model.hub_angle(1j * 10.0))
"""

from __future__ import annotations

import re
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .system import HubBeam

if TYPE_CHECKING:
    from .analysis.frequency_response import FrequencyResponse
    from .analysis.statespace import StateSpaceModel

Hub = Literal["free", "clamped"]
OutputKind = Literal["hub_angle", "deflection", "slope", "bending_moment"]

_UNITS = {
    "hub_angle": "rad per unit torque",
    "deflection": "length per unit torque",
    "slope": "rad per unit torque",
    "bending_moment": "moment per unit torque, dimensionless",
}


@dataclass(frozen=True)
class Output:
    """One measured quantity: the hub angle, or the deflection, slope or bending moment at x.

    ``Output.parse`` accepts ``"hub"``, ``"tip"`` (deflection at x = L), ``"x=1.5"``
    (deflection at x), and ``"slope@x"``, ``"moment@x"``, ``"deflection@x"`` with x a number
    or ``L``.
    """

    kind: OutputKind
    x: float | None = None

    @classmethod
    def parse(cls, spec: str | Output, system: HubBeam) -> Output:
        if isinstance(spec, Output):
            out = spec
        else:
            text = spec.strip().lower()
            kinds: dict[str, OutputKind] = {
                "deflection": "deflection",
                "slope": "slope",
                "moment": "bending_moment",
                "bending_moment": "bending_moment",
            }
            if text in ("hub", "hub_angle", "theta"):
                return cls("hub_angle")
            if text == "tip":
                return cls("deflection", system.length)
            m = re.fullmatch(r"(?:x=|(deflection|slope|moment|bending_moment)@)(.+)", text)
            if not m:
                raise ValueError(
                    f"output {spec!r} is not understood: use hub, tip, x=VALUE, "
                    "deflection@X, slope@X or moment@X"
                )
            kind: OutputKind = kinds[m.group(1)] if m.group(1) else "deflection"
            xs = m.group(2).strip()
            try:
                x = system.length if xs == "l" else float(xs)
            except ValueError:
                raise ValueError(f"output {spec!r}: position {xs!r} is not a number") from None
            out = cls(kind, x)
        if out.kind != "hub_angle":
            if out.x is None or not (0.0 <= out.x <= system.length) or not np.isfinite(out.x):
                raise ValueError(
                    f"output position x = {out.x} is out of range: it must lie in "
                    f"[0, {system.length:g}] (the beam length)"
                )
        return out

    @property
    def label(self) -> str:
        if self.kind == "hub_angle":
            return "hub angle θ/u"
        names = {"deflection": "deflection y", "slope": "slope y'", "bending_moment": "moment M"}
        return f"{names[self.kind]}(x={self.x:g})/u"

    @property
    def units(self) -> str:
        return _UNITS[self.kind]


def check_x(system: HubBeam, x: ArrayLike) -> NDArray[np.float64]:
    xa = np.asarray(x, dtype=float)
    if not np.all(np.isfinite(xa)) or np.any(xa < 0) or np.any(xa > system.length):
        raise ValueError(f"x must lie in [0, {system.length:g}] (the beam length), got {x!r}")
    return xa


def check_hub(hub: str) -> Hub:
    if hub not in ("free", "clamped"):
        raise ValueError(f"hub must be 'free' or 'clamped', got {hub!r}")
    return hub  # type: ignore[return-value]


@dataclass(frozen=True)
class ModeShapes:
    """Mass-normalised mode shapes.

    ``hub_angle[k]`` is the hub rotation of mode k (0 for a clamped hub) and
    ``deflection[k, i]`` the beam deflection ȳ relative to the rotating frame at ``x[i]``.
    Normalisation: ``I_hub θ² + ∫ρ w² dx + m w(L)² + I_tip w'(L)² = 1`` with the absolute
    deflection ``w = ȳ + (r + x)θ``.
    """

    omega: NDArray[np.float64]
    x: NDArray[np.float64]
    hub_angle: NDArray[np.float64]
    deflection: NDArray[np.float64]
    slope: NDArray[np.float64]
    curvature: NDArray[np.float64]


class Model(ABC):
    """A linear model of the hub–beam–tip system, input the hub torque u."""

    system: HubBeam

    @property
    def name(self) -> str:
        return type(self).__name__

    # --- transfer functions at complex s -------------------------------------------------
    @abstractmethod
    def hub_angle(self, s: ArrayLike) -> NDArray[np.complex128]:
        """θ̄(s)/ū(s) at complex ``s`` (rad/s)."""

    @abstractmethod
    def deflection(self, s: ArrayLike, x: ArrayLike) -> NDArray[np.complex128]:
        """ȳ(x, s)/ū(s): deflection relative to the rotating frame, broadcasting s and x."""

    @abstractmethod
    def slope(self, s: ArrayLike, x: ArrayLike) -> NDArray[np.complex128]:
        """ȳ'(x, s)/ū(s)."""

    @abstractmethod
    def bending_moment(self, s: ArrayLike, x: ArrayLike) -> NDArray[np.complex128]:
        """M(x, s)/ū(s) with M = EI w''."""

    def transfer(self, s: ArrayLike, output: str | Output = "hub") -> NDArray[np.complex128]:
        """The transfer function of one :class:`Output` at complex ``s``."""
        out = Output.parse(output, self.system)
        if out.kind == "hub_angle":
            return self.hub_angle(s)
        func = {
            "deflection": self.deflection,
            "slope": self.slope,
            "bending_moment": self.bending_moment,
        }[out.kind]
        return func(s, float(out.x))  # type: ignore[arg-type]

    def frequency_response(
        self, omega: ArrayLike, output: str | Output = "hub"
    ) -> FrequencyResponse:
        """The response on s = jω, as a :class:`~flexhub.FrequencyResponse` (ω in rad/s)."""
        from .analysis.frequency_response import FrequencyResponse

        w = np.asarray(omega, dtype=float)
        if w.ndim != 1 or not np.all(np.isfinite(w)) or np.any(w < 0):
            raise ValueError("omega must be a 1-D array of finite frequencies >= 0 (rad/s)")
        out = Output.parse(output, self.system)
        return FrequencyResponse(w, self.transfer(1j * w, out), out.label, self.name)

    # --- modes ----------------------------------------------------------------------------
    @abstractmethod
    def natural_frequencies(self, n: int | None = None, hub: Hub = "free") -> NDArray[np.float64]:
        """The first ``n`` flexible natural frequencies in rad/s, ascending, rigid mode excluded."""

    @abstractmethod
    def mode_shapes(self, n: int, x: ArrayLike, hub: Hub = "free") -> ModeShapes:
        """The first ``n`` mass-normalised flexible mode shapes at positions ``x``."""

    # --- state space ---------------------------------------------------------------------
    @abstractmethod
    def state_space(
        self,
        outputs: tuple[str | Output, ...] = ("hub",),
        damping: float = 0.0,
    ) -> StateSpaceModel:
        """A state-space realisation with plain A, B, C, D arrays."""

    def to_control(
        self, outputs: tuple[str | Output, ...] = ("hub",), damping: float = 0.0
    ) -> object:
        """``control.StateSpace`` of :meth:`state_space` (needs ``flexhub[control]``)."""
        return self.state_space(outputs=outputs, damping=damping).to_control()
