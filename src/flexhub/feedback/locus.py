"""Root locus on the exact plant: closed-loop poles as one gain scales the whole law.

For the law ``k·C(s)`` the characteristic function is ``d_c Δ_f + k Σ n_i N_i``. At k = 0 its
zeros are the open-loop poles (certified by mode counting) and the controller's poles. The
locus is continued in k: at each gain the previous poles (and the rigid-body guesses at
that gain) seed the secant refinement, and the set is re-certified by the argument principle
(:meth:`~flexhub.feedback.ExactClosedLoop.poles`); where that fails, the gain step is halved.
The branches are then matched from one gain to the next by nearest distance, so each column
of :attr:`RootLocus.poles` follows one pole.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import linear_sum_assignment

from ..lti.roots import CertificationError
from ..model import Model
from .closed_loop import closed_loop
from .controllers import ControllerLike, as_controller

CArray = NDArray[np.complex128]


@dataclass(frozen=True)
class RootLocus:
    """Closed-loop poles along a gain sweep.

    Parameters
    ----------
    gains
        The gain factors k (ascending), shape ``(G,)``.
    poles
        ``(G, n)`` complex poles (rad/s), Im ≥ 0; column j follows one branch.
    open_loop
        The poles at k = 0 (rad/s).
    zeros
        Where the branches end as k → ∞: the zeros of ``Σ n_i N_i`` (for a hub sensor with
        a PD law, the clamped-hub frequencies and the PD zero −kp/kd), as far as known.
    """

    gains: NDArray[np.float64]
    poles: CArray
    open_loop: CArray
    zeros: CArray

    def plot(self, ax: Any = None, **line_kw: Any) -> Any:
        """The locus in the s-plane (needs ``flexhub[plot]``)."""
        from ..plotting import root_locus_plot

        return root_locus_plot(self, ax=ax, **line_kw)


def root_locus(
    model: Model,
    controller: ControllerLike,
    gains: ArrayLike,
    sensor: Any = "hub",
    n: int = 12,
) -> RootLocus:
    """The first ``n`` closed-loop poles for ``gains[i] × controller``.

    Parameters
    ----------
    model
        The plant (exact: certified at every gain; approximate: eigenvalues).
    controller
        The law to scale.
    gains
        Gain factors k > 0, any order (sorted on return).
    sensor
        The sensor(s), as for :meth:`~flexhub.Model.closed_loop`.
    n
        Poles tracked (closed upper half-plane, the lowest n by |s| at each gain).
    """
    ctrl = as_controller(controller)
    g = np.sort(np.asarray(gains, dtype=float).reshape(-1))
    if g.size == 0 or not np.all(np.isfinite(g)) or np.any(g <= 0):
        raise ValueError("gains must be a non-empty list of finite values > 0")
    base = closed_loop(model, ctrl.scaled(0.0), sensor).poles(n)
    rows: list[CArray] = []
    prev = base
    k_done = 0.0
    for k in g:
        # continue from k_done to k, halving the step where certification fails
        target = float(k)
        step = target - k_done
        while k_done < target:
            kk = min(k_done + step, target)
            try:
                p = closed_loop(model, ctrl.scaled(kk), sensor).poles(n)
            except CertificationError:
                step /= 2
                if step < 1e-9 * target:
                    raise
                continue
            prev = _match(prev, p)
            k_done = kk
        rows.append(prev)
    zeros = _zeros(model, ctrl, sensor)
    return RootLocus(g, np.array(rows), base, zeros)


def _match(prev: CArray, new: CArray) -> CArray:
    """``new`` reordered so that column j is nearest to ``prev[j]`` (assignment problem)."""
    cost = np.abs(prev[:, None] - new[None, :])
    _, cols = linear_sum_assignment(cost)
    return new[cols]


def _zeros(model: Model, ctrl: Any, sensor: Any) -> CArray:
    """Known end points as k → ∞: clamped-hub frequencies and the controller's zeros."""
    out: list[complex] = []
    sensors = sensor if isinstance(sensor, tuple | list) else (sensor,)
    if all(str(s).startswith("hub") for s in sensors):
        try:
            out += list(model.poles(10, hub="clamped"))  # damped where the plant is
        except ValueError:
            pass
    num = np.zeros(1)
    for i, (_, rate) in enumerate(ctrl.channels):
        term = np.polymul(np.asarray(ctrl.num[i]), [1.0, 0.0]) if rate else np.asarray(ctrl.num[i])
        num = np.polyadd(num, term)
    if np.asarray(num).size > 1:
        out += list(np.roots(num))
    return np.asarray(out, dtype=complex)
