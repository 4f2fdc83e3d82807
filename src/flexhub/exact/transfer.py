"""The exact transfer functions θ̄/ū and ȳ(x)/ū at any complex s (the seed's Eqs. 8–11, 30–33).

The seed's Eq. 31 (θ̄/ū) and Eq. 33 (ȳ/ū) are computed here without its closed form's
cancellation; :mod:`flexhub.exact.gss` keeps that closed form as printed (corrected).

Formulation (and why)
---------------------
The beam equation is solved exactly; there is no series truncation anywhere. In dimensionless
form (x̂ = x/L, μ = λ⁴ = −s²ρL⁴/EI, see :mod:`flexhub.exact.functions`) the solution at one s
is fixed by five linear conditions: two at the root, two at the tip, one for the hub.

* **Hub angle** (the fast path). Eliminating the tip conditions by hand gives
  ``θ̄/ū = (L/EI) Δ_c(λ)/Δ_f(λ)`` with the clamped- and free-hub characteristic functions in a
  product form whose every term has degree ≤ 1 in cosh/sinh and in cos/sin. Multiplying
  numerator and denominator by ``4e^{−λ}e^{iλ}`` (λ in the sector 0 ≤ arg λ ≤ π/4) makes
  every term bounded, so the plain cosh/sinh form's overflow near |σL| ≈ 710 and its
  catastrophic cancellation never occur. On s = jω, λ is real and the real forms (times
  2e^{−λ}) cost three transcendental functions and ~40 flops a point, evaluated in
  cache-sized chunks; elsewhere the complex forms cost about twice that.
* **Deflection, slope, bending moment.** For |λ| > 1.5 the 5×5 system is solved in the
  exponential basis ``e^{−λx̂}, e^{−λ(1−x̂)}, e^{iλx̂}, e^{iλ(1−x̂)}`` (each of modulus ≤ 1 on
  [0, 1]), one batched LAPACK solve per frequency, then evaluated at every x.
* For |λ| ≤ 1.5 all outputs use the Krylov functions (the paper's f, f′, f″, f‴) summed as
  power series, with the rigid-body part ``(r + x)θ`` and the factor μ taken out analytically.
  This keeps full accuracy down to s = 0, where the deflection has a finite limit and the hub
  angle the rigid double pole 1/(J s²).
* For |λ| > 10³⁰ the hub inertia alone is left: θ̄/ū = 1/(I_hub s²) to within 10⁻³⁰.

At s = 0 and exactly on a pole the result is complex infinity (inf + 0j), without warnings.
The functions have real coefficients, so G(conj s) = conj G(s) holds exactly.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..lti.modal import ModalModel, inverse_square, output_names, power_law_tail
from ..lti.profiles import Profile
from ..lti.statespace import StateSpaceModel
from ..lti.time_response import TimeResponse, check_times, until_bounded
from ..model import (
    FieldKind,
    Hub,
    Model,
    ModeShapes,
    Output,
    check_count,
    check_damping,
    check_hub,
    check_x,
)
from ..system import HubBeam
from . import bvp
from .functions import (
    SMALL_LAMBDA,
    canonical_lambda,
    characteristic_complex,
    characteristic_scaled,
    hub_ratio_real,
    krylov,
    krylov_h,
    small_tip,
)
from .modes import count_below, modal_data, mode_shapes, natural_lambdas

Array = NDArray[np.complex128]
_HUGE_Z = 1e60  # |s|/ω_ref above which |λ| > 1e30
_CHUNK = 8192


def _safe_ratio(num: Array, den: Array) -> Array:
    out = np.full(np.broadcast_shapes(num.shape, den.shape), complex(np.inf, 0.0))
    nb, db = np.broadcast_arrays(num, den)
    ok = db != 0
    out[ok] = nb[ok] / db[ok]
    return out


class ExactModel(Model):
    """The exact (infinite-dimensional) model of a :class:`~flexhub.HubBeam`.

    Parameters
    ----------
    system
        The physical system (default: the seed's Table 1).

    Notes
    -----
    Frequencies ``s`` are in rad/s (any complex array-like) and positions ``x`` in the
    system's length unit, in [0, L]; they broadcast like numpy. The formulation is in the
    module docstring; it implements the seed's Eqs. 8–11 and 30–33 (θ/u, ȳ/u) without
    truncation.

    Examples
    --------
    >>> import numpy as np
    >>> from flexhub import ExactModel
    >>> model = ExactModel()
    >>> g = model.hub_angle(1j * np.array([1.0, 10.0]))      # rad per lbf·ft
    >>> g.shape, bool(np.all(g.real < 0))
    ((2,), True)
    >>> model.mode_count(100.0)                               # modes below 100 rad/s
    2
    """

    def __init__(self, system: HubBeam | None = None) -> None:
        self.system = HubBeam.paper() if system is None else system
        sysm = self.system
        self._dims = sysm.dimensionless
        self._wref = sysm.frequency_scale
        self._L = sysm.length
        self._EI = sysm.bending_stiffness
        self._lambda_cache: dict[tuple[int, str], NDArray[np.float64]] = {}

    @property
    def name(self) -> str:
        return "exact"

    def __repr__(self) -> str:
        return f"ExactModel({self.system!r})"

    def _mu_huge(self, s: Array) -> tuple[Array, NDArray[np.bool_]]:
        """μ = −(s/ω_ref)², and where |λ| > 1e30 (there μ is set to 0, unused)."""
        z = s / self._wref
        huge = np.abs(z) > _HUGE_Z
        z = np.where(huge, 0.0, z)
        return -(z * z), huge

    # ------------------------------------------------------------------ small-|λ| pieces
    def _hub_angle_axis(self, lam: NDArray[np.float64]) -> Array:
        """θ̄/ū on s = jω from the real product forms; λ = √(|ω|/ω_ref) > 1.5, real."""
        dcr, dfr = hub_ratio_real(lam, *self._dims)
        g = np.zeros(lam.shape, dtype=complex)
        scale = self._L / self._EI
        g.real = np.divide(scale * dcr, dfr, out=np.full(lam.shape, np.inf), where=dfr != 0)
        return g

    # ------------------------------------------------------------------ hub angle
    def hub_angle(self, s: ArrayLike) -> Array:
        sa = np.asarray(s, dtype=complex)
        flat = sa.reshape(-1)
        out = np.empty(flat.shape, dtype=complex)
        # Work in cache-sized chunks: the formula has ~40 temporaries, and at 1e6 points
        # allocating them (not the arithmetic) would dominate.
        for i in range(0, flat.size, _CHUNK):
            out[i : i + _CHUNK] = self._hub_angle_flat(flat[i : i + _CHUNK])
        return out.reshape(sa.shape)

    def _hub_angle_flat(self, sa: Array) -> Array:
        scale = self._L / self._EI
        if not sa.real.any():
            # all on s = jω and above the series range: skip the masks (the common FRF case)
            lam = np.sqrt(np.abs(sa.imag) / self._wref)
            if lam.min() > SMALL_LAMBDA and lam.max() <= 1e30:
                return self._hub_angle_axis(lam)
        mu, huge = self._mu_huge(sa)
        amu = np.abs(mu)
        out = np.empty(sa.shape, dtype=complex)
        small = amu <= SMALL_LAMBDA**4
        large = ~(small | huge)
        axis = large & (sa.real == 0)
        large &= ~axis
        if small.any():
            m = mu[small]
            det, _, _, den = small_tip(m, self._dims)
            out[small] = _safe_ratio(scale * det, m * den)
        if axis.any():
            out[axis] = self._hub_angle_axis(np.sqrt(np.abs(sa[axis].imag) / self._wref))
        if large.any():
            lam, flip = canonical_lambda(mu[large])
            dc, df = characteristic_complex(lam, *self._dims)
            g = _safe_ratio(scale * dc, df)
            out[large] = np.where(flip, g.conj(), g)
        if huge.any():
            out[huge] = inverse_square(sa[huge]) / self.system.hub_inertia
        return _real_on_axes(out, mu)

    def characteristic(self, s: ArrayLike) -> tuple[Array, Array, Array]:
        """The clamped- and free-hub characteristic functions at complex ``s``, scaled.

        Parameters
        ----------
        s
            Laplace variable (rad/s), any complex array-like.

        Returns
        -------
        d_c, d_f, ell
            ``Δ_c(s) = d_c·e^ell`` and ``Δ_f(s) = d_f·e^ell``: entire functions of s whose
            zeros are the clamped-hub and free-hub poles (with the rigid double zero of Δ_f
            at s = 0), and ``θ/u = (L/EI) Δ_c/Δ_f``. See
            :func:`~flexhub.exact.functions.characteristic_scaled`.
        """
        sa = np.asarray(s, dtype=complex)
        mu = np.asarray(-((sa / self._wref) ** 2), dtype=complex)
        return characteristic_scaled(mu, self._dims)

    # ------------------------------------------------------------------ fields
    def field(self, kind: FieldKind, s: ArrayLike, x: ArrayLike) -> Array:
        order = _ORDER[kind]
        f = self._fields(s, x, order)
        # undo the normalisation: ȳ = L·f₀ (per ũ = uL/EI), ȳ' = f₁, M = f₂, V = f₃/L
        scale = (self._L**2 / self._EI, self._L / self._EI, 1.0, 1.0 / self._L)[order]
        return f if order == 2 else _scaled(f, scale)

    def _fields(self, s: ArrayLike, x: ArrayLike, order: int) -> Array:
        """Relative field ``d^order ȳ/dx̂^order`` per unit *normalised* torque ũ = uL/EI.

        Returns ȳ/L for order 0, ȳ' for 1, L·w'' for 2 and L²·w''' for 3. Each frequency is
        solved once and evaluated at every position it pairs with; the three regimes of |λ|
        (series, exponential basis, hub only) are separate steps.
        """
        sa = np.asarray(s, dtype=complex)
        xhat = check_x(self.system, x) / self._L
        shape = np.broadcast_shapes(sa.shape, xhat.shape)
        sf = sa.reshape(-1)
        inv = np.broadcast_to(np.arange(sf.size).reshape(sa.shape), shape).reshape(-1)
        xb = np.broadcast_to(xhat, shape).reshape(-1)
        mu, huge = self._mu_huge(sf)
        small = np.abs(mu) <= SMALL_LAMBDA**4
        large = ~(small | huge)
        out = np.empty(inv.shape, dtype=complex)
        steps = ((small, self._small_field), (large, self._large_field), (huge, self._huge_field))
        for mask, step in steps:
            if not mask.any():
                continue
            idx = np.flatnonzero(mask)
            sel = mask[inv]
            # position of each selected point's frequency within idx
            where = np.full(sf.size, -1)
            where[idx] = np.arange(idx.size)
            out[sel] = step(sf[idx], mu[idx], where[inv[sel]], xb[sel], order)
        return _real_on_axes(out, mu[inv]).reshape(shape)

    def _small_field(
        self, s: Array, mu: Array, pos: NDArray[np.intp], xs: NDArray[np.float64], order: int
    ) -> Array:
        """|λ| ≤ 1.5: Krylov power series, with the rigid part (r + x)θ and μ taken out."""
        det, nc, nd, den = (v[pos] for v in small_tip(mu, self._dims))
        mu = mu[pos]
        r = self._dims[0]
        t = mu * xs**4
        g0, g1, g2, g3 = krylov(t)
        if order == 0:
            h0, h1 = krylov_h(t)
            num = det * xs**4 * (r * h0 + xs * h1) + nc * xs**2 * g2 + nd * xs**3 * g3
        elif order == 1:
            h0, _ = krylov_h(t)
            num = det * (r * xs**3 * g3 + xs**4 * h0) + nc * xs * g1 + nd * xs**2 * g2
        elif order == 2:
            num = det * (r * xs**2 * g2 + xs**3 * g3) + nc * g0 + nd * xs * g1
        else:
            num = det * (r * xs * g1 + xs**2 * g2) + nc * mu * xs**3 * g3 + nd * g0
        return _safe_ratio(num, den)

    def _large_field(
        self, s: Array, mu: Array, pos: NDArray[np.intp], xs: NDArray[np.float64], order: int
    ) -> Array:
        """|λ| > 1.5: one 5×5 solve per frequency in the exponential basis, then every x."""
        lam, flip = canonical_lambda(mu)
        coef = bvp.solve(bvp.ExpBasis(lam), lam**4, self._dims)
        lp = lam[pos]
        with np.errstate(invalid="ignore"):
            w = np.einsum("pj,pj->p", bvp.exp_values(lp, xs, order), coef[pos, :4])
            if order:
                w *= lp**order
        theta = coef[pos, 4]
        rhat = self._dims[0]
        with np.errstate(invalid="ignore"):
            rigid = (rhat + xs) * theta if order == 0 else (theta if order == 1 else 0.0)
            f = w - rigid
        # exactly on a pole the 5×5 is singular: complex infinity, not inf − inf
        f = np.where(np.isfinite(coef[pos]).all(axis=1), f, complex(np.inf, 0.0))
        return np.where(flip[pos], f.conj(), f)

    def _huge_field(
        self, s: Array, mu: Array, pos: NDArray[np.intp], xs: NDArray[np.float64], order: int
    ) -> Array:
        """|λ| > 10³⁰: the beam no longer moves; the frame turns with θ = 1/(I_hub s²)."""
        rhat = self._dims[0]
        shat = np.asarray(s[pos] / self._wref, dtype=np.complex128)
        th = inverse_square(shat) / self._dims[3]
        interior = xs > 0
        if order == 0:
            return np.where(interior, -(rhat + xs) * th, 0.0)
        if order == 1:
            return np.where(interior, -th, 0.0)
        return np.zeros(xs.shape, dtype=complex)

    # ------------------------------------------------------------------ modes
    def natural_frequencies(self, n: int | None = 10, hub: Hub = "free") -> NDArray[np.float64]:
        """The first ``n`` exact natural frequencies (rad/s), certified by mode counting.

        Parameters
        ----------
        n
            How many (≥ 1). ``None`` is refused: the exact model has infinitely many.
        hub
            ``"free"`` gives the poles of θ/u, ``"clamped"`` its zeros (the hub held fixed).
            See :mod:`flexhub.exact.modes`.

        Returns
        -------
        ndarray
            rad/s, ascending, rigid-body mode excluded.

        Examples
        --------
        >>> from flexhub import ExactModel
        >>> ExactModel().natural_frequencies(3).round(4)
        array([  5.5313,  51.7418, 155.9169])
        """
        if n is None:
            raise ValueError("n = None: the exact model has infinitely many modes; give n >= 1")
        return self._wref * self._lambdas(check_count(n), check_hub(hub)) ** 2

    def _lambdas(self, n: int, hub: Hub) -> NDArray[np.float64]:
        """Certified wavenumbers, remembered per (n, hub): the system is frozen."""
        key = (n, hub)
        if key not in self._lambda_cache:
            if len(self._lambda_cache) > 32:
                self._lambda_cache.clear()
            lam = natural_lambdas(self._dims, n, hub)
            lam.setflags(write=False)
            self._lambda_cache[key] = lam
        return self._lambda_cache[key]

    def mode_count(self, omega: ArrayLike, hub: Hub = "free") -> Any:
        """How many flexible natural frequencies lie strictly below ω (Wittrick–Williams).

        Parameters
        ----------
        omega
            Frequency or frequencies in rad/s, finite and ≥ 0.
        hub
            ``"free"`` or ``"clamped"``.

        Returns
        -------
        int or ndarray of int
            A Python int for a scalar ``omega``, else an int64 array of its shape.
        """
        w = np.asarray(omega, dtype=float)
        if np.any(~np.isfinite(w)) or np.any(w < 0):
            raise ValueError("omega must be finite and >= 0 (rad/s)")
        c = count_below(self._dims, np.sqrt(w / self._wref), check_hub(hub))
        return int(c) if np.ndim(omega) == 0 else c

    def mode_shapes(self, n: int, x: ArrayLike, hub: Hub = "free") -> ModeShapes:
        xa = check_x(self.system, x).reshape(-1)
        return mode_shapes(self.system, check_count(n), xa, check_hub(hub))

    # ------------------------------------------------------------------ modal models
    def modal_model(
        self, n: int, damping: float = 0.0, static_correction: bool = False
    ) -> ModalModel:
        """The exact modal expansion truncated to ``n`` flexible modes.

        Parameters
        ----------
        n
            Flexible modes kept (≥ 1).
        damping
            Modal damping ratio ζ ≥ 0 of every mode.
        static_correction
            Add the left-out modes' static contribution as a constant, computed exactly from
            the closed form (Laurent coefficient at s = 0).
        """
        return modal_data(self, check_count(n), check_damping(damping), static_correction)

    def forced_response(
        self,
        t: ArrayLike,
        torque: Profile,
        outputs: Any = ("hub",),
        tol: float = 1e-6,
        max_modes: int = 2048,
    ) -> TimeResponse:
        """The exact response to a torque profile from rest, to a requested tolerance.

        The sum over the certified modes, each integrated in closed form over every piece of
        the profile (:mod:`flexhub.lti.time_response`), plus the exact quasi-static part of
        every mode left out (the static correction, ``D u(t)``). What the left-out modes add
        beyond it is bounded: integrating by parts, mode k contributes at most
        ``|c_k b_k|/ω_k² · TV(u)`` (``|c_k b_k|/ω_k · TV(u)`` to a rate), TV the profile's
        total variation; the tail of that sum is estimated by a power-law fit to the computed
        terms. The number of modes doubles from 32 until the bound is below ``tol`` times
        each output's peak, or reaches ``max_modes`` (then a warning gives the bound).

        Parameters
        ----------
        t
            Times (s), sorted, ≥ 0.
        torque
            A :class:`~flexhub.lti.profiles.Profile` (torque units).
        outputs
            Output names (``"hub"``, ``"tip"``, ``"moment@0"``, ``"hub_rate"``, …).
        tol
            Relative bound on the left-out modes, > 0.
        max_modes
            Most modes used.

        Returns
        -------
        TimeResponse
            With ``bound[name]`` the absolute bound on the left-out modes.

        Examples
        --------
        >>> import numpy as np
        >>> from flexhub import ExactModel, BangBang
        >>> m = ExactModel()
        >>> slew = BangBang(amplitude=4 * m.system.total_inertia / 10**2, duration=10.0)
        >>> r = m.forced_response([0.0, 5.0, 10.0], slew, outputs=("hub",))
        >>> round(float(r["hub"][1]), 6), round(r.rigid_angle, 12)   # rad: mid-slew, and sized
        (0.501424, 1.0)
        """
        ta = check_times(t)
        if not isinstance(torque, Profile):
            raise ValueError(f"torque must be a flexhub profile, got {torque!r}")
        if not (np.isfinite(tol) and tol > 0):
            raise ValueError(f"tol = {tol!r} is out of range: it must be > 0")
        items = (outputs,) if isinstance(outputs, str | Output) else tuple(outputs)
        names, outs = output_names(self.system, [o for o in items if o != "energy"] or ["hub"])
        tv = torque.total_variation()
        limit = check_count(max_modes, "max_modes")

        def run(n: int) -> tuple[TimeResponse, dict[str, float], dict[str, float]]:
            mm = self.modal_model(n, static_correction=True)
            resp = mm.forced_response(ta, torque, outputs)
            bounds = {nm: 0.0 for nm in resp.outputs}  # energy: of the modes summed
            for nm, o in zip(names, outs, strict=True):
                row, _ = mm.output_row(o)
                terms = np.abs(row[1:] * mm.theta) / (mm.omega if o.rate else mm.omega**2)
                bounds[nm] = power_law_tail(terms) * tv
            peaks = {nm: max(float(np.max(np.abs(resp[nm]))), 1e-300) for nm in resp.outputs}
            return resp, bounds, peaks

        resp, _, bounds = until_bounded(run, 32, limit, tol, "modes")
        return dataclasses.replace(resp, bound=bounds, model=self.name)

    def state_space(
        self,
        outputs: tuple[str | Output, ...] = ("hub",),
        damping: float = 0.0,
        n_modes: int | None = None,
        static_correction: bool = False,
    ) -> StateSpaceModel:
        """Reduced-order state space from ``n_modes`` exact modes plus the rigid-body mode.

        Parameters
        ----------
        outputs
            The outputs (:class:`~flexhub.Output` or strings).
        damping
            Modal damping ratio ζ ≥ 0.
        n_modes
            Exact flexible modes kept; required (the exact model is infinite-dimensional).
        static_correction
            Add the left-out modes' static contribution as a feed-through D.

        Examples
        --------
        >>> from flexhub import ExactModel
        >>> ss = ExactModel().state_space(("hub", "tip"), n_modes=4)
        >>> ss.A.shape, ss.outputs
        ((10, 10), ('hub', 'deflection@4'))
        """
        if n_modes is None:
            raise ValueError(
                "n_modes = None: the exact model is infinite-dimensional; give the number of "
                "modes to keep (n_modes >= 1)"
            )
        return self.modal_model(n_modes, damping, static_correction).state_space(outputs)

    def to_control(
        self,
        outputs: tuple[str | Output, ...] = ("hub",),
        damping: float = 0.0,
        n_modes: int | None = None,
        static_correction: bool = False,
    ) -> Any:
        """:meth:`state_space` as a ``control.StateSpace``: same arguments, ``n_modes`` required."""
        return self.state_space(outputs, damping, n_modes, static_correction).to_control()


_ORDER: dict[str, int] = {"deflection": 0, "slope": 1, "bending_moment": 2, "shear_force": 3}


def _scaled(z: Array, k: float) -> Array:
    """``z·k`` that keeps complex infinity (inf + 0j) as it is, instead of inf + nan·j."""
    inf = np.isinf(z)
    if not inf.any():
        return z * k
    out = np.where(inf, z, 0.0)
    out[~inf] = z[~inf] * k
    return out


def _real_on_axes(g: Array, mu: Array) -> Array:
    """On real μ (s real or on the jω axis) the exact answer is real: drop rounding noise."""
    return np.where(mu.imag == 0, g.real + 0j, g)
