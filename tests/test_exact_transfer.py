"""ExactModel transfer functions against independent references.

References: an mpmath solution of the BVP at ≥50 digits in raw cosh/cos form (tests/reference.py),
and shooting with scipy's solve_ivp on the ODE.
"""

import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

import strategies
from flexhub import ExactModel, HubBeam
from flexhub.exact import transfer
from reference import SYSTEMS, reference


def _grid(system):
    ws = np.logspace(-3, 7, 31)
    wr = system.frequency_scale
    pts = [1j * w for w in ws]
    # complex s in both half-planes and real s > 0, with |λ| from 0.05 to 300
    for lam in (0.05, 0.8, 1.4, 1.6, 3.0, 12.0, 300.0):
        for ang in (0.1, 0.7, 1.3, 2.2, 3.0, -0.4, -2.0, 0.0):
            pts.append(wr * lam**2 * np.exp(1j * ang))
    return pts


@pytest.fixture(scope="module", params=sorted(SYSTEMS))
def case(request):
    system = SYSTEMS[request.param]
    model = ExactModel(system)
    xs = [0.0, 0.37 * system.length, 0.8 * system.length, system.length]
    pts = _grid(system)
    refs = [reference(system, s, xs) for s in pts]
    # keep away from poles and zeros (within 1e-6 relative)
    keep = [i for i, s in enumerate(pts) if _far(model, s)]
    return system, model, xs, [pts[i] for i in keep], [refs[i] for i in keep]


def _far(model, s):
    w = abs(s)
    for hub in ("free", "clamped"):
        wn = model.natural_frequencies(40, hub=hub) if hasattr(model, "mode_count") else []
        if np.any(np.abs(np.asarray(wn) - w) < 1e-6 * w):
            return False
    return True


def test_hub_angle_matches_mpmath(case):
    _, model, _, pts, refs = case
    want = np.array([r["theta"] for r in refs])
    # all the points at once (mixed regimes: the general path) and each alone (off the axes
    # a single point is one regime: the fast path)
    for got in (model.hub_angle(np.array(pts)), np.array([model.hub_angle(p) for p in pts])):
        np.testing.assert_array_less(np.abs(got - want) / np.abs(want), 1e-10)


def test_one_regime_off_the_axes_takes_the_fast_path(monkeypatch):
    # long sorted sweeps off the axis, all in the series range or all in the product forms:
    # against mpmath at sampled points, conjugate symmetric to the last bit, and without the
    # general path (made to fail here); a point on an axis among them sends its chunk there
    system = HubBeam.paper()
    m = ExactModel(system)
    wr = system.frequency_scale
    general = transfer.ExactModel._hub_angle_general
    monkeypatch.setattr(transfer.ExactModel, "_hub_angle_general", None)
    for lo, hi in ((1e-3, 1.45), (1.55, 300.0)):
        lam = np.geomspace(lo, hi, 20000)
        s = wr * lam**2 * np.exp(1j * np.linspace(0.2, 3.0, lam.size))
        g = m.hub_angle(s)
        np.testing.assert_array_equal(m.hub_angle(s.conj()), g.conj())
        pick = np.linspace(0, s.size - 1, 7).astype(int)
        want = np.array([reference(system, complex(s[k]))["theta"] for k in pick])
        np.testing.assert_array_less(np.abs(g[pick] - want) / np.abs(want), 1e-10)
    s[5] = 1j * abs(s[5])
    with pytest.raises(TypeError):  # the general path, which is None here
        m.hub_angle(s)
    monkeypatch.setattr(transfer.ExactModel, "_hub_angle_general", general)
    g = m.hub_angle(s)
    assert g[5].imag == 0 and g[5] == m.hub_angle(s[5])
    np.testing.assert_allclose(g[5], reference(system, complex(s[5]))["theta"], rtol=1e-10)


@pytest.mark.parametrize("key", ["deflection", "slope", "moment"])
def test_fields_match_mpmath(case, key):
    _, model, xs, pts, refs = case
    func = {"deflection": model.deflection, "slope": model.slope, "moment": model.bending_moment}[
        key
    ]
    got = func(np.array(pts)[:, None], np.array(xs)[None, :])
    want = np.array([r[key] for r in refs])
    scale = np.abs(want).max(axis=1, keepdims=True)
    np.testing.assert_array_less(np.abs(got - want) / scale, 1e-10)


def test_hub_angle_on_the_axis_matches_mpmath(case):
    # s = jω only: the real route (product forms above λ = 1.5, the tip_series polynomials
    # below), from ω = 1e-3 to 1e7 rad/s
    _, model, _, pts, refs = case
    on = [i for i, s in enumerate(pts) if s.real == 0]
    got = model.hub_angle(np.array([pts[i] for i in on]))
    want = np.array([refs[i]["theta"] for i in on])
    assert np.all(got.imag == 0)
    np.testing.assert_array_less(np.abs(got - want) / np.abs(want), 1e-10)


@pytest.mark.parametrize("name", sorted(SYSTEMS))
def test_tip_series_polynomials_give_the_mpmath_hub_angle(name):
    # θ̄/ū = (L/EI) det/(μ Den′) from the Taylor coefficients alone, against the mpmath BVP,
    # over the series range |λ| ≤ 1.5 (its edge included, where the terms the table drops
    # weigh most): on s = jω, on the real axis and off both. The table keeps 7-8 of its 10
    # terms; to rounding (up to 8e-16 seen), where two terms fewer would cost up to 5e-12
    from flexhub.exact import functions

    system = SYSTEMS[name]
    c = functions.tip_series(system.dimensionless)
    assert c.shape[0] == 2 and 2 <= c.shape[1] <= 10
    wr, scale = system.frequency_scale, system.length / system.bending_stiffness
    for lam in (0.3, 0.9, 1.1, 1.45, 1.5):
        for ang in (np.pi / 2, 0.0, 0.7, 2.2):
            s = wr * lam**2 * np.exp(1j * ang)
            mu = np.array([-((s / wr) ** 2)])
            det, den = functions.real_matmul(c, functions.powers(mu, c.shape[1]))
            got = scale * det[0] / (mu[0] * den[0])
            want = reference(system, s)["theta"]
            assert abs(got - want) <= 4e-15 * abs(want), (name, lam, ang)


@pytest.mark.parametrize("key", ["deflection", "slope", "moment"])
def test_fields_on_the_axis_match_mpmath(case, key):
    # s = jω only: the real-arithmetic route (closed-form coefficients above λ = 1.5, the
    # series in real μ below), on the grid and one position at a time (a single-x FRF)
    _, model, xs, pts, refs = case
    on = [i for i, s in enumerate(pts) if s.real == 0]
    assert len(on) > 20
    func = {"deflection": model.deflection, "slope": model.slope, "moment": model.bending_moment}[
        key
    ]
    s = np.array([pts[i] for i in on])
    want = np.array([refs[i][key] for i in on])
    scale = np.abs(want).max(axis=1, keepdims=True)
    got = func(s[:, None], np.array(xs)[None, :])
    np.testing.assert_array_less(np.abs(got - want) / scale, 1e-10)
    # sorted by |s| and repeated past two chunks of points: each regime is then one run of
    # frequencies (taken as one slice of the points), both orders
    order = np.argsort(np.abs(s))
    k = 2 * transfer._CHUNK // (s.size * len(xs)) + 1
    for o in (order, order[::-1]):
        got = func(np.repeat(s[o], k)[:, None], np.array(xs)[None, :])
        err = np.abs(got - np.repeat(want[o], k, axis=0)) / np.repeat(scale[o], k, axis=0)
        np.testing.assert_array_less(err, 1e-10)
    for k, x in enumerate(xs):
        np.testing.assert_array_less(np.abs(func(s, x) - want[:, k]) / scale[:, 0], 1e-10)


def test_fields_at_a_clamped_hub_frequency_are_finite_and_exact():
    # there θ/u = 0 and the 2×2 tip system of the closed form is singular: nothing special
    system = HubBeam.paper()
    model = ExactModel(system)
    xs = [0.5 * system.length, system.length]
    for w in model.natural_frequencies(3, hub="clamped"):
        ref = reference(system, 1j * w, xs)
        got = model.deflection(1j * w, np.array(xs))
        assert np.isfinite(got).all()
        want = np.array(ref["deflection"])
        np.testing.assert_array_less(np.abs(got - want) / np.abs(want).max(), 1e-10)


def _shoot(system, s):
    """θ/u and ȳ(L)/u by shooting on EI w'''' + ρ s² w = 0 with solve_ivp (DOP853)."""
    EI, rho, L, r = (
        system.bending_stiffness,
        system.linear_density,
        system.length,
        system.hub_radius,
    )
    m, It, Ih = system.tip_mass, system.tip_inertia, system.hub_inertia

    def rhs(x, y):
        return [y[1], y[2], y[3], -rho * s**2 / EI * y[0]]

    ends = []
    for y0 in ([r, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]):
        sol = solve_ivp(
            rhs, (0, L), np.array(y0, dtype=complex), method="DOP853", rtol=1e-13, atol=1e-14
        )
        ends.append(sol.y[:, -1])
    # unknowns θ, w''(0)=C, w'''(0)=D ; tip shear, tip moment, hub equation
    M = np.zeros((3, 3), dtype=complex)
    for j, e in enumerate(ends):
        M[0, j] = EI * e[3] - m * s**2 * e[0]
        M[1, j] = EI * e[2] + It * s**2 * e[1]
    M[2] = [Ih * s**2, -EI, EI * r]
    th, C, D = np.linalg.solve(M, [0, 0, 1])
    wL = th * ends[0][0] + C * ends[1][0] + D * ends[2][0]
    return th, wL - (r + L) * th


@pytest.mark.parametrize("name", ["paper", "heavy_tip", "zero_radius"])
@pytest.mark.parametrize("s", [2j, 9j, 40j, 3 + 4j, -1 + 20j, 6.0])
def test_against_numerical_integration(name, s):
    system = SYSTEMS[name]
    model = ExactModel(system)
    th, yL = _shoot(system, s)
    assert abs(model.hub_angle(s) - th) <= 1e-7 * abs(th)
    assert abs(model.deflection(s, system.length) - yL) <= 1e-7 * abs(yL)


def test_rigid_and_high_frequency_limits():
    p = HubBeam.paper()
    m = ExactModel(p)
    w = np.array([1e-6, 1e-5, 1e-4])
    g = m.hub_angle(1j * w)
    np.testing.assert_allclose(g, 1 / (p.total_inertia * (1j * w) ** 2), rtol=1e-9)
    s = 1j * np.array([1e9, 1e12, 1e20, 1e80, 1e200])
    np.testing.assert_allclose(m.hub_angle(s), (1 / s) ** 2 / p.hub_inertia, rtol=1e-4)


def test_beyond_lambda_1e30_only_the_hub_moves_on_and_off_the_axes():
    # |s| above 1e60 ω_ref: θ = 1/(I_hub s²), ȳ = −(r + x)θ, ȳ' = −θ, M = 0, complex off the
    # axes. Before, off the axes the imaginary part was dropped (θ/u was 0), and a block of
    # such frequencies alone got the static deflection (the series at μ = 0)
    p = HubBeam.paper()
    m = ExactModel(p)
    x = np.array([0.0, 2.0, p.length])
    for s in (
        np.array([1e61j, 1e70 * (1 + 1j), -3e80 + 1e79j, 1e100]),
        np.array([1e70 - 2e70j, 10j]),
    ):
        big = np.abs(s) > 1e30
        theta = np.where(big, 1.0 / (p.hub_inertia * s * s + 0j), m.hub_angle(s))
        np.testing.assert_allclose(m.hub_angle(s)[big], theta[big], rtol=1e-12)
        got = m.deflection(s[:, None], x[None, :])[big]
        want = (-(p.hub_radius + x[None, :]) * theta[:, None])[big]
        want[:, 0] = 0.0  # clamped at the root
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=0)
        np.testing.assert_allclose(m.slope(s, 2.0)[big], -theta[big], rtol=1e-12)
        assert np.all(m.bending_moment(s, 2.0)[big] == 0)


def test_infinity_at_zero_and_no_nan_anywhere():
    m = ExactModel()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        g0 = m.hub_angle(0.0)
        assert np.isinf(g0.real) and not np.isnan(g0.imag)
        rng = np.random.default_rng(1)
        mag = 10.0 ** rng.uniform(-8, 250, 4000)
        s = mag * np.exp(1j * rng.uniform(-np.pi, np.pi, mag.size))
        s = np.concatenate([s, [0.0, 1e-300, 1e300, 1e300j, -1e300 + 1e300j]])
        for f in (m.hub_angle(s), m.deflection(s[:, None], [0.0, 1.0, 4.0])):
            assert not np.isnan(f).any()
        d0 = m.deflection(0.0, [1.0, 4.0])  # finite static limit at s = 0
        assert np.all(np.isfinite(d0))


def test_deflection_at_zero_is_the_small_s_limit():
    m = ExactModel()
    d0 = m.deflection(0.0, [1.0, 4.0])
    d = m.deflection(1e-4j, [1.0, 4.0])
    np.testing.assert_allclose(d0, d, rtol=1e-8)


def test_broadcasting_shapes():
    m = ExactModel()
    s = 1j * np.linspace(1, 100, 7)
    x = np.linspace(0, 4, 5)
    assert m.deflection(s[:, None], x[None, :]).shape == (7, 5)
    assert m.slope(s, 2.0).shape == (7,)
    assert m.hub_angle(s.reshape(7, 1)).shape == (7, 1)
    with pytest.raises(ValueError, match=r"x must lie in \[0, 4\]"):
        m.deflection(1j, 4.5)


systems = strategies.systems()
freqs = st.complex_numbers(
    min_magnitude=1e-2, max_magnitude=1e5, allow_nan=False, allow_infinity=False
)


def test_conjugate_symmetry_bit_for_bit_on_arrays():
    # s and conj(s) at different places of one array (the series and the product forms,
    # summed as matrix products over many points): conjugate values, to the last bit
    rng = np.random.default_rng(3)
    s = np.geomspace(1e-2, 1e4, 3000) * np.exp(1j * rng.uniform(0.0, np.pi, 3000))
    m = ExactModel(HubBeam.paper())
    g = m.hub_angle(np.concatenate([s, np.conj(s[::-1])]))
    np.testing.assert_array_equal(g[:3000], np.conj(g[3000:][::-1]))


@settings(max_examples=60, deadline=None)
@given(systems, freqs)
def test_property_conjugate_symmetry(system, s):
    m = ExactModel(system)
    assert m.hub_angle(np.conj(s)) == np.conj(m.hub_angle(s))
    a = m.deflection(np.conj(s), system.length)
    b = np.conj(m.deflection(s, system.length))
    assert abs(a - b) <= 1e-12 * max(abs(a), 1e-300)


@settings(max_examples=60, deadline=None)
@given(systems)
def test_property_limits(system):
    m = ExactModel(system)
    w0 = 1e-5 * system.frequency_scale
    assert abs(m.hub_angle(1j * w0) * system.total_inertia * (1j * w0) ** 2 - 1) < 1e-6
    # At high |s| the beam's share of the hub torque falls off like 1/λ. Off the jω axis the
    # beam's waves decay along it; on the axis every resonance still shows, however high.
    errs = []
    for lam in (1e6, 1e8):
        s = np.exp(1.2j) * lam**2 * system.frequency_scale
        errs.append(abs(m.hub_angle(s) * system.hub_inertia * s**2 - 1))
    assert errs[1] <= 0.02 * errs[0] + 1e-13


@settings(max_examples=60, deadline=None)
@given(systems, freqs)
def test_property_boundary_conditions(system, s):
    m = ExactModel(system)
    L, r = system.length, system.hub_radius
    th = m.hub_angle(s)
    if not np.isfinite(th) or abs(th) == 0:
        return
    # root: ȳ(0) = ȳ'(0) = 0 (w(0) = rθ, w'(0) = θ), up to rounding of order eps·λ
    lam = np.sqrt(abs(s) / system.frequency_scale)
    tol = 1e-13 * (1 + lam)
    assert abs(m.deflection(s, 0.0)) <= tol * abs(th) * (r + L)
    assert abs(m.slope(s, 0.0)) <= tol * abs(th)
    # tip: EI w'''(L) = m s² w(L) and EI w''(L) = −I_tip s² w'(L)
    wL = m.deflection(s, L) + (r + L) * th
    w1 = m.slope(s, L) + th
    shear, moment = m.shear_force(s, L), m.bending_moment(s, L)
    # Scale: the root's shear and moment, which carry the whole load, and the size of each
    # term (w(L) = ȳ(L) + (r+L)θ is rebuilt here from two parts that can nearly cancel).
    root = abs(m.shear_force(s, 0.0)) * L + abs(m.bending_moment(s, 0.0))
    yL, y1 = m.deflection(s, L), m.slope(s, L)
    tm = system.tip_mass * abs(s) ** 2 * (abs(yL) + (r + L) * abs(th)) * L
    ti = system.tip_inertia * abs(s) ** 2 * (abs(y1) + abs(th))
    assert abs(shear - system.tip_mass * s**2 * wL) * L <= 1e-9 * (root + tm + abs(shear) * L)
    assert abs(moment + system.tip_inertia * s**2 * w1) <= 1e-9 * (root + ti + abs(moment))
    # hub: I_hub s² θ + r EI w'''(0) − EI w''(0) = 1
    hub = system.hub_inertia * s**2 * th + r * m.shear_force(s, 0.0) - m.bending_moment(s, 0.0)
    assert abs(hub - 1) < 1e-8


def test_fields_on_an_exact_pole_are_complex_infinity(monkeypatch):
    # An exactly singular 5×5 (s exactly on a pole) yields infinite coefficients; the fields
    # must then be inf + 0j, not NaN, and raise no warning.
    # Both routes: the 5×5 solve off the axis, and the closed form on s = jω, whose
    # hub-torque denominator vanishes there (coefficients inf, or nan where 0·inf).
    from flexhub.exact import bvp, transfer

    m = ExactModel()
    monkeypatch.setattr(bvp, "solve", lambda basis, *a: np.full((basis.lam.size, 5), np.inf + 0j))

    def on_pole(lam, dims):
        inf = np.full(lam.shape, np.inf)
        return inf, np.zeros(lam.shape) * inf, inf, -inf, inf, (inf, inf, inf)

    monkeypatch.setattr(transfer, "_axis_coefficients", on_pole)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for s in (100j, 1e-300 + 100j):
            for f in (m.deflection(s, [1.0, 4.0]), m.slope(s, 2.0), m.bending_moment(s, 1.0)):
                assert np.all(np.isinf(np.real(f))) and not np.isnan(f).any()


def test_canonical_lambda_from_z_with_one_square_root():
    # λ⁴ = μ = −z² in the sector 0 ≤ arg λ ≤ π/4, as canonical_lambda gives it from μ (two
    # square roots); s and conj(s) meet at the same λ bit for bit, signed zeros included
    from flexhub.exact.functions import canonical_lambda, canonical_lambda_of

    rng = np.random.default_rng(7)
    z = (rng.normal(size=20000) + 1j * rng.normal(size=20000)) * 10 ** rng.uniform(-8, 8, 20000)
    edges = [complex(a, b) for a in (0.0, -0.0, 2.5, -2.5) for b in (0.0, -0.0, 1.5, -1.5)]
    z = np.concatenate([z, edges])
    flip = np.signbit((-(z * z)).imag)
    lam = canonical_lambda_of(z)
    ref, ref_flip = canonical_lambda(-(z * z))
    np.testing.assert_array_equal(flip, ref_flip)
    ok = np.abs(z) > 0
    assert np.all(np.abs(lam[ok] - ref[ok]) <= 4 * np.finfo(float).eps * np.abs(ref[ok]))
    ang = np.angle(lam[ok])
    assert np.all((ang >= 0) & (ang <= np.pi / 4 + 1e-15))
    mu = (lam * lam) ** 2  # λ⁴ is μ itself, or its conjugate where flipped
    want = np.where(flip, -(z * z).conj(), -(z * z))
    np.testing.assert_allclose(mu[ok], want[ok], rtol=1e-14)
    # s, conj(s) and −s (the same μ) meet at the same λ, bit for bit
    for other in (z.conj(), -z, -z.conj()):
        np.testing.assert_array_equal(canonical_lambda_of(other), lam)
