"""Feedback on the exact plant: certified closed-loop poles, stability, margins, locus, steps.

References: an mpmath determinant of the boundary-value problem with the feedback law in the
hub row (tests/reference.py, written apart from flexhub's numerics); finite elements as
elements are added; python-control's eigenvalues of a 200-mode reduced closed loop and its
stability margins; the clamped-hub frequencies as kd → ∞; an mpmath residue sum.
"""

import mpmath as mp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import strategies
from flexhub import (
    PD,
    PID,
    CertificationError,
    Controller,
    ExactModel,
    FiniteElementModel,
    HubBeam,
    root_locus,
)
from flexhub.lti import roots
from reference import SYSTEMS, closed_loop_det_mp, closed_loop_pole_mp

SLOW, FAST = (13.048, 18.27), (500.0, 100.0)
PD_CHANNELS = [("hub_angle", None, False), ("hub_angle", None, True)]


@pytest.fixture(scope="module")
def mp_poles():
    """First 20 closed-loop poles from the mpmath determinant, per (system, gains)."""
    out = {}
    for name in ("paper", "heavy_tip", "si_steel"):
        system = SYSTEMS[name]
        for gains in (SLOW, FAST):
            ours = ExactModel(system).closed_loop(PD(*gains)).poles(20)
            ref = [
                closed_loop_pole_mp(system, p, [1], [[gains[0]], [gains[1]]], PD_CHANNELS)
                for p in ours
            ]
            out[name, gains] = (ours, np.array(ref))
    return out


@pytest.mark.parametrize("name", ["paper", "heavy_tip", "si_steel"])
@pytest.mark.parametrize("gains", [SLOW, FAST], ids=["slow", "fast"])
def test_first_20_poles_match_the_mpmath_determinant(mp_poles, name, gains):
    ours, ref = mp_poles[name, gains]
    np.testing.assert_allclose(ours, ref, rtol=1e-10, atol=0)
    # the reference really is a zero of the determinant, and ours is not far from one
    system = SYSTEMS[name]
    with mp.workdps(30):
        near = abs(
            closed_loop_det_mp(
                system, ref[3] * (1 + 1e-6), [1], [[gains[0]], [gains[1]]], PD_CHANNELS
            )
        )
        at = abs(closed_loop_det_mp(system, ref[3], [1], [[gains[0]], [gains[1]]], PD_CHANNELS))
    assert at < 1e-8 * near  # a double-rounded root: |D| ~ eps·|p D′| against 1e-6·|p D′|


def test_zero_gain_gives_the_certified_open_loop_poles():
    m = ExactModel(HubBeam.paper())
    p = m.closed_loop(PD(0.0, 0.0)).poles(12)
    assert np.all(p[:2] == 0)  # the rigid-body double pole
    np.testing.assert_allclose(p[2:].imag, m.natural_frequencies(10), rtol=1e-13)
    np.testing.assert_allclose(p[2:].real, 0.0, atol=1e-12 * m.natural_frequencies(10)[-1])


def test_large_kd_drives_the_poles_to_the_clamped_hub_zeros():
    m = ExactModel(HubBeam.paper())
    wc = m.natural_frequencies(6, hub="clamped")
    gaps = []
    for kd in (1e3, 1e5, 1e7):
        p = m.closed_loop(PD(1.0, kd)).poles(12)
        flex = p[np.abs(p.imag) > 1.0][:6]
        gaps.append(np.max(np.abs(flex - 1j * wc) / wc))
    assert gaps[0] > 50 * gaps[1] > 2500 * gaps[2]  # O(1/kd)
    assert gaps[2] < 1e-5


def test_finite_elements_converge_to_the_exact_poles():
    system = HubBeam.paper()
    want = ExactModel(system).closed_loop(PD(*FAST)).poles(6)
    errs = []
    for e in (6, 12, 24, 48):
        got = FiniteElementModel(system, e).closed_loop(PD(*FAST)).poles(6)
        errs.append(np.max(np.abs(got - want) / np.abs(want)))
    assert np.all(np.diff(errs) < 0) and errs[-1] < 1e-5
    rate = np.polyfit(np.log([6, 12, 24, 48]), np.log(errs), 1)[0]
    assert rate < -3.5  # h⁴ for Hermite cubics


def test_python_control_200_mode_closed_loop_agrees_on_the_first_10():
    control = pytest.importorskip("control")
    system = HubBeam.paper()
    ex = ExactModel(system)
    for gains in (SLOW, FAST):
        plant = ex.to_control(outputs=("hub", "hub_rate"), n_modes=200)
        k = control.ss(
            [], [], [], [[gains[0], gains[1]]], inputs=["hub", "hub_rate"], outputs=["u"]
        )
        cl = control.feedback(plant, k)
        ev = cl.poles()
        ev = ev[ev.imag >= -1e-9]
        ev = ev[np.argsort(np.abs(ev))][:10]
        ours = ex.closed_loop(PD(*gains)).poles(10)
        np.testing.assert_allclose(ours, ev, rtol=1e-7)


systems = strategies.systems()
gains = st.floats(0.01, 1e3)


@settings(max_examples=50, deadline=None)
@given(systems, gains, gains)
def test_property_positive_pd_is_stable(system, kp, kd):
    loop = ExactModel(system).closed_loop(PD(kp, kd))
    p = loop.poles(20)
    # no pole resolvably in the right half-plane; a mode whose damping is below rounding
    # (|Re s| < 64 eps |s|, weakly coupled high modes) has an undecidable sign in double
    # precision, and the passivity argument of stability() covers it
    assert np.all(p.real < 64 * np.finfo(float).eps * np.abs(p))
    resolved = np.abs(p.real) > 64 * np.finfo(float).eps * np.abs(p)
    assert np.all(p.real[resolved] < 0)
    st_ = loop.stability()
    assert st_.stable and st_.rhp_poles == 0 and st_.tail_proven


@settings(max_examples=20, deadline=None)
@given(systems, gains, st.floats(-1e2, -1e-2))
def test_property_negative_kd_reports_the_rhp_poles_it_found(system, kp, kd):
    st_ = ExactModel(system).closed_loop(PD(kp, kd)).stability()
    poles = st_.poles
    weight = np.where(poles.imag > 0, 2, 1)
    tol = 64 * np.finfo(float).eps * np.abs(poles)
    assert st_.rhp_poles == int(np.sum(weight[poles.real > tol])) > 0
    assert not st_.stable and not st_.tail_proven


def _light_hub(hub, length, young, tip=0.0):
    """The light-hub systems hypothesis found (seed-like beam, I_hub from 0.01 to 0.25)."""
    return HubBeam(
        hub_inertia=hub,
        hub_radius=1.5,
        length=length,
        linear_density=9.0,
        youngs_modulus=young,
        area_moment=1e-10,
        tip_mass=tip,
    )


def _assert_pd_pole_is_exact(system, pole, gains):
    """``pole`` is a root of the mpmath closed-loop determinant under PD(*gains), to 1e-10."""
    ref = closed_loop_pole_mp(system, complex(pole), [1], [[gains[0]], [gains[1]]], PD_CHANNELS)
    assert abs(pole - ref) <= 1e-10 * abs(ref)


@pytest.mark.parametrize(
    ("hub", "length", "young", "tip", "gains", "band"),
    [
        (0.25, 3.0, 185896667.0, 0.0, (76.0, -30.0), (7.0, 8.0)),
        (0.01, 2.0, 186683625.0, 2.0, (35.0, -22.0), (5.0, 5.2)),
    ],
)
def test_two_close_real_poles_on_a_light_hub_are_found_and_certified(
    hub, length, young, tip, gains, band
):
    # hypothesis found both: a PD with negative kd on a light hub has two real right-half-plane
    # poles close together (0.5 % and 0.06 % apart) that no guess comes near and that one
    # cell of the real-axis scan holds together (no sign change); the finer scan, and the
    # scan around every real pole found, find both
    system = _light_hub(hub, length, young, tip)
    st_ = ExactModel(system).closed_loop(PD(*gains)).stability()
    real = np.sort(st_.poles[(st_.poles.imag == 0) & (st_.poles.real > 1.0)].real)
    near = real[(real > band[0]) & (real < band[1])]
    assert near.size == 2
    for p in near:
        _assert_pd_pole_is_exact(system, p, gains)


def test_a_pole_the_modal_guesses_miss_is_found_from_the_fe_guesses():
    # hypothesis found it: PD(35, −22) on I_hub = 0.01 has a pair 2e-4 off the real axis
    # near 5.07 rad/s that the loop closed on exact modes does not have; the last retry adds
    # the loop closed on finite elements as guesses, and the certificate then holds
    system = _light_hub(0.01, 4.0, 186683647.0)
    loop = ExactModel(system).closed_loop(PD(35.0, -22.0))
    assert not np.any(np.abs(loop._modal_guesses(60) - 5.07) < 0.5)
    poles = loop.stability().poles
    near = poles[np.abs(poles - 5.07) < 0.01]
    assert near.size == 1 and 0 < near[0].imag < 1e-3
    _assert_pd_pole_is_exact(system, near[0], (35.0, -22.0))


def _right_count(loop, cert):
    """Argument-principle count on {Re s > x0, |s| < R}, x0 half the least positive Re."""
    p, r = cert.poles, cert.radius
    x0 = 0.5 * p.real[p.real > 0].min()

    def d_contour(t):
        # the boundary: the arc from angle −α to α (cos α = x0/r), then the line down
        t = np.asarray(t)
        alpha = np.arccos(x0 / r)
        arc = r * np.exp(1j * alpha * (4 * t - 1))
        h = np.sqrt(r * r - x0 * x0)
        line = x0 + 1j * h * (1 - 4 * (t - 0.5))
        return np.where(t < 0.5, arc, line)

    weight = np.where(p.imag > 0, 2, 1)
    found = int(np.sum(weight[p.real > x0]))
    return roots.count_zeros(loop.log_characteristic, d_contour, n0=1024).zeros, found


@settings(max_examples=15, deadline=None)
@given(systems, gains, st.floats(-1e2, -1e-2))
def test_property_certified_rhp_poles_match_an_independent_contour(system, kp, kd):
    loop = ExactModel(system).closed_loop(PD(kp, kd))
    # only poles whose real part is resolved (> 1e3 eps |s|) can be separated from a line
    poles = loop.poles(40)
    resolved = np.abs(poles.real) > 1e3 * np.finfo(float).eps * np.abs(poles)
    m = min(int(np.argmin(resolved)) if not resolved.all() else poles.size, 10)
    if m < 2:
        return
    cert = loop.certificate(m)
    p = cert.poles  # every pole within the radius: can be a few more than m
    # the line at half the least positive real part must stay well clear of rounding noise
    # in F (near a zero |F| ~ |F'| x0), so only well-separated cases are checked
    if not np.all(np.abs(p.real) > 1e-8 * np.abs(p)) or not np.any(p.real > 0):
        return
    counted, found = _right_count(loop, cert)
    assert counted == found


@pytest.mark.parametrize("name", ["paper", "heavy_tip", "si_steel"])
@pytest.mark.parametrize("kd", [-0.5, -20.0])
def test_negative_kd_rhp_count_matches_an_independent_contour(name, kd):
    loop = ExactModel(SYSTEMS[name]).closed_loop(PD(13.048, kd))
    cert = loop.certificate(10)
    assert np.any(cert.poles.real > 0)
    counted, found = _right_count(loop, cert)
    assert counted == found


def test_certificate_fails_when_a_pole_is_left_out(monkeypatch):
    from flexhub.feedback.closed_loop import ExactClosedLoop

    loop = ExactModel(HubBeam.paper()).closed_loop(PD(*FAST))
    real = ExactClosedLoop._polish

    def lossy(self, guesses):
        r = real(self, guesses)
        return np.delete(r, 3)  # lose one pole, whatever the guesses

    monkeypatch.setattr(ExactClosedLoop, "_polish", lossy)
    with pytest.raises(CertificationError, match="argument principle counts"):
        loop.poles(10)


def test_count_zeros_on_known_functions_and_refuses_a_zero_on_the_contour():
    zeros = np.array([0.5, -0.3 + 0.2j, -0.3 - 0.2j, 2.0, 0.1j])

    def logf(s):
        with np.errstate(divide="ignore"):
            return np.sum(np.log(s[..., None] - zeros), axis=-1)

    assert roots.count_zeros(logf, roots.circle(0, 1.0)).zeros == 4
    assert roots.count_zeros(logf, roots.circle(0, 3.0)).zeros == 5
    assert roots.count_zeros(logf, roots.circle(2.0, 0.1)).zeros == 1
    with pytest.raises(CertificationError):
        roots.count_zeros(logf, roots.circle(0, 0.5), max_points=20_000)


def test_margins_match_python_control_on_a_dense_response():
    control = pytest.importorskip("control")
    loop = ExactModel(HubBeam.paper()).closed_loop(PD(*SLOW))
    mg = loop.margins()
    # a dense FRD of the same exact loop, below the first flexible mode (5.5 rad/s), where
    # python-control's spline through the grid is fine enough
    w = np.geomspace(0.05, 4.0, 20000)
    frd = control.frd(loop.loop_gain(1j * w), w, smooth=True)
    _gm, pm, _sm, _wpc, wgc, _wms = control.stability_margins(frd)
    assert mg.gain_crossover == pytest.approx(wgc, rel=1e-6)
    assert abs(mg.phase_margin - pm) < 1e-6
    # delay margin: PM/ω at the bandwidth crossover
    k = int(np.argmin(np.abs(mg.gain_crossovers - wgc)))
    assert mg.phase_margins[k] == pytest.approx(mg.phase_margin)
    assert np.isinf(mg.gain_margin)  # hub PD on the undamped structure: no finite crossing


def test_margins_crossovers_are_exact_roots():
    loop = ExactModel(HubBeam.paper()).closed_loop(PD(*FAST))
    mg = loop.margins()
    lg = loop.loop_gain(1j * mg.gain_crossovers)
    # |L| turns fast near a resonance: a crossover to ~1e-15 in ω is ~1e-9 in |L|
    np.testing.assert_allclose(np.abs(lg), 1.0, rtol=1e-8)
    # the crossings bracket the first mode: poles of L are indented, not crossed
    assert np.all(np.isfinite(mg.phase_margins))


def test_root_locus_starts_at_the_open_loop_and_heads_for_the_zeros():
    m = ExactModel(HubBeam.paper())
    rl = root_locus(m, PD(*SLOW), np.geomspace(0.01, 300, 30), n=8)
    assert rl.poles.shape == (30, 8)
    ol = rl.open_loop
    assert np.all(ol[:2] == 0)
    np.testing.assert_allclose(ol[2:].imag, m.natural_frequencies(6), rtol=1e-12)
    wc = m.natural_frequencies(3, hub="clamped")
    last = rl.poles[-1]
    for w in wc:
        assert np.min(np.abs(last - 1j * w)) / w < 2e-3
    # every gain's poles are the certified ones
    np.testing.assert_allclose(
        np.sort_complex(rl.poles[10]),
        np.sort_complex(m.closed_loop(PD(*SLOW).scaled(rl.gains[10])).poles(8)),
    )


def test_step_response_matches_an_mpmath_residue_sum():
    system = HubBeam.paper()
    kp, kd = SLOW
    loop = ExactModel(system).closed_loop(PD(kp, kd))
    t = np.array([0.0, 0.5, 2.0, 6.0, 15.0])
    resp = loop.step_response(t, outputs=("hub", "tip"))
    # reference: y(t) = T(0) + Σ w_k Re[c_k e^{p_k t}] with c_k = N(p_k)/(p_k D'(p_k)), D the
    # mpmath determinant with the law in the hub row and N the Cramer numerator of θ for the
    # reference entering as kp·r; poles refined in mpmath; 30 poles (the rest add < 1e-12)
    args = ([1], [[kp], [kd]], PD_CHANNELS)
    ref = np.zeros(t.size)
    tip = np.zeros(t.size)
    with mp.workdps(30):
        for p in loop.poles(30):
            pm = mp.mpc(closed_loop_pole_mp(system, p, *args))
            D = lambda z: closed_loop_det_mp(system, z, *args)  # noqa: E731
            dD = pm * mp.diff(D, pm)
            num = closed_loop_det_mp(system, pm, *args, ref=[kp])[1]
            num_tip = closed_loop_det_mp(system, pm, *args, ref=[kp], out=system.length)[1]
            w = 2 if abs(p.imag) > 0 else 1
            for acc, nn in ((ref, num), (tip, num_tip)):
                acc += np.array([float(mp.re(w * nn / dD * mp.exp(pm * ti))) for ti in t])
    ref += 1.0  # T(0) = 1 for hub PD
    np.testing.assert_allclose(resp["hub"], ref, atol=1e-8)
    # the tip: T_tip(0) = 0 (no static deflection once the slew is over)
    np.testing.assert_allclose(resp["tip"], tip, atol=1e-6 * np.max(np.abs(tip)))
    assert resp["hub"][0] == pytest.approx(0.0, abs=1e-8)  # from rest
    assert resp["hub"].shape == resp["tip"].shape == t.shape
    assert resp.bound["hub"] < 1e-8


def test_step_response_of_finite_elements_converges_to_exact():
    system = HubBeam.paper()
    t = np.linspace(0.0, 8.0, 9)
    ex = ExactModel(system).closed_loop(PD(*FAST)).step_response(t, outputs=("hub", "tip"))
    errs = []
    for e in (4, 8, 16):
        fe = (
            FiniteElementModel(system, e)
            .closed_loop(PD(*FAST))
            .step_response(t, outputs=("hub", "tip"))
        )
        errs.append(np.max(np.abs(fe["tip"] - ex["tip"])) / np.max(np.abs(ex["tip"])))
    assert errs[0] > errs[1] > errs[2] and errs[2] < 1e-4


def test_controllers_state_their_laws_and_realise_them():
    s = np.array([0.3j, 2 + 5j, 40j])
    pid = PID(10.0, 2.0, 5.0, tf=0.05)
    A, B, C, D = pid.realization()
    n = A.shape[0]
    g = np.array([(C @ np.linalg.solve(si * np.eye(n) - A, B) + D)[0] for si in s])
    # input 0 is r, input 1 the sensor: C_r and −C_y
    np.testing.assert_allclose(g[:, 0], (10 + 2 / s), rtol=1e-12)
    np.testing.assert_allclose(-g[:, 1], 10 + 2 / s + 5 * s / (0.05 * s + 1), rtol=1e-12)
    pd = PD(3.0, 4.0)
    np.testing.assert_allclose(pd.feedback(s), [np.full(3, 3.0), np.full(3, 4.0)])
    assert "kd ẏ" in pd.law and "ki ∫" in pid.law


def test_python_control_controllers():
    control = pytest.importorskip("control")
    m = ExactModel(HubBeam.paper())
    lead = control.tf([18.27, 13.048], [1e-6, 1])  # PD with a very fast roll-off
    p_tf = m.closed_loop(lead).poles(3)
    p_pd = m.closed_loop(PD(*SLOW)).poles(3)
    # derivative on the error instead of the rate: same poles (the reference does not enter)
    np.testing.assert_allclose(p_tf[:2], p_pd[:2], rtol=1e-4)
    ss = control.tf2ss(lead)
    np.testing.assert_allclose(m.closed_loop(ss).poles(3), p_tf, rtol=1e-9)
    miso = control.ss([], [], [], [[SLOW[0], SLOW[1]]])
    p_miso = m.closed_loop(miso, sensor=("hub", "hub_rate")).poles(3)
    np.testing.assert_allclose(p_miso, p_pd, rtol=1e-10)


def test_spillover_of_a_reduced_lqg_on_the_exact_plant():
    control = pytest.importorskip("control")
    m = ExactModel(HubBeam.paper())
    red = m.to_control(outputs=("hub",), n_modes=4)
    K, _, _ = control.lqr(red, np.diag([100.0] + [1.0] * 9), [[1.0]])
    L, _, _ = control.lqe(red.A, red.B, red.C, np.eye(1), 1e-6 * np.eye(1))
    Ak = red.A - red.B @ K - L @ red.C
    ctrl = control.ss(Ak, L, K, 0)  # u = −K x̂ : python-control's negative feedback on y
    loop = m.closed_loop(ctrl, sensor="hub")
    p = loop.poles(10)
    # independent: python-control's closed loop of the same controller on 200 exact modes
    big = control.feedback(m.to_control(outputs=("hub",), n_modes=200), ctrl).poles()
    big = big[big.imag >= -1e-9]
    big = big[np.argsort(np.abs(big))][:10]
    np.testing.assert_allclose(p, big, rtol=1e-6)
    own = control.feedback(red, ctrl).poles()
    assert np.all(own.real < 0)  # stable on the 4-mode model it was designed on
    verdict = loop.stability()
    weight = np.where(p.imag > 0, 2, 1)
    assert int(np.sum(weight[p.real > 0])) <= verdict.rhp_poles
    assert verdict.stable == (verdict.rhp_poles == 0 and verdict.tail_proven)


@pytest.mark.parametrize(
    ("make", "phrase"),
    [
        (lambda: Controller([1.0, 2.0, 3.0], [1.0, 1.0]), "not proper"),
        (lambda: PD(float("nan"), 1.0), "kp"),
        (lambda: PID(1.0, 1.0, 1.0, tf=-1.0), "tf"),
        (lambda: ExactModel().closed_loop(PD(1, 1), sensor="strain@1"), "not understood"),
        (lambda: ExactModel().closed_loop(PD(1, 1), sensor=("hub", "tip")), "sensor"),
        (lambda: ExactModel().closed_loop("pd"), "not understood"),
        (lambda: ExactModel().closed_loop(PD(1, 1)).poles(0), "n = 0"),
    ],
)
def test_bad_input_is_a_value_error(make, phrase):
    with pytest.raises(ValueError, match=phrase):
        make()


def test_fast_real_pole_of_a_light_hub_under_strong_rate_feedback():
    # found by hypothesis: a light hub under large kd has a fast real pole (≈ −kd/I_eff) where
    # F grows like e^{c√|s|} along the negative real axis and the secant stalls; the sign
    # of the real F brackets it instead. Reference: the mpmath determinant.
    system = HubBeam(
        hub_inertia=0.03125,
        hub_radius=1.5,
        length=4.0,
        linear_density=1.0,
        youngs_modulus=1e6,
        area_moment=9.098367250225337e-06,
    )
    loop = ExactModel(system).closed_loop(PD(1.0, 298.0))
    st = loop.stability()
    assert st.stable and st.rhp_poles == 0
    fast = st.poles[(st.poles.imag == 0) & (st.poles.real < -100)]
    assert fast.size == 1
    ref = closed_loop_pole_mp(system, complex(fast[0]), [1], [[1.0], [298.0]], PD_CHANNELS)
    assert abs(fast[0] - ref) <= 1e-10 * abs(ref)


def test_gain_and_phase_crossovers_solved_together_are_exact():
    """A PID with a filtered rate: the loop crosses -180° as well as |L| = 1, and both kinds
    of crossing are refined in one vectorised solve whose brackets close at different steps."""
    loop = ExactModel(HubBeam.paper()).closed_loop(PID(20.0, 8.0, 30.0, tf=0.2))
    mg = loop.margins()
    assert mg.gain_crossovers.size >= 1 and mg.phase_crossovers.size >= 1
    # each crossover is a sign change of log|L| within a few ulps of ω (near a resonance |L|
    # turns so fast that |L| itself is only ~1e-7 from 1 there)
    wc = mg.gain_crossovers
    step = 8 * np.spacing(wc)
    below = np.log(np.abs(loop.loop_gain(1j * (wc - step))))
    above = np.log(np.abs(loop.loop_gain(1j * (wc + step))))
    assert np.all(below * above <= 0)
    lp = loop.loop_gain(1j * mg.phase_crossovers)
    assert np.all(lp.real < 0)
    assert np.all(np.abs(lp.imag) <= 1e-8 * np.abs(lp))  # on the negative real axis
    np.testing.assert_allclose(mg.gain_margins, 1.0 / np.abs(lp), rtol=1e-8)


def test_a_far_real_right_half_plane_pole_is_found_by_the_real_axis_scan():
    """Negative rate feedback on a light hub puts a real pole near 790 rad/s that no guess
    comes near; the count saw it (80 zeros, 79 found) and refused, and the real-axis sign scan
    of F now finds it. Reference: the mpmath closed-loop determinant from that root."""
    system = HubBeam(
        hub_inertia=0.03125,
        hub_radius=1.0,
        length=5.0,
        linear_density=1.0,
        youngs_modulus=1e6,
        area_moment=2.686510984838598e-06,
    )
    st_ = ExactModel(system).closed_loop(PD(1.0, -79.0)).stability()
    far = st_.poles[(st_.poles.imag == 0) & (st_.poles.real > 100)]
    assert far.size == 1
    ref = closed_loop_pole_mp(system, complex(far[0]), [1], [[1.0], [-79.0]], PD_CHANNELS)
    assert abs(ref / far[0] - 1) < 1e-12 and 700 < far[0].real < 900
    assert not st_.stable and st_.rhp_poles >= 1
