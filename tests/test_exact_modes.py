"""Exact natural frequencies, certified counting, mode shapes and modal models."""

import itertools

import mpmath as mp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import strategies
from flexhub import ExactModel, HubBeam
from reference import SYSTEMS, char_clamped_mp, char_free_mp, roots_mp


def _scan_roots_mp(system, hub, n, step=0.05):
    """First n roots found by scanning the mpmath characteristic function for sign changes."""
    f = char_free_mp if hub == "free" else char_clamped_mp
    roots, lam, prev = [], mp.mpf(step), None
    with mp.workdps(60):
        while len(roots) < n:
            v = f(system, lam) / mp.cosh(lam)
            if prev is not None and mp.sign(v) != mp.sign(prev):
                a, b = lam - step, lam
                sc = mp.cosh(b) * (1 + b**8)
                root = mp.findroot(lambda t, sc=sc: f(system, t) / sc, (a, b), solver="anderson")
                roots.append(float(root))
            prev, lam = v, lam + step
    return np.array(roots)


@pytest.mark.parametrize("name", sorted(SYSTEMS))
@pytest.mark.parametrize("hub", ["free", "clamped"])
def test_first_20_modes_match_independent_mpmath_scan(name, hub):
    system = SYSTEMS[name]
    lam = np.sqrt(ExactModel(system).natural_frequencies(20, hub=hub) / system.frequency_scale)
    ref = _scan_roots_mp(system, hub, 20)
    np.testing.assert_allclose(lam, ref, rtol=1e-12, atol=0)


@pytest.mark.parametrize("chunk", [None, 1000])
@pytest.mark.parametrize("hub", ["free", "clamped"])
def test_high_modes_match_mpmath(hub, chunk, monkeypatch):
    # chunk: the grid's cells searched and refined 1000 at a time (seven pieces) or at once
    from flexhub.exact import modes

    if chunk is not None:
        monkeypatch.setattr(modes, "_CHUNK", chunk)
    system = HubBeam.paper()
    model = ExactModel(system)
    w = model.natural_frequencies(3000, hub=hub)
    idx = np.array([100, 1000, 3000]) - 1
    lam = np.sqrt(w[idx] / system.frequency_scale)
    ref = roots_mp(system, lam, hub, digits=30)
    np.testing.assert_allclose(lam, ref, rtol=1e-12, atol=0)
    # the count certifies the index of each
    below = model.mode_count(w[idx] * (1 - 1e-9), hub=hub)
    above = model.mode_count(w[idx] * (1 + 1e-9), hub=hub)
    np.testing.assert_array_equal(below, idx)
    np.testing.assert_array_equal(above, idx + 1)


def test_cantilever_limit():
    system = HubBeam.paper().replace(tip_mass=0.0, tip_inertia=0.0)
    lam = np.sqrt(
        ExactModel(system).natural_frequencies(50, hub="clamped") / system.frequency_scale
    )
    assert lam[0] == pytest.approx(1.8751040687119611, rel=1e-14)
    # independent: roots of 1 + cos λ cosh λ, from the asymptote (k - 1/2)π
    with mp.workdps(80):
        ref = [
            float(
                mp.findroot(lambda t: (1 + mp.cos(t) * mp.cosh(t)) / mp.cosh(t), (k - 0.5) * mp.pi)
            )
            for k in range(1, 51)
        ]
    np.testing.assert_allclose(lam, ref, rtol=1e-13)


def test_interlacing_and_stiff_hub_limit():
    for system in SYSTEMS.values():
        m = ExactModel(system)
        wf, wc = m.natural_frequencies(30), m.natural_frequencies(31, hub="clamped")
        assert np.all(wc[:-1] < wf) and np.all(wf < wc[1:])
    base = HubBeam.paper()
    wc = ExactModel(base).natural_frequencies(10, hub="clamped")
    gaps = []
    for ih in (1e1, 1e3, 1e5, 1e7):
        wf = ExactModel(base.replace(hub_inertia=ih)).natural_frequencies(10)
        gaps.append(np.max((wf - wc) / wc))
    assert all(g > 0 for g in gaps)
    assert all(b < a / 50 for a, b in itertools.pairwise(gaps))
    assert gaps[-1] < 1e-6


def test_count_matches_the_sorted_frequencies():
    m = ExactModel()
    w = m.natural_frequencies(200)
    grid = np.linspace(0.0, w[-1] * 0.999, 5000)
    np.testing.assert_array_equal(m.mode_count(grid), np.searchsorted(w, grid))
    assert m.mode_count(0.0) == 0


def _gl(n=400):
    x, wq = np.polynomial.legendre.leggauss(n)
    return x, wq


@pytest.mark.parametrize("name", ["paper", "heavy_tip", "zero_radius", "si_steel"])
@pytest.mark.parametrize("hub", ["free", "clamped"])
def test_mode_shapes_orthonormal_and_boundary_conditions(name, hub):
    system = SYSTEMS[name]
    L, r = system.length, system.hub_radius
    xg, wg = _gl()
    x = np.concatenate([0.5 * L * (xg + 1), [0.0, L]])
    wq = 0.5 * L * wg
    ms = ExactModel(system).mode_shapes(12, x, hub=hub)
    th = ms.hub_angle
    w = ms.deflection + (r + x)[None, :] * th[:, None]
    w1 = ms.slope + th[:, None]
    wi, w0, wl = w[:, :-2], w[:, -2], w[:, -1]
    mass = (
        system.hub_inertia * np.outer(th, th)
        + system.linear_density * (wi * wq) @ wi.T
        + system.tip_mass * np.outer(wl, wl)
        + system.tip_inertia * np.outer(w1[:, -1], w1[:, -1])
    )
    np.testing.assert_allclose(mass, np.eye(12), atol=1e-10)
    kappa = ms.curvature[:, :-2]
    stiff = system.bending_stiffness * (kappa * wq) @ kappa.T
    np.testing.assert_allclose(stiff, np.diag(ms.omega**2), atol=1e-9 * ms.omega[-1] ** 2)
    # root: ȳ(0) = ȳ'(0) = 0; tip: EI w''(L) = I_tip ω² w'(L)
    np.testing.assert_allclose(ms.deflection[:, -2], 0, atol=1e-12)
    np.testing.assert_allclose(ms.slope[:, -2], 0, atol=1e-12)
    ei = system.bending_stiffness
    lhs = ei * ms.curvature[:, -1]
    rhs = system.tip_inertia * ms.omega**2 * w1[:, -1]
    np.testing.assert_allclose(lhs, rhs, atol=1e-9 * np.abs(ei * ms.curvature).max())
    if hub == "clamped":
        assert np.all(th == 0)
    del w0


def test_modal_expansion_converges_to_closed_form():
    m = ExactModel()
    s = np.array([7j, 30j, 2 + 100j])
    exact_h, exact_d = m.hub_angle(s), m.deflection(s, 4.0)
    sizes = np.array([4, 8, 16])
    errs = {False: [], True: []}
    for n in sizes:
        for sc in (False, True):
            mm = m.modal_model(int(n), static_correction=sc)
            eh = np.max(np.abs(mm.hub_angle(s) - exact_h) / np.abs(exact_h))
            ed = np.max(np.abs(mm.deflection(s, 4.0) - exact_d) / np.abs(exact_d))
            errs[sc].append(max(eh, ed))
    for sc, rate in ((False, -4.0), (True, -7.0)):
        e = np.array(errs[sc])
        assert np.all(np.diff(e) < 0)
        slope = np.polyfit(np.log(sizes), np.log(e), 1)[0]
        assert slope < rate, (sc, slope)
    assert errs[True][-1] < 1e-11


@pytest.mark.parametrize("output", ["hub", "tip", "slope@1.5", "moment@0"])
def test_residues_are_the_limits_of_the_closed_form(output):
    # r_k = lim (s² + ω_k²) G(s) as s → jω_k, from the closed form (an independent route)
    m = ExactModel()
    mm = m.modal_model(5)
    res = mm.residues(output)
    assert res[0] == pytest.approx(
        1 / m.system.total_inertia if output == "hub" else 0.0, abs=1e-15
    )
    for k, wk in enumerate(mm.omega, start=1):

        def near(d, wk=wk):
            # symmetric about the pole: the O(δ) term of (s² + ω²)G cancels, O(δ²) is left
            pts = (1j * wk * (1 + d), 1j * wk * (1 - d))
            return np.mean([((s**2 + wk**2) * m.transfer(s, output)).real for s in pts])

        lim = (4 * near(1e-4) - near(2e-4)) / 3  # Richardson: removes the O(δ²) term
        assert res[k] == pytest.approx(lim, rel=1e-9, abs=1e-12 * abs(res).max())


def test_frequency_response_to_control_frd():
    control = pytest.importorskip("control")
    m = ExactModel()
    w = np.geomspace(1, 100, 50)
    fr = m.frequency_response(w, "tip")
    frd = fr.to_control()
    assert isinstance(frd, control.FrequencyResponseData)
    np.testing.assert_allclose(np.asarray(frd.complex).reshape(-1), fr.response, rtol=1e-14)
    np.testing.assert_allclose(fr.frequency_hz, w / (2 * np.pi))


def test_reduced_state_space_and_python_control():
    control = pytest.importorskip("control")
    m = ExactModel()
    ss = m.state_space(outputs=("hub", "tip", "moment@0"), n_modes=6, damping=0.01)
    mm = m.modal_model(6, damping=0.01)
    s = np.array([3j, 50j])
    h = ss(s)  # (outputs, inputs, points), as python-control
    np.testing.assert_allclose(h[0, 0], mm.hub_angle(s), rtol=1e-10)
    np.testing.assert_allclose(h[1, 0], mm.deflection(s, 4.0), rtol=1e-10)
    np.testing.assert_allclose(h[2, 0], mm.bending_moment(s, 0.0), rtol=1e-10)
    sys = ss.to_control()
    assert isinstance(sys, control.StateSpace)
    assert sys.ninputs == 1 and sys.noutputs == 3 and sys.nstates == 14
    assert sys.output_labels == ["hub", "deflection@4", "moment@0"]  # parseable signal names
    np.testing.assert_allclose(sys(50j)[0, 0], mm.hub_angle(50j), rtol=1e-10)
    # damped poles are the exact natural frequencies
    poles = np.sort(np.abs(sys.poles()))[2:][::2]
    np.testing.assert_allclose(poles, m.natural_frequencies(6), rtol=1e-12)


def test_bad_arguments():
    m = ExactModel()
    with pytest.raises(ValueError, match="n = 0"):
        m.natural_frequencies(0)
    with pytest.raises(ValueError, match="hub must be 'free' or 'clamped'"):
        m.natural_frequencies(3, hub="pinned")
    with pytest.raises(ValueError, match="damping"):
        m.state_space(damping=-0.1, n_modes=3)


@pytest.mark.parametrize("chunk", [None, 5])
@pytest.mark.parametrize("hub", ["free", "clamped"])
def test_sign_certificate_refuses_crowded_cells_and_counting_takes_over(monkeypatch, hub, chunk):
    """With cells of 3π the sign changes cannot match the count: the counting route is taken.

    ``chunk``: cells searched at a time (the grid cut into many pieces, summed for the
    certificate) where not the default."""
    from flexhub.exact import modes

    if chunk is not None:
        monkeypatch.setattr(modes, "_CHUNK", chunk)
    system = HubBeam.paper()
    ref = _scan_roots_mp(system, hub, 12)
    calls = []
    counting = modes._isolated_by_counting

    def spy(*args):
        calls.append(args[1])
        return counting(*args)

    monkeypatch.setattr(modes, "_isolated_by_counting", spy)
    lam = modes.natural_lambdas(system.dimensionless, 12, hub)
    assert calls == []  # cells of π/2: the sign changes match the count
    np.testing.assert_allclose(lam, ref, rtol=1e-12, atol=0)
    monkeypatch.setattr(modes, "_CELL", 3 * np.pi)
    lam = modes.natural_lambdas(system.dimensionless, 12, hub)
    assert calls == [12]
    np.testing.assert_allclose(lam, ref, rtol=1e-12, atol=0)


systems = strategies.systems(wide=True)


@settings(max_examples=50, deadline=None)
@given(systems, st.sampled_from(["free", "clamped"]))
def test_property_count_certifies_every_root(system, hub):
    m = ExactModel(system)
    w = m.natural_frequencies(40, hub=hub)
    assert np.all(np.diff(w) > 0)
    n = np.arange(40)
    np.testing.assert_array_equal(m.mode_count(w * (1 - 1e-10), hub=hub), n)
    np.testing.assert_array_equal(m.mode_count(w * (1 + 1e-10), hub=hub), n + 1)


@settings(max_examples=15, deadline=None)
@given(systems, st.sampled_from(["free", "clamped"]))
def test_property_count_certifies_every_root_past_the_first_chunk(system, hub):
    # 6000 roots: past the first chunk of cells the grid is one point a root, between
    # predicted roots; the count just below and above each root is still its index
    from flexhub.exact import modes

    dims = system.dimensionless
    lam = modes.natural_lambdas(dims, 6000, hub)
    assert np.all(np.diff(lam) > 0)
    below = modes.count_below(dims, lam * (1 - 1e-12), hub)
    above = modes.count_below(dims, lam * (1 + 1e-12), hub)
    np.testing.assert_array_equal(below, np.arange(6000))
    np.testing.assert_array_equal(above, np.arange(1, 6001))


def test_phase_aligned_grid_one_point_a_root_and_its_certificate(monkeypatch):
    from flexhub.exact import modes

    dims = HubBeam.paper().dimensionless
    n = 12000
    grid_points, steps, fallbacks = [], [], []
    one, derivs, counting = (
        modes.characteristic_one,
        modes.characteristic_one_derivatives,
        modes._isolated_by_counting,
    )
    monkeypatch.setattr(
        modes, "characteristic_one", lambda x, d, h: grid_points.append(x.size) or one(x, d, h)
    )
    monkeypatch.setattr(
        modes,
        "characteristic_one_derivatives",
        lambda x, d, h: steps.append(x.size) or derivs(x, d, h),
    )
    monkeypatch.setattr(
        modes, "_isolated_by_counting", lambda *a: fallbacks.append(1) or counting(*a)
    )
    lam = modes.natural_lambdas(dims, n, "free")
    first = steps[0]  # the roots of the first chunk of cells (the first step takes all)
    # past the first chunk one grid point and one Halley evaluation a root (+ the two roots
    # above the n-th the certificate counts)
    assert sum(grid_points[1:]) <= n - first + 3, (grid_points, first)
    assert sum(steps) <= 2 * first + (n - first), steps
    assert fallbacks == []
    # each root is certified by the count either side, and one in the aligned range is
    # the double nearest mpmath's root
    below = modes.count_below(dims, lam * (1 - 1e-12), "free")
    np.testing.assert_array_equal(below, np.arange(n))
    k = first + 300
    ref = roots_mp(HubBeam.paper(), [lam[k]], "free", digits=20)[0]
    assert abs(ref - lam[k]) <= np.spacing(lam[k]), (ref - lam[k]) / np.spacing(lam[k])
    # predictions off by a quarter period put grid points next to roots: a cell shows no
    # sign change, the search goes back to cells of π/2 there (two grid points a root), and
    # the roots are the same; with the certificate's count off by one, counting takes over
    aligned = modes._phase_aligned

    def off(dims, n, hub, found, start, fstart, hi):
        found = found.copy()
        found[-1] += np.pi / 2
        return aligned(dims, n, hub, found, start, fstart, hi)

    monkeypatch.setattr(modes, "_phase_aligned", off)
    grid_points.clear()
    again = modes.natural_lambdas(dims, n, "free")
    assert fallbacks == []
    assert sum(grid_points[1:]) >= 2 * (n - first), grid_points
    np.testing.assert_allclose(again, lam, rtol=4e-16, atol=0)
    count = modes.count_below_one
    monkeypatch.setattr(modes, "count_below_one", lambda d, x, h: count(d, x, h) + 1)
    again = modes.natural_lambdas(dims, n, "free")
    assert fallbacks == [1]
    np.testing.assert_allclose(again, lam, rtol=4e-16, atol=0)


def test_high_mode_shapes_are_orthonormal():
    system = HubBeam.paper()
    L, r = system.length, system.hub_radius
    xg, wg = np.polynomial.legendre.leggauss(1500)
    x = np.concatenate([0.5 * L * (xg + 1), [L]])
    wq = 0.5 * L * wg
    ms = ExactModel(system).mode_shapes(100, x)
    sel = slice(94, 100)
    th = ms.hub_angle[sel]
    w = ms.deflection[sel] + (r + x)[None, :] * th[:, None]
    w1 = ms.slope[sel, -1] + th
    wl = w[:, -1]
    wi = w[:, :-1]
    mass = (
        system.hub_inertia * np.outer(th, th)
        + system.linear_density * (wi * wq) @ wi.T
        + system.tip_mass * np.outer(wl, wl)
        + system.tip_inertia * np.outer(w1, w1)
    )
    np.testing.assert_allclose(mass, np.eye(6), atol=1e-9)


# --------------------------------------------------------------- Halley in certified brackets
def _scaled_mp(system, hub):
    """The scaled Δ of characteristic_one in mpmath, from the independent Krylov/Cramer
    equations of reference.py: −4e^{−λ} (free) or 2e^{−λ} (clamped) times them above
    λ = 1.5; at and below, the series branch, −2/λ⁴ (free) or 1 times them."""
    f = char_free_mp if hub == "free" else char_clamped_mp

    def scaled(lam):
        if lam <= 1.5:
            return -2 * f(system, lam) / lam**4 if hub == "free" else f(system, lam)
        return (-4 if hub == "free" else 2) * mp.exp(-lam) * f(system, lam)

    return scaled


# points on every route: the series (Python floats, and the array above four points), the
# five-term table on either side of λ = 1.5, both sides of HIGH_LAMBDA = 64, the two-term path
_EVERY = np.array([0.2, 0.95, 1.45, 1.56, 2.3, 7.9, 31.0, 63.9, 64.0, 64.1, 140.0, 400.0])


@settings(max_examples=6, deadline=None)
@given(strategies.systems(wide=True), st.sampled_from(["free", "clamped"]))
def test_characteristic_derivatives_match_mpmath(system, hub):
    # f, f′, f″, f‴ of characteristic_one_derivatives against mpmath's derivatives (mp.diffs)
    # of the independent equations, on each route the points can take: mixed few points
    # (five-term table, series on floats), all at or above 64 (two-term path), and a
    # sorted array with a long high tail and many series points (split; series on arrays)
    from flexhub.exact import functions
    from flexhub.exact.functions import characteristic_one, characteristic_one_derivatives

    dims = system.dimensionless
    scaled = _scaled_mp(system, hub)
    ref = np.empty((4, _EVERY.size))
    for i, x in enumerate(_EVERY):
        with mp.workdps(30 + int(x / 1.1)):
            ref[:, i] = [float(v) for v in itertools.islice(mp.diffs(scaled, mp.mpf(x)), 4)]
    scale = np.abs(ref).max(axis=0)  # derivatives of a sum of sinusoids are of one size
    high = _EVERY >= functions.HIGH_LAMBDA
    many = np.concatenate(
        [np.linspace(0.05, 1.4, 9), _EVERY, np.linspace(2600.0, 4000.0, functions._HIGH_SPLIT)]
    )
    at = slice(9, 9 + _EVERY.size)
    assert functions._high_from(many, functions._HIGH_SPLIT) == 9 + np.count_nonzero(~high)
    routes = {
        "few": (characteristic_one_derivatives(_EVERY, dims, hub), slice(None)),
        "high": (characteristic_one_derivatives(_EVERY[high], dims, hub), high),
        "split": (characteristic_one_derivatives(many, dims, hub)[:, at], slice(None)),
    }
    for name, (got, where) in routes.items():
        err = np.abs(got - ref[:, where]) / scale[where]
        assert err.max() <= 2e-12, (name, err.max(axis=1))
    # and the function alone on the same routes (its high tail from _HIGH_SPLIT_ONE points)
    long = np.concatenate([_EVERY, np.linspace(2600.0, 4000.0, functions._HIGH_SPLIT_ONE)])
    assert functions._high_from(long, functions._HIGH_SPLIT_ONE) == np.count_nonzero(~high)
    for lam, where in ((_EVERY, slice(None)), (_EVERY[high], high), (long, slice(None))):
        got = characteristic_one(lam, dims, hub)[: _EVERY.size]
        err = np.abs(got - ref[0, where]) / scale[where]
        assert err.max() <= 2e-12, err


@settings(max_examples=20, deadline=None)
@given(strategies.systems(wide=True), st.sampled_from(["free", "clamped"]))
def test_two_term_path_drops_only_what_is_below_rounding(system, hub):
    # at and above HIGH_LAMBDA the two-term forms equal the five-term table to rounding
    # (on 2e4 points); just below, where e^{−λ} still counts, folding the terms would not
    from flexhub.exact import functions

    dims = system.dimensionless
    lam = np.linspace(functions.HIGH_LAMBDA, 3e4, 20000)
    full = functions._full_rows(functions._derivative_table(dims, hub), lam)
    two = functions._high_rows(functions._high_table(dims, hub), lam)
    assert np.max(np.abs(two - full) / np.abs(full).max(axis=0)) <= 2e-14
    low = np.linspace(2.0, 10.0, 50)
    full = functions._full_rows(functions._derivative_table(dims, hub), low)
    two = functions._high_rows(functions._high_table(dims, hub), low)
    assert np.max(np.abs(two - full) / np.abs(full).max(axis=0)) > 1e-6


def test_roots_on_the_grid_take_one_step_and_are_correctly_rounded(monkeypatch):
    # A clamped-free beam (clamped hub, no tip body): its roots, of 1 + cos λ cosh λ, lie
    # within 2e^{-λ} of (k - 1/2)π, so at high λ on the grid points of the search to the
    # last bit. Regula falsi then lands on a bracket's end; the search must step one ulp
    # inside, not halve the cell fifty times.
    from flexhub.exact import modes

    system = HubBeam.paper().replace(tip_mass=0.0, tip_inertia=0.0)
    dims = system.dimensionless
    sizes = []
    derivatives = modes.characteristic_one_derivatives  # what the search refines with
    monkeypatch.setattr(
        modes,
        "characteristic_one_derivatives",
        lambda lam, d, h: sizes.append(lam.size) or derivatives(lam, d, h),
    )
    n = 3000
    lam = modes.natural_lambdas(dims, n, "clamped")
    assert n <= sum(sizes) <= 1.2 * n, sum(sizes) / n  # 12 a root when it halved
    idx = np.array([1, 10, 100, 1000, 3000])
    with mp.workdps(50):
        ref = [
            mp.findroot(lambda t: mp.cos(t) + 1 / mp.cosh(t), (k - mp.mpf(0.5)) * mp.pi)
            for k in idx
        ]
    got = lam[idx - 1]
    ulps = [abs(mp.mpf(float(g)) - r) / float(np.spacing(g)) for g, r in zip(got, ref, strict=True)]
    assert max(ulps) <= 0.5, ulps  # the nearest double to each root


def _arctan_rows(root, k=1.0):
    """f = arctan(x − r) in the bracket's root r, and f′ (times k), f″, f‴."""

    def fd(x):
        i = np.array([1, 0, 2])[np.searchsorted([-1.0, 3.0], x)]  # the bracket x is in
        e = x - root[i]
        q = 1.0 + e * e
        return np.array([np.arctan(e), k / q, -2.0 * e / q**2, (6.0 * e * e - 2.0) / q**3])

    return fd


def test_halley_brackets_stays_in_the_bracket_and_falls_back(monkeypatch):
    from flexhub.lti import roots
    from flexhub.lti.roots import halley_brackets

    finished = []
    real = roots.refine_brackets
    monkeypatch.setattr(
        roots,
        "refine_brackets",
        lambda f, lo, up, **kw: finished.append(lo.size) or real(f, lo, up, **kw),
    )
    root = np.array([0.3, -2.0, 7.5])
    fd = _arctan_rows(root)
    lo, up = np.array([-0.9, -40.0, 3.5]), np.array([2.9, -1.5, 400.0])
    vals = (fd(lo)[0], fd(up)[0])
    # Halley on arctan from far away overshoots out of the bracket: bisection takes over
    got = halley_brackets(fd, lo, up, vals)
    assert np.all(np.abs(got - root) <= 8 * np.abs(np.spacing(root))), got - root
    assert finished == []  # Halley alone
    # a derivative 100x too small: every step leaves or crawls; after max_steps the
    # brackets go to refine_brackets, and the roots are still right
    got = halley_brackets(_arctan_rows(root, 0.01), lo, up, vals, max_steps=3)
    assert np.all(np.abs(got - root) <= 8 * np.abs(np.spacing(root))), got - root
    assert finished == [3]  # all three were still open after three steps


def test_halley_brackets_negative_roots_stop_on_the_estimate(monkeypatch):
    # x² − 5 on [−3, −2] and x² − 7 on [2, 3]: roots that no double equals (f is never 0
    # on the way), one below 0, where an ulp is |np.spacing(x)|; each stops on its own
    # estimate within four evaluations, within an ulp of mpmath's root
    from flexhub.lti import roots
    from flexhub.lti.roots import halley_brackets

    finished, calls = [], []
    real = roots.refine_brackets
    monkeypatch.setattr(
        roots,
        "refine_brackets",
        lambda f, lo, up, **kw: finished.append(lo.size) or real(f, lo, up, **kw),
    )
    c = np.array([5.0, 7.0])

    def fd(x):
        calls.append(x.size)
        k = (x > 0).astype(int)
        return np.array([x * x - c[k], 2.0 * x, 2.0 + 0.0 * x, 0.0 * x])

    lo, up = np.array([-3.0, 2.0]), np.array([-2.0, 3.0])
    got = halley_brackets(fd, lo, up, (fd(lo)[0], fd(up)[0]))
    with mp.workdps(40):
        ref = [-mp.sqrt(5), mp.sqrt(7)]
    ulps = [
        float(abs(mp.mpf(float(g)) - r)) / abs(np.spacing(g)) for g, r in zip(got, ref, strict=True)
    ]
    assert max(ulps) <= 1.0, ulps
    assert finished == [] and len(calls) <= 2 + 4, calls


def test_refine_brackets_closes_negative_brackets_as_fast_as_positive():
    # np.spacing is negative below 0: a width test against it never passed, and a bracket
    # of negative numbers ran all 200 steps (the real closed-loop poles are negative)
    from flexhub.lti.roots import refine_brackets

    calls = {}
    for sign in (1.0, -1.0):
        calls[sign] = 0

        def f(x, sign=sign):
            calls[sign] += 1
            return x * x - 5.0

        lo, up = sorted(sign * np.array([2.0, 3.0]))
        got = refine_brackets(f, np.array([lo]), np.array([up]))
        with mp.workdps(40):
            err = abs(mp.mpf(float(got[0])) - sign * mp.sqrt(5)) / abs(np.spacing(got[0]))
        assert err <= 1.0, (sign, err)
    assert calls[-1.0] == calls[1.0] <= 20, calls


def test_halley_stops_on_its_error_estimate():
    # f = e^{x − 10i} − aᵢ in bracket i, every derivative e^{x − 10i}: Halley's step leaves
    # (c₂² − c₃)e³ = e³/12, which the estimate bounds by (c₂² + c₃)|s|³. From 1e-6 of the
    # root one step leaves ~1e-19, below 2⁻¹² ulp: one evaluation. From a cell of 0.8 the
    # first steps leave more, and it goes on until the estimate allows it. Either way the
    # root is within an ulp of mpmath's (exp's own rounding moves it by up to ~0.7 ulp)
    from flexhub.lti.roots import halley_brackets

    a = np.array([1.7, 2.9, 5.5, 13.0])
    shift = 10.0 * np.arange(a.size)
    with mp.workdps(40):
        exact = [mp.log(mp.mpf(v)) + int(s) for v, s in zip(a, shift, strict=True)]
    calls = []

    def fd(x, lie=False):
        calls.append(x.size)
        i = np.rint(x / 10.0).astype(int)
        e = np.exp(x - shift[i])
        curve = np.zeros_like(e) if lie else e
        return np.array([e - a[i], e, curve, curve])

    def ulps(got):
        pairs = zip(got, exact, strict=True)
        return [float(abs(mp.mpf(float(g)) - r)) / np.spacing(g) for g, r in pairs]

    ref = np.array([float(r) for r in exact])
    for width, evaluations in ((1e-6, 1), (0.3, 3)):
        calls.clear()
        lo, up = ref - width, ref + 1.7 * width
        got = halley_brackets(fd, lo, up, (fd(lo)[0], fd(up)[0]))
        assert max(ulps(got)) <= 1.0, ulps(got)
        assert len(calls) == evaluations + 2, calls  # two for the bracket values
    # told the curvature is zero, the estimate lets the first Newton step within 2⁻¹⁰ of
    # the root stand, its error e²/2 hundreds of ulps: the stopping rule is the estimate,
    # not a count of steps or a step within a few ulps
    lo, up = ref - 0.3, ref + 0.51
    calls.clear()
    got = halley_brackets(lambda x: fd(x, lie=True), lo, up, (fd(lo)[0], fd(up)[0]))
    assert len(calls) <= 2 + 3 and min(ulps(got)) > 100, (calls, ulps(got))


@pytest.mark.parametrize("hub", ["free", "clamped"])
def test_count_at_one_point_on_python_floats_is_the_array_count(hub):
    # the count at the top of a root search, on Python floats, against the array count, at
    # random λ and one part in 1e9 either side of the roots (where the signs turn)
    from flexhub.exact import modes

    rng = np.random.default_rng(5)
    for system in SYSTEMS.values():
        dims = system.dimensionless
        roots = modes.natural_lambdas(dims, 200, hub)
        lam = np.concatenate(
            [rng.uniform(0.01, 50.0, 100), rng.uniform(50.0, 1e5, 100), roots * (1 - 1e-9)]
        )
        lam = np.concatenate([lam, roots * (1 + 1e-9)])
        got = [modes.count_below_one(dims, float(x), hub) for x in lam]
        np.testing.assert_array_equal(got, modes.count_below(dims, lam, hub))
        assert got[-200:] == list(range(1, 201))  # just above root k: k below


def test_search_grid_is_linspaces_to_the_last_bit():
    from flexhub.exact import modes

    his = [3.0, 8 * np.pi, 8 * np.pi + 1e-9, 8 * np.pi + modes._CELL, 314.2, 3.1e5 + 0.3]
    for hi in his:
        fine = min(8 * np.pi, hi)
        cells = int(np.ceil((hi - fine) / modes._CELL))
        want = np.concatenate([np.linspace(0.0, fine, 257)[:-1], np.linspace(fine, hi, cells + 1)])
        np.testing.assert_array_equal(modes._grid(fine, hi), want)
