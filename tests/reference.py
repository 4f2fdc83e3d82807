"""Independent high-precision references, written apart from the code under test.

The BVP is solved in *dimensional* form with the raw Krylov functions
S, T, U, V = (cosh ± cos)/2, (sinh ± sin)/2 of kx, at a working precision raised with |kL| so
that their catastrophic cancellation is harmless. Nothing here imports flexhub's numerics.
"""

from __future__ import annotations

import mpmath as mp

from flexhub import HubBeam


def _prec(kl: mp.mpc) -> int:
    return int(50 + 2 * (abs(mp.re(kl)) + abs(mp.im(kl))) / mp.log(10)) + 10


def krylov_mp(z):
    """The raw Krylov functions S, T, U, V = (cosh z ± cos z)/2, (sinh z ± sin z)/2."""
    ch, sh, c, s = mp.cosh(z), mp.sinh(z), mp.cos(z), mp.sin(z)
    return (ch + c) / 2, (sh + s) / 2, (ch - c) / 2, (sh - s) / 2


def solve_bvp_mp(system: HubBeam, s: complex, digits: int = 50) -> dict:
    """Coefficients (A, B, C, D) of w = A S + B T + C U + D V, and θ, for u = 1."""
    with mp.workdps(60):
        EI = mp.mpf(system.youngs_modulus) * mp.mpf(system.area_moment)
        rho = mp.mpf(system.linear_density)
        k0 = mp.root(-rho * mp.mpc(s) ** 2 / EI, 4)
        dps = max(digits, _prec(k0 * system.length))
    with mp.workdps(dps):
        EI = mp.mpf(system.youngs_modulus) * mp.mpf(system.area_moment)
        rho = mp.mpf(system.linear_density)
        L = mp.mpf(system.length)
        r = mp.mpf(system.hub_radius)
        m = mp.mpf(system.tip_mass)
        It = mp.mpf(system.tip_inertia)
        Ih = mp.mpf(system.hub_inertia)
        s = mp.mpc(s)
        k = mp.root(-rho * s**2 / EI, 4)
        z = k * L
        S, T, U, V = krylov_mp(z)
        # w, w', w'', w''' at L as rows over (A, B, C, D)
        w = [S, T, U, V]
        w1 = [k * V, k * S, k * T, k * U]
        w2 = [k**2 * U, k**2 * V, k**2 * S, k**2 * T]
        w3 = [k**3 * T, k**3 * U, k**3 * V, k**3 * S]
        M = mp.matrix(5, 5)
        rhs = mp.matrix(5, 1)
        # w(0) = r θ ; w'(0) = θ
        M[0, 0] = 1
        M[0, 4] = -r
        M[1, 1] = k
        M[1, 4] = -1
        for j in range(4):
            M[2, j] = EI * w3[j] - m * s**2 * w[j]
            M[3, j] = EI * w2[j] + It * s**2 * w1[j]
        # I_hub s² θ + EI (r w'''(0) − w''(0)) = 1
        M[4, 2] = -EI * k**2
        M[4, 3] = EI * r * k**3
        M[4, 4] = Ih * s**2
        rhs[4] = 1
        sol = mp.lu_solve(M, rhs)
        return {"k": k, "coef": [sol[i] for i in range(4)], "theta": sol[4], "dps": dps}


def reference(system: HubBeam, s: complex, xs: list[float] = ()) -> dict:
    """θ/u and, at each x, ȳ/u, ȳ'/u and M/u (M = EI w''), as Python complex numbers."""
    sol = solve_bvp_mp(system, s)
    with mp.workdps(sol["dps"]):
        k = sol["k"]
        A, B, C, D = sol["coef"]
        th = sol["theta"]
        EI = mp.mpf(system.youngs_modulus) * mp.mpf(system.area_moment)
        out: dict = {"theta": complex(th), "deflection": [], "slope": [], "moment": []}
        for x in xs:
            z = k * mp.mpf(x)
            S, T, U, V = krylov_mp(z)
            w = A * S + B * T + C * U + D * V
            w1 = k * (A * V + B * S + C * T + D * U)
            w2 = k**2 * (A * U + B * V + C * S + D * T)
            out["deflection"].append(complex(w - (mp.mpf(system.hub_radius) + mp.mpf(x)) * th))
            out["slope"].append(complex(w1 - th))
            out["moment"].append(complex(EI * w2))
        return out


def char_clamped_mp(system: HubBeam, lam: mp.mpf) -> mp.mpf:
    """Clamped-hub frequency equation in λ = kL (cantilever with tip mass and inertia)."""
    L = mp.mpf(system.length)
    rl = mp.mpf(system.linear_density) * L
    a = mp.mpf(system.tip_mass) / rl * lam
    b = mp.mpf(system.tip_inertia) / (rl * L**2) * lam**3
    ch, sh, c, s = mp.cosh(lam), mp.sinh(lam), mp.cos(lam), mp.sin(lam)
    return 1 + ch * c - a * (ch * s - c * sh) - b * (ch * s + c * sh) + a * b * (1 - ch * c)


def char_free_mp(system: HubBeam, lam: mp.mpf) -> mp.mpf:
    """Free-hub frequency equation: the hub torque needed for unit hub rotation, times Δ_c.

    Built from the 2×2 tip system of the raw Krylov functions (Cramer), not from any
    simplified product form.
    """
    L = mp.mpf(system.length)
    rl = mp.mpf(system.linear_density) * L
    a = mp.mpf(system.tip_mass) / rl * lam
    b = mp.mpf(system.tip_inertia) / (rl * L**2) * lam**3
    rh = mp.mpf(system.hub_radius) / L
    H = mp.mpf(system.hub_inertia) / (rl * L**2)
    ch, sh, c, s = mp.cosh(lam), mp.sinh(lam), mp.cos(lam), mp.sin(lam)
    S, T, U, V = (ch + c) / 2, (sh + s) / 2, (ch - c) / 2, (sh - s) / 2
    A, B = rh, 1 / lam
    m11, m12, m21, m22 = V + a * U, S + a * V, S - b * T, T - b * U
    r1 = -(A * (T + a * S) + B * (U + a * T))
    r2 = -(A * (U - b * V) + B * (V - b * S))
    det = m11 * m22 - m12 * m21
    Cc = (r1 * m22 - m12 * r2) / det
    Dd = (m11 * r2 - r1 * m21) / det
    torque = -H * lam**4 + lam**2 * (rh * lam * Dd - Cc)
    return torque * det


def roots_mp(system: HubBeam, guesses, hub: str, digits: int = 40) -> list[float]:
    """Refine each guess (λ) to a root of the characteristic equation at high precision."""
    f = char_free_mp if hub == "free" else char_clamped_mp
    out = []
    for g in guesses:
        with mp.workdps(int(digits + 2 * g / 2.3) + 10):
            g0 = mp.mpf(g)
            scale = mp.cosh(g0) * (1 + g0**8)  # the equations grow like λ⁸ cosh λ
            root = mp.findroot(
                lambda lam, scale=scale: f(system, lam) / scale, g0, tol=mp.mpf(10) ** (-2 * digits)
            )
            out.append(float(root))
    return out


SYSTEMS = {
    "paper": HubBeam.paper(),
    "no_tip": HubBeam.paper().replace(tip_mass=0.0, tip_inertia=0.0),
    "zero_radius": HubBeam.paper().replace(hub_radius=0.0),
    "heavy_tip": HubBeam.paper().replace(tip_mass=100 * HubBeam.paper().beam_mass),
    "soft_hub": HubBeam.paper().replace(hub_inertia=1e-3 * HubBeam.paper().beam_inertia),
    "stiff_hub": HubBeam.paper().replace(hub_inertia=1e7 * HubBeam.paper().beam_inertia),
    "si_steel": HubBeam(
        hub_inertia=5.0,
        hub_radius=0.3,
        length=2.0,
        linear_density=2.7,
        youngs_modulus=70e9,
        area_moment=8.3e-10,
        tip_mass=0.5,
        tip_inertia=2e-3,
        name="SI aluminium strip",
        units="SI",
    ),
}


def closed_loop_det_mp(
    system: HubBeam, s, den, nums, channels, dps: int | None = None, ref=None, out=None
):
    """det of the 5×5 boundary-value problem with the feedback law in the hub row.

    With ``ref`` (the reference numerator's coefficients) it returns ``(det, num)`` instead,
    ``num`` the Cramer numerator of θ for the right-hand side ``ref(s)·r`` in the hub row,
    so that the closed-loop θ/r is ``num/det``; with ``out = x`` as well, the numerator of
    the deflection ȳ(x) = w(x) − (r + x)θ instead, Σ_j c_j det(M with column j the rhs).

    The hub row is den(s)·[I_hub s² θ + EI (r w'''(0) − w''(0))] + Σ num_i(s) y_i, with each
    channel y_i = (kind, x, rate) one of θ, ȳ(x), ȳ'(x), EI w''(x), times s for a rate. The
    beam is w = A φ₀ + B φ₁ + C φ₂ + D φ₃ with φ_j entire in q = −ρs²/EI, so the determinant
    is an entire function of s whose zeros are the closed-loop poles. Nothing here imports
    flexhub's numerics.
    """
    s = mp.mpc(s)
    with mp.workdps(30):
        q0 = (
            -mp.mpf(system.linear_density)
            * s**2
            / (mp.mpf(system.youngs_modulus) * mp.mpf(system.area_moment))
        )
        lam = abs(mp.root(q0, 4)) * system.length
    work = dps or int(40 + 2.2 * float(lam) / 2.302585) + 10
    with mp.workdps(work):
        s = mp.mpc(s)
        EI = mp.mpf(system.youngs_modulus) * mp.mpf(system.area_moment)
        rho = mp.mpf(system.linear_density)
        L, r = mp.mpf(system.length), mp.mpf(system.hub_radius)
        m, It, Ih = (mp.mpf(v) for v in (system.tip_mass, system.tip_inertia, system.hub_inertia))
        q = -rho * s**2 / EI
        k = mp.root(q, 4)

        def phis(x):
            z = k * mp.mpf(x)
            S, T, U, V = krylov_mp(z)
            p0, p1, p2, p3 = S, T / k, U / k**2, V / k**3
            # rows over (A, B, C, D): w, w', w'', w'''
            return (
                [p0, p1, p2, p3],
                [q * p3, p0, p1, p2],
                [q * p2, q * p3, p0, p1],
                [q * p1, q * p2, q * p3, p0],
            )

        w, w1, w2, w3 = phis(L)
        M = mp.matrix(5, 5)
        M[0, 0], M[0, 4] = 1, -r
        M[1, 1], M[1, 4] = 1, -1
        for j in range(4):
            M[2, j] = EI * w3[j] - m * s**2 * w[j]
            M[3, j] = EI * w2[j] + It * s**2 * w1[j]

        def poly(c):
            out = mp.mpc(0)
            for a in c:
                out = out * s + a
            return out

        d = poly(den)
        M[4, 2] = -d * EI
        M[4, 3] = d * EI * r
        M[4, 4] = d * Ih * s**2
        for c, (kind, x, rate) in zip(nums, channels, strict=True):
            g = poly(c) * (s if rate else 1)
            if kind == "hub_angle":
                M[4, 4] += g
                continue
            vx, v1, v2, _ = phis(x)
            row = {"deflection": vx, "slope": v1, "bending_moment": [EI * a for a in v2]}[kind]
            for j in range(4):
                M[4, j] += g * row[j]
            if kind == "deflection":
                M[4, 4] += -g * (r + mp.mpf(x))
            elif kind == "slope":
                M[4, 4] += -g
        det = mp.det(M)
        if ref is None:
            return det

        def cramer(col):
            Mt = M.copy()
            for i in range(5):
                Mt[i, col] = 0
            Mt[4, col] = poly(ref)
            return mp.det(Mt)

        if out is None:
            return det, cramer(4)
        vx = phis(out)[0]
        row = [*vx, -(r + mp.mpf(out))]
        return det, sum(row[j] * cramer(j) for j in range(5))


def closed_loop_pole_mp(system: HubBeam, guess: complex, den, nums, channels) -> complex:
    """A zero of :func:`closed_loop_det_mp` near ``guess``, by mpmath's secant method."""
    with mp.workdps(40):
        scale = abs(closed_loop_det_mp(system, guess * (1 + 1e-3), den, nums, channels))
        f = lambda z: closed_loop_det_mp(system, z, den, nums, channels) / scale  # noqa: E731
        root = mp.findroot(f, mp.mpc(guess), solver="secant", tol=mp.mpf(10) ** -50, verify=False)
        return complex(root)


def residue_mp(system: HubBeam, omega: float, x: float | None = None) -> float:
    """``r`` with ``G(s) ≈ r/(s² + ω²)`` near the undamped pole s = jω, in mpmath.

    G is θ/u (``x`` None) or ȳ(x)/u. The pole is refined on the free-hub characteristic
    function, then ``Res_θ = 1/(d(1/θ)/ds)`` by mpmath's differentiation of the BVP solution,
    and for ȳ(x) times the mode-shape ratio ȳ(x)/θ, analytic at the pole.
    """
    with mp.workdps(40):
        lam = roots_mp(system, [float(mp.sqrt(omega / system.frequency_scale))], "free")[0]
        lam = mp.mpf(lam)
        # refine again in mpmath at 40 digits (roots_mp returns a float)
        wr = mp.sqrt(mp.mpf(system.youngs_modulus) * mp.mpf(system.area_moment)) / (
            mp.sqrt(mp.mpf(system.linear_density)) * mp.mpf(system.length) ** 2
        )
        scale = mp.cosh(lam) * (1 + lam**8)
        lam = mp.findroot(lambda t: char_free_mp(system, t) / scale, lam)
        p = 1j * wr * lam**2

        def inv_theta(s):
            return 1 / solve_bvp_mp(system, s, digits=40)["theta"]

        res = 1 / mp.diff(inv_theta, p)
        r = 2 * p * res  # (s² + ω²) ≈ 2p (s − p)
        if x is not None:
            q = p * (1 + mp.mpf(10) ** -25)
            sol = solve_bvp_mp(system, q, digits=40)
            k = sol["k"]
            A, B, C, D = sol["coef"]
            z = k * mp.mpf(x)
            S, T, U, V = krylov_mp(z)
            w = A * S + B * T + C * U + D * V
            ratio = (w - (mp.mpf(system.hub_radius) + mp.mpf(x)) * sol["theta"]) / sol["theta"]
            r = r * ratio
        return float(mp.re(r)), float(wr * lam**2)


def damped_bvp_mp(system: HubBeam, s: complex, xs=(), digits: int = 40, solve: bool = True):
    """θ/u and ȳ(x)/u of the *damped* system, solved in the relative deflection ȳ directly.

    ``EI(1+τs) ȳ'''' + (ρs² + cs) ȳ = −ρs²(r + x)θ`` (dimensional x), so
    ``ȳ = Σ C_k e^{β_k x} + κ_p (r + x) θ`` with ``EI(1+τs) β⁴ = −(ρs² + cs)`` and
    ``κ_p = −ρs²/(ρs² + cs)``; root ``ȳ(0) = ȳ'(0) = 0``; tip
    ``EI* ȳ'''(L) = m s² (ȳ(L) + (r+L)θ)``, ``EI* ȳ''(L) = −I_tip s² (ȳ'(L) + θ)``; hub
    ``(I_hub s² + c_h s) θ + EI*(r ȳ'''(0) − ȳ''(0)) − c s ∫(r + x) ȳ dx = u`` — the last
    term the reaction on the hub of the viscous load (the damper acts between beam and hub,
    as in a Rayleigh dissipation ½∫c ȳ̇²), integrated here by mp.quad — per appendage, with n
    identical appendages each adding its root loads to the hub. Returns (θ/u, [ȳ(x)/u ...])
    and the 5×5 determinant (a function of s whose zeros are the poles, up to a nonzero
    factor).
    """
    with mp.workdps(digits):
        s = mp.mpc(s)
        EI = mp.mpf(system.youngs_modulus) * mp.mpf(system.area_moment)
        EIs = EI * (1 + mp.mpf(system.kelvin_voigt) * s)
        rho, c = mp.mpf(system.linear_density), mp.mpf(system.beam_viscous)
        r, L = mp.mpf(system.hub_radius), mp.mpf(system.length)
        m, J = mp.mpf(system.tip_mass), mp.mpf(system.tip_inertia)
        Ih, ch = mp.mpf(system.hub_inertia), mp.mpf(system.hub_viscous)
        N = system.appendages
        q = rho * s**2 + c * s
        b0 = mp.root(-q / EIs, 4)
        betas = [b0 * mp.expjpi(mp.mpf(k) / 2) for k in range(4)]
        kp = -rho * s**2 / q

        def col(beta, d, x):  # d-th derivative of e^{beta x}
            return beta**d * mp.exp(beta * x)

        A = mp.matrix(5, 5)
        for k, bk in enumerate(betas):
            A[0, k] = col(bk, 0, 0)
            A[1, k] = col(bk, 1, 0)
            A[2, k] = EIs * col(bk, 3, L) - m * s**2 * col(bk, 0, L)
            A[3, k] = EIs * col(bk, 2, L) + J * s**2 * col(bk, 1, L)
            reaction = mp.quad(lambda x, bk=bk: (r + x) * mp.exp(bk * x), [0, L])
            A[4, k] = N * (EIs * (r * col(bk, 3, 0) - col(bk, 2, 0)) - c * s * reaction)
        # the particular part kp (r + x) θ: value, slope 1·kp, no 2nd/3rd derivative
        A[0, 4] = kp * r
        A[1, 4] = kp
        A[2, 4] = -m * s**2 * (kp * (r + L) + (r + L))
        A[3, 4] = J * s**2 * (kp + 1)
        inertia = mp.quad(lambda x: (r + x) ** 2, [0, L])
        A[4, 4] = Ih * s**2 + ch * s - N * c * s * kp * inertia
        if not xs and solve is False:
            try:
                return None, [], mp.det(A)
            except ZeroDivisionError:  # mpmath's LU refuses an exactly singular matrix
                return None, [], mp.mpf(0)
        b = mp.matrix([0, 0, 0, 0, 1])
        sol = mp.lu_solve(A, b)
        theta = sol[4]
        ys = []
        for x in xs:
            x = mp.mpf(x)
            ys.append(
                sum(sol[k] * col(bk, 0, x) for k, bk in enumerate(betas)) + kp * (r + x) * theta
            )
        return complex(theta), [complex(y) for y in ys], mp.det(A)
