"""Torque (and reference) profiles: exact pieces, exact Laplace transforms, rest-to-rest sizing.

A profile is a sum of pieces on half-open intervals [a, b) (they may overlap; ``p + q`` adds
two profiles), each
``u(t) = Re Σ_k c_k (t − a)^k e^{α (t − a)}`` with one exponent α per piece: α = 0 gives a
polynomial (step, bang-bang, ramps), α = iΩ a sinusoid (versine). Responses are then
integrated in closed form piece by piece (:mod:`flexhub.lti.time_response`), with no
interpolation across a jump, and the Laplace transform is exact:
``U(s) = Σ_pieces e^{−s a} Σ_k c_k ∫₀^{b−a} σ^k e^{(α − s)σ} dσ``.

Rest-to-rest helpers size a profile so that the *rigid* body, inertia J, turns by θ_f in
time T and stops: bang-bang ``U = 4 J θ_f / T²``; the versine angle ``θ_f (1 − cos πt/T)/2``
needs ``u = J θ_f (π²/2T²) cos(πt/T)``; Junkins' smoothed bang-bang ramps each switch
linearly over a time τ.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

FArray = NDArray[np.float64]
CArray = NDArray[np.complex128]


@dataclass(frozen=True)
class Piece:
    """``Re Σ_k coef[k] (t − start)^k e^{alpha (t − start)}`` on ``[start, end)``.

    Parameters
    ----------
    start, end
        The interval (s); ``end`` may be inf for the last piece.
    coef
        Complex polynomial coefficients, lowest power first (torque units, per s^k).
    alpha
        The exponent (1/s): 0 for a polynomial, iΩ for a sinusoid.
    """

    start: float
    end: float
    coef: tuple[complex, ...]
    alpha: complex = 0j


def _check(name: str, v: float, positive: bool = True) -> float:
    x = float(v)
    if not math.isfinite(x) or (positive and x <= 0) or (not positive and x < 0):
        rng = "> 0" if positive else ">= 0"
        raise ValueError(f"{name} = {v!r} is out of range: it must be a finite number {rng}")
    return x


@dataclass(frozen=True)
class Profile:
    """A torque profile u(t) (torque units), zero before its first piece.

    Parameters
    ----------
    pieces
        The pieces; where they overlap, they add.
    name
        Display name.
    """

    pieces: tuple[Piece, ...]
    name: str = "profile"
    breakpoints: FArray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        ends = [(p.start, p.end) for p in self.pieces]
        for a, b in ends:
            if not (math.isfinite(a) and a >= 0 and b > a):
                raise ValueError(f"a profile piece [{a}, {b}) is empty or starts before 0")
        bp = sorted({v for ab in ends for v in ab if math.isfinite(v)})
        object.__setattr__(self, "breakpoints", np.asarray(bp, dtype=float))

    def __add__(self, other: Profile) -> Profile:
        if not isinstance(other, Profile):
            return NotImplemented
        return Profile(self.pieces + other.pieces, f"{self.name} + {other.name}")

    def active(self, a: float) -> list[Piece]:
        """The pieces active on the segment that starts at breakpoint ``a``."""
        return [p for p in self.pieces if p.start <= a < p.end]

    @property
    def end(self) -> float:
        """When the last piece ends (s); inf for a profile that never ends (a step)."""
        return max(p.end for p in self.pieces) if self.pieces else 0.0

    def __call__(self, t: ArrayLike) -> FArray:
        """u(t) at times t (s); right-continuous at a jump."""
        ta = np.asarray(t, dtype=float)
        out = np.zeros(ta.shape)
        for p in self.pieces:
            sel = (ta >= p.start) & (ta < p.end)
            if sel.any():
                out[sel] += _piece_value(p, ta[sel] - p.start)
        return out

    def laplace(self, s: ArrayLike) -> CArray:
        """The exact Laplace transform U(s), any complex s with Re s > 0 (or any, if finite)."""
        sa = np.asarray(s, dtype=complex)
        out = np.zeros(sa.shape, dtype=complex)
        for p in self.pieces:
            T = p.end - p.start
            beta = p.alpha - sa
            shift = np.exp(-sa * p.start)
            # Re of a complex piece: both c e^{ασ} and conj(c) e^{conj(α)σ}, halved
            for c, a in ((p.coef, p.alpha), (tuple(np.conj(p.coef)), np.conj(p.alpha))):
                b = a - sa
                acc = np.zeros(sa.shape, dtype=complex)
                for k, ck in enumerate(c):
                    if ck:
                        acc += ck * moment_integral(k, b, T)
                out += 0.5 * shift * acc
            del beta
        return out

    def total_variation(self) -> float:
        """∫|du|: the jumps at the breakpoints and the variation within the segments."""
        pts = [0.0, *[float(x) for x in self.breakpoints if x > 0]]
        tv = 0.0
        left = 0.0  # u just before the current breakpoint (0 before the profile)
        for k, a in enumerate(pts):
            b = pts[k + 1] if k + 1 < len(pts) else a + 1.0
            pieces = self.active(a)
            tv += abs(self._sum(pieces, a, np.array([a]))[0] - left)
            if k + 1 < len(pts):
                x = np.linspace(a, b, 2001)
                v = self._sum(pieces, a, x)
                tv += float(np.sum(np.abs(np.diff(v))))
                left = float(v[-1])
            else:
                left = 0.0
        return tv

    @staticmethod
    def _sum(pieces: list[Piece], a: float, x: FArray) -> FArray:
        """Σ of the pieces at times x of the segment starting at a (left limit at its end)."""
        out = np.zeros(x.shape)
        for p in pieces:
            out += _piece_value(p, x - p.start)
        return out


def _piece_value(p: Piece, sigma: FArray) -> FArray:
    acc = np.zeros(sigma.shape, dtype=complex)
    for k, ck in enumerate(p.coef):
        if ck:
            acc = acc + ck * sigma**k
    return np.real(acc * np.exp(p.alpha * sigma))


def moment_integral(k: int, beta: ArrayLike, T: float) -> CArray:
    """``∫₀^T σ^k e^{βσ} dσ`` for any complex β (array), T > 0 (inf needs Re β < 0).

    Recursion ``I_k = (T^k e^{βT} − k I_{k−1})/β`` where |βT| > 1, the power series
    ``T^{k+1} Σ_n (βT)^n / (n! (k + n + 1))`` where |βT| ≤ 1 (no cancellation near β = 0).
    """
    b = np.asarray(beta, dtype=complex)
    if math.isinf(T):
        # ∫₀^∞ σ^k e^{βσ} dσ = k!/(−β)^{k+1}, Re β < 0
        return np.asarray(math.factorial(k) / (-b) ** (k + 1), dtype=complex)
    z = b * T
    out = np.empty(b.shape, dtype=complex)
    small = np.abs(z) <= 1.0
    if small.any():
        zs = z[small]
        term = np.ones(zs.shape, dtype=complex)
        acc = term / (k + 1)
        for n in range(1, 40):
            term = term * zs / n
            acc = acc + term / (k + n + 1)
        out[small] = T ** (k + 1) * acc
    big = ~small
    if big.any():
        bb = b[big]
        e = np.exp(bb * T)
        ik = (e - 1.0) / bb
        for j in range(1, k + 1):
            ik = (T**j * e - j * ik) / bb
        out[big] = ik
    return out


# ----------------------------------------------------------------------------- profiles
def Step(amplitude: float, start: float = 0.0) -> Profile:
    """``u = amplitude`` from ``start`` on.

    Parameters
    ----------
    amplitude
        The step (torque units, or rad for a reference).
    start
        When it starts (s), ≥ 0.
    """
    a = float(amplitude)
    return Profile((Piece(_check("start", start, False), math.inf, (a,)),), f"step {a:g}")


def Pulse(amplitude: float, duration: float, start: float = 0.0) -> Profile:
    """``u = amplitude`` on ``[start, start + duration)``.

    Parameters
    ----------
    amplitude
        The level (torque units).
    duration
        How long (s), > 0.
    start
        When it starts (s), ≥ 0.
    """
    a, T, t0 = float(amplitude), _check("duration", duration), _check("start", start, False)
    return Profile((Piece(t0, t0 + T, (a,)),), f"pulse {a:g} × {T:g} s")


def BangBang(amplitude: float, duration: float) -> Profile:
    """``+U`` on (0, T/2), ``−U`` on (T/2, T), 0 after: a rest-to-rest slew of the rigid body.

    Parameters
    ----------
    amplitude
        U (torque units).
    duration
        T (s).
    """
    U, T = float(amplitude), _check("duration", duration)
    return Profile((Piece(0.0, T / 2, (U,)), Piece(T / 2, T, (-U,))), f"bang-bang ±{U:g}, {T:g} s")


def BangCoastBang(amplitude: float, burn: float, duration: float) -> Profile:
    """``+U`` on (0, t_b), coast, ``−U`` on (T − t_b, T).

    Parameters
    ----------
    amplitude
        U (torque units).
    burn
        t_b (s), at most T/2.
    duration
        T (s).
    """
    U, tb, T = float(amplitude), _check("burn", burn), _check("duration", duration)
    if 2 * tb > T:
        raise ValueError(f"burn = {burn!r} is out of range: it must be at most duration/2")
    pieces = [Piece(0.0, tb, (U,)), Piece(T - tb, T, (-U,))]
    return Profile(tuple(pieces), f"bang-coast-bang ±{U:g}, burns {tb:g} s of {T:g} s")


def Versine(amplitude: float, duration: float) -> Profile:
    """``u = A cos(πt/T)`` on (0, T): the torque of the versine angle θ_f (1 − cos πt/T)/2.

    Parameters
    ----------
    amplitude
        A (torque units); ``A = J θ_f π²/(2T²)`` for a rest-to-rest slew of θ_f.
    duration
        T (s).
    """
    A, T = float(amplitude), _check("duration", duration)
    return Profile((Piece(0.0, T, (A + 0j,), 1j * math.pi / T),), f"versine {A:g}, {T:g} s")


def SmoothBangBang(amplitude: float, duration: float, ramp: float) -> Profile:
    """Junkins' near-minimum-time bang-bang: each switch a linear ramp of length τ.

    ``u`` rises 0 → U over (0, τ), holds, falls U → −U over (T/2 − τ, T/2 + τ), holds, and
    returns to 0 over (T − τ, T). Antisymmetric about T/2, so rest-to-rest.

    Parameters
    ----------
    amplitude
        U (torque units).
    duration
        T (s).
    ramp
        τ (s), at most T/4.
    """
    U, T, tau = float(amplitude), _check("duration", duration), _check("ramp", ramp)
    if 4 * tau > T:
        raise ValueError(f"ramp = {ramp!r} is out of range: it must be at most duration/4")
    h = T / 2
    pieces = (
        Piece(0.0, tau, (0.0, U / tau)),
        Piece(tau, h - tau, (U,)),
        Piece(h - tau, h + tau, (U, -U / tau)),
        Piece(h + tau, T - tau, (-U,)),
        Piece(T - tau, T, (-U, U / tau)),
    )
    return Profile(tuple(p for p in pieces if p.end > p.start), f"smooth bang-bang ±{U:g}")


def Samples(t: ArrayLike, u: ArrayLike, hold: bool = False) -> Profile:
    """A profile from samples: piecewise linear between them, or held (zero-order hold).

    Parameters
    ----------
    t
        Sample times (s), strictly increasing, ≥ 0; the profile ends at the last.
    u
        Sample values (torque units).
    hold
        Hold each value until the next sample instead of interpolating linearly.
    """
    ta, ua = np.asarray(t, dtype=float), np.asarray(u, dtype=float)
    if ta.ndim != 1 or ta.shape != ua.shape or ta.size < 2:
        raise ValueError("t and u must be 1-D arrays of the same length >= 2")
    if not (np.all(np.isfinite(ta)) and np.all(np.isfinite(ua))) or np.any(np.diff(ta) <= 0):
        raise ValueError("t must be finite and strictly increasing, u finite")
    if ta[0] < 0:
        raise ValueError("t must start at or after 0")
    pieces = []
    for i in range(ta.size - 1):
        dt = ta[i + 1] - ta[i]
        slope = 0.0 if hold else (ua[i + 1] - ua[i]) / dt
        pieces.append(Piece(float(ta[i]), float(ta[i + 1]), (float(ua[i]), slope)))
    return Profile(tuple(pieces), f"samples ({'held' if hold else 'linear'})")


def VersineAngle(angle: float, duration: float) -> Profile:
    """The smooth slew trajectory ``θ_f (1 − cos(πt/T))/2`` on (0, T), then ``θ_f``: a reference.

    Parameters
    ----------
    angle
        θ_f (rad).
    duration
        T (s).
    """
    th, T = float(angle), _check("duration", duration)
    if not math.isfinite(th):
        raise ValueError(f"angle = {angle!r} is not allowed: it must be finite")
    ramp = Profile(
        (Piece(0.0, T, (th / 2,)), Piece(0.0, T, (-th / 2 + 0j,), 1j * math.pi / T)), "versine"
    )
    return Profile((*ramp.pieces, Piece(T, math.inf, (th,))), f"versine angle {th:g} rad, {T:g} s")


def rest_to_rest(
    kind: str, angle: float, duration: float, inertia: float, ramp: float | None = None
) -> Profile:
    """A profile that turns a rigid body of inertia J by ``angle`` in ``duration`` and stops.

    Parameters
    ----------
    kind
        ``"bang-bang"`` (U = 4Jθ/T²), ``"versine"`` (A = Jθπ²/(2T²)) or ``"smooth"``
        (smoothed bang-bang with ``ramp``, default T/10; U from ∫∫u = Jθ).
    angle
        θ_f (rad).
    duration
        T (s).
    inertia
        J (mass·length²), e.g. :attr:`HubBeam.total_inertia`.
    ramp
        τ (s) of the smooth profile.
    """
    th, T, J = float(angle), _check("duration", duration), _check("inertia", inertia)
    if not math.isfinite(th):
        raise ValueError(f"angle = {angle!r} is not allowed: it must be finite")
    if kind == "bang-bang":
        return BangBang(4.0 * J * th / T**2, T)
    if kind == "versine":
        return Versine(J * th * math.pi**2 / (2.0 * T**2), T)
    if kind == "smooth":
        tau = T / 10 if ramp is None else _check("ramp", ramp)
        # θ(T) = (1/J)∫₀ᵀ(T − t)u dt for the unit profile, then scale
        unit = SmoothBangBang(1.0, T, tau)
        theta1 = sum(float(np.real(_double_integral(p, T))) for p in unit.pieces) / J
        return SmoothBangBang(th / theta1, T, tau)
    raise ValueError(f"profile = {kind!r} is not one of bang-bang, versine, smooth")


def _double_integral(p: Piece, T: float) -> complex:
    """``∫ (T − t) u(t) dt`` over the piece: the rigid angle it adds by time T (times J)."""
    L = p.end - p.start
    tot = 0j
    for c, a in ((p.coef, p.alpha), (tuple(np.conj(p.coef)), np.conj(p.alpha))):
        for k, ck in enumerate(c):
            if ck:
                i0 = moment_integral(k, np.array([a]), L)[0]
                i1 = moment_integral(k + 1, np.array([a]), L)[0]
                tot += 0.5 * ck * ((T - p.start) * i0 - i1)
    return tot
