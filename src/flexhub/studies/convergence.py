"""Convergence of the approximate models' natural frequencies towards the exact ones."""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from ..approx.assumed_modes import AssumedModesModel, IllConditionedWarning
from ..approx.finite_elements import FiniteElementModel
from ..exact.transfer import ExactModel
from ..model import Hub, check_hub
from ..system import HubBeam

Method = Literal["assumed-modes", "fem"]
METHODS: dict[str, str] = {"assumed-modes": "assumed modes", "fem": "finite elements"}


def make_model(system: HubBeam, method: str, size: int) -> AssumedModesModel | FiniteElementModel:
    """The approximate model of ``method`` ("assumed-modes" or "fem") at ``size``."""
    if method == "assumed-modes":
        return AssumedModesModel(system, size)
    if method == "fem":
        return FiniteElementModel(system, size)
    raise ValueError(f"method must be one of {', '.join(METHODS)}, got {method!r}")


@dataclass(frozen=True)
class ConvergenceResult:
    """Relative error of each natural frequency against the exact one, for each size.

    Parameters
    ----------
    method
        ``"assumed-modes"`` or ``"fem"``.
    hub
        ``"free"`` or ``"clamped"``.
    sizes
        Model sizes (number of assumed modes N or elements E), one row each.
    exact
        Exact frequencies (rad/s), shape ``(n_modes,)``.
    approx
        Approximate frequencies (rad/s), ``(len(sizes), n_modes)``; NaN where a model has
        fewer modes.
    """

    method: str
    hub: str
    sizes: NDArray[np.int64]
    exact: NDArray[np.float64]  # (n_modes,) rad/s
    approx: NDArray[np.float64]  # (len(sizes), n_modes) rad/s, NaN where the model has fewer

    @property
    def errors(self) -> NDArray[np.float64]:
        """``(ω_approx − ω_exact)/ω_exact``; ≥ 0 for a Rayleigh–Ritz method."""
        return (self.approx - self.exact) / self.exact

    def rate(self, mode: int = 1) -> float:
        """Fitted log–log slope of |error| against 1/size for one mode (1-based)."""
        e = np.abs(self.errors[:, mode - 1])
        ok = np.isfinite(e) & (e > 0)
        return float(np.polyfit(np.log(1.0 / self.sizes[ok]), np.log(e[ok]), 1)[0])

    def rows(self) -> list[dict[str, float | int | str]]:
        out: list[dict[str, float | int | str]] = []
        for i, n in enumerate(self.sizes):
            for k in range(self.exact.size):
                out.append(
                    {
                        "method": self.method,
                        "hub": self.hub,
                        "size": int(n),
                        "mode": k + 1,
                        "exact_rad_s": float(self.exact[k]),
                        "approx_rad_s": float(self.approx[i, k]),
                        "relative_error": float(self.errors[i, k]),
                    }
                )
        return out

    def __str__(self) -> str:
        head = (
            f"{METHODS.get(self.method, self.method)} vs exact ({self.hub} hub): "
            "relative error of ω_k"
        )
        cols = "".join(f"{'mode ' + str(k + 1):>11}" for k in range(self.exact.size))
        lines = [head, f"{'size':>6}{cols}"]
        for i, n in enumerate(self.sizes):
            vals = "".join(f"{e:11.2e}" for e in self.errors[i])
            lines.append(f"{int(n):>6}{vals}")
        return "\n".join(lines)


def convergence(
    system: HubBeam,
    method: str,
    sizes: Sequence[int],
    n_modes: int = 6,
    hub: Hub = "free",
) -> ConvergenceResult:
    """Relative frequency errors of ``method`` at each size against the exact model.

    Parameters
    ----------
    system
        The physical system.
    method
        ``"assumed-modes"`` or ``"fem"``.
    sizes
        Model sizes to build (N or E, each ≥ 1).
    n_modes
        Number of flexible modes compared.
    hub
        ``"free"`` or ``"clamped"``.

    Returns
    -------
    ConvergenceResult

    Examples
    --------
    >>> from flexhub import HubBeam, convergence
    >>> res = convergence(HubBeam.paper(), "fem", [8, 16, 32], n_modes=2)
    >>> bool(3.7 < res.rate(2) < 4.3)       # Hermite cubics: h⁴
    True
    """
    hub = check_hub(hub)
    if not sizes:
        raise ValueError("sizes must name at least one model size")
    exact = ExactModel(system).natural_frequencies(n_modes, hub=hub)
    approx = np.full((len(sizes), n_modes), np.nan)
    for i, n in enumerate(sizes):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", IllConditionedWarning)
            model = make_model(system, method, int(n))
        k = min(n_modes, model.ndof - 1)
        approx[i, :k] = model.natural_frequencies(k, hub=hub)
    return ConvergenceResult(method, hub, np.asarray(sizes, dtype=np.int64), exact, approx)
