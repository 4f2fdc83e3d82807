"""Sensitivities: derivatives of natural frequencies and closed-loop poles by system field.

Natural frequencies
-------------------
``∂ω_k/∂p`` for every smooth field p from the characteristic function by implicit
differentiation: with Δ(λ; d) = 0 at the root (d the dimensionless ratios),
``dλ/dp = −(Σ_j ∂Δ/∂d_j ∂d_j/∂p)/(∂Δ/∂λ)`` and ``ω = ω_ref λ²``. The partial derivatives of
Δ are taken by the complex step (exact to rounding: Δ is real-analytic in λ and d), those of d
and ω_ref in closed form.

Closed-loop poles
-----------------
A closed-loop pole s* is a zero of the entire closed-loop characteristic function F(s; p)
(:mod:`flexhub.feedback.closed_loop`), so ``ds*/dp = −(∂F/∂p)/(∂F/∂s)`` at s*. F is complex
at complex s, so the complex step does not apply; instead

- ``∂F/∂s`` comes from Cauchy's integral on a small circle around s* (the trapezoidal rule
  on a circle converges geometrically for an entire function), and
- ``∂F/∂p`` from a sixth-order central difference of F at the fixed s* over systems with p
  perturbed (a fourth-order one-sided difference where p sits at the bottom of its range,
  e.g. an undamped system's damping).

Every factor of F that does not vanish at s* (its scaling ``e^ℓ``, any normalisation that
depends on p) cancels from the ratio, because F(s*) = 0.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..exact.functions import characteristic_analytic
from ..exact.transfer import ExactModel
from ..feedback.controllers import ControllerLike
from ..model import Hub, check_count, check_hub
from ..system import FIELD_NAMES, HubBeam

FArray = NDArray[np.float64]
CArray = NDArray[np.complex128]

#: Fields the undamped frequencies depend on smoothly (sensitivities are given for these).
SMOOTH = FIELD_NAMES[:8]
#: Fields a closed-loop pole sensitivity can be taken for (every real field).
CONTINUOUS = tuple(f for f in FIELD_NAMES if f != "appendages")


def _ratio_derivatives(s: HubBeam) -> tuple[FArray, FArray]:
    """∂d/∂p (4 × fields) and ∂ω_ref/∂p (fields) in closed form, for the SMOOTH fields."""
    r, L, rho = s.hub_radius, s.length, s.linear_density
    rl, rl3 = rho * L, rho * L**3
    _, mh, jh, hh = s.dimensionless
    w = s.frequency_scale
    idx = {f: i for i, f in enumerate(SMOOTH)}
    dd = np.zeros((4, len(SMOOTH)))
    dw = np.zeros(len(SMOOTH))
    dd[0, idx["hub_radius"]] = 1.0 / L
    dd[0, idx["length"]] = -r / L**2
    dd[1, idx["tip_mass"]] = 1.0 / rl
    dd[1, idx["linear_density"]] = -mh / rho
    dd[1, idx["length"]] = -mh / L
    dd[2, idx["tip_inertia"]] = 1.0 / rl3
    dd[2, idx["linear_density"]] = -jh / rho
    dd[2, idx["length"]] = -3.0 * jh / L
    dd[3, idx["hub_inertia"]] = 1.0 / rl3
    dd[3, idx["linear_density"]] = -hh / rho
    dd[3, idx["length"]] = -3.0 * hh / L
    dw[idx["youngs_modulus"]] = w / (2.0 * s.youngs_modulus)
    dw[idx["area_moment"]] = w / (2.0 * s.area_moment)
    dw[idx["linear_density"]] = -w / (2.0 * rho)
    dw[idx["length"]] = -2.0 * w / L
    return dd, dw


def frequency_sensitivities(system: HubBeam, n: int, hub: Hub = "free") -> FArray:
    """``∂ω_k/∂p`` (rad/s per unit of p) for the first n modes and every smooth field.

    Parameters
    ----------
    system
        A single-appendage system (the undamped frequencies are differentiated).
    n
        Modes (≥ 1).
    hub
        ``"free"`` or ``"clamped"``.

    Returns
    -------
    ndarray
        Shape ``(n, len(SMOOTH))``, columns in the order of :data:`SMOOTH`.
    """
    n, hub = check_count(n), check_hub(hub)
    if system.appendages != 1:
        raise ValueError("frequency_sensitivities is for one appendage (appendages = 1)")
    dims = np.array(system.dimensionless)
    w = system.frequency_scale
    lam = np.sqrt(ExactModel(system.undamped()).natural_frequencies(n, hub) / w)
    h = 1e-30

    def delta(x: Any, d: Any) -> Any:
        return characteristic_analytic(x, d, hub)

    # complex step: Δ is analytic in λ and in the ratios; Im Δ(x + ih)/h = ∂Δ to rounding
    dl = np.imag(delta(lam + 1j * h, tuple(dims.astype(complex)))) / h
    dd_partial = np.empty((n, 4))
    for j in range(4):
        d = dims.astype(complex)
        d[j] += 1j * h
        dd_partial[:, j] = np.imag(delta(lam.astype(complex), tuple(d))) / h
    dd, dw = _ratio_derivatives(system)
    dlam = -(dd_partial @ dd) / dl[:, None]  # (n, fields)
    return np.asarray(lam[:, None] ** 2 * dw[None, :] + w * 2.0 * lam[:, None] * dlam)


def _field_step(system: HubBeam, field: str, s_max: float) -> float:
    """A difference step for ``field``: 1e-3 of its value, or 1e-4 of its natural scale at 0.

    The Kelvin–Voigt time enters as τ|s|, so its step is also capped at 1e-4/|s|max: the
    poles are strongly nonlinear in τ once τ|s| is not small.
    """
    v = float(getattr(system, field))
    if field == "kelvin_voigt":
        return min(1e-3 * v, 1e-4 / s_max) if v > 0 else 1e-4 / s_max
    if v > 0:
        return 1e-3 * v
    rl, L, w = system.linear_density * system.length, system.length, system.frequency_scale
    scale = {
        "hub_radius": L,
        "tip_mass": rl,
        "tip_inertia": rl * L**2,
        "beam_viscous": system.linear_density * w,
        "hub_viscous": system.total_inertia * w,
    }[field]
    return 1e-4 * scale


_CENTRAL = (np.array([-1.0, 9.0, -45.0, 0.0, 45.0, -9.0, 1.0]) / 60.0, np.arange(-3, 4))
_FORWARD = (np.array([-25.0, 48.0, -36.0, 16.0, -3.0]) / 12.0, np.arange(0, 5))


def closed_loop_sensitivities(
    system: HubBeam,
    controller: ControllerLike,
    n: int = 6,
    sensor: Any = "hub",
    fields: tuple[str, ...] = CONTINUOUS,
) -> tuple[CArray, CArray]:
    """Closed-loop poles of the exact plant and ``∂s/∂p`` (rad/s per unit of p).

    Parameters
    ----------
    system
        The plant (damped and several appendages allowed).
    controller
        The control law, as for :meth:`flexhub.ExactModel.closed_loop`.
    n
        Poles (≥ 1): the first n certified closed-loop poles, Im s ≥ 0, by modulus.
    sensor
        The measured output(s), as for :meth:`~flexhub.ExactModel.closed_loop`.
    fields
        Fields to differentiate by (any of :data:`CONTINUOUS`).

    Returns
    -------
    poles : ndarray of complex, shape (n,)
        rad/s.
    derivatives : ndarray of complex, shape (n, len(fields))
        ``∂s_k/∂p_j``. A pole at the origin held there by the loop's structure (a zero gain)
        has derivative 0. A multiple pole has none: ``ValueError``.
    """
    n = check_count(n)
    for f in fields:
        if f not in CONTINUOUS:
            raise ValueError(f"field {f!r} must be one of {', '.join(CONTINUOUS)}")
    loop: Any = ExactModel(system).closed_loop(controller, sensor)
    poles = np.asarray(loop.poles(n), dtype=complex)
    scale = system.frequency_scale
    at0 = np.abs(poles) < 1e-12 * scale
    # ∂F/∂s by Cauchy's integral, with F normalised to order 1 on each circle
    m = 16
    z = np.exp(2j * np.pi * np.arange(m) / m)
    r = 1e-3 * np.maximum(np.abs(poles), 1e-3 * scale)
    ring = poles[:, None] + r[:, None] * z[None, :]
    log_ring = loop.log_characteristic(ring)
    norm = np.max(log_ring.real, axis=1)
    dfds = np.mean(np.exp(log_ring - norm[:, None]) / z[None, :], axis=1) / r
    # on each ring max |F| = 1 after the normalisation; at a simple zero |F'| r is of order 1
    multiple = ~at0 & (np.abs(dfds) * r < 1e-8)
    if multiple.any():
        raise ValueError(
            f"closed-loop pole {poles[multiple][0]:.6g} is multiple (dF/ds = 0 there): "
            "it has no derivative with respect to a field"
        )

    out = np.zeros((n, len(fields)), dtype=complex)
    live = ~at0
    for j, f in enumerate(fields):
        v = float(getattr(system, f))
        h = _field_step(system, f, float(np.abs(poles).max()))
        coef, k = _CENTRAL
        if v - 3 * h < 0:
            coef, k = _FORWARD
        dfdp = np.zeros(int(live.sum()), dtype=complex)
        for ck, kk in zip(coef, k, strict=True):
            if ck == 0:  # the central stencil's middle point
                continue
            other: Any = ExactModel(system.replace(**{f: v + kk * h})).closed_loop(
                controller, sensor
            )
            dfdp += ck * np.exp(other.log_characteristic(poles[live]) - norm[live])
        dfdp /= h
        out[live, j] = -dfdp / dfds[live]
    return poles, out
