"""Assumed-modes and finite-element models: Table 2, Rayleigh–Ritz bounds, convergence."""

import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import strategies
from flexhub import AssumedModesModel, ExactModel, FiniteElementModel, HubBeam
from flexhub.approx.assumed_modes import IllConditionedWarning
from flexhub.studies.convergence import convergence
from reference import SYSTEMS

TABLE2 = np.array([5.531, 51.7566, 156.6555, 306.0268, 497.9744, 751.0886])


def test_table2_is_reproduced_by_20_assumed_modes():
    w = AssumedModesModel(HubBeam.paper(), 20).natural_frequencies(6)
    # Table 2 prints mode 1 to four figures, the rest to about six; with Table 1 as printed
    # (m = 0.1569 slug) they agree to five significant figures.
    assert round(w[0], 3) == TABLE2[0]
    np.testing.assert_allclose(w[1:], TABLE2[1:], rtol=1e-5)
    # The last digits of modes 2 and 3 match better with m = 0.156941 slug, which Table 1
    # rounds to 0.1569: the paper evidently computed with the unrounded tip mass.
    w2 = AssumedModesModel(HubBeam.paper().replace(tip_mass=0.156941), 20).natural_frequencies(3)
    np.testing.assert_allclose(w2[1:], TABLE2[1:3], rtol=1e-6)
    assert abs(w2[1] - TABLE2[1]) < abs(w[1] - TABLE2[1])


def test_direct_solve_equals_modal_superposition():
    for model in (FiniteElementModel(HubBeam.paper(), 12), AssumedModesModel(HubBeam.paper(), 8)):
        M = np.asarray(
            model.mass_matrix.toarray()
            if hasattr(model.mass_matrix, "toarray")
            else model.mass_matrix
        )
        K = np.asarray(
            model.stiffness_matrix.toarray()
            if hasattr(model.stiffness_matrix, "toarray")
            else model.stiffness_matrix
        )
        for s in (3j, 40j, 2 + 300j, 5.0):
            q = np.linalg.solve(K + s**2 * M, np.eye(M.shape[0])[0])
            assert model.hub_angle(s) == pytest.approx(q[0], rel=1e-9)
            row = model.output_matrix("deflection", np.array([2.5]))[0]
            assert model.deflection(s, 2.5) == pytest.approx(row @ q, rel=1e-9)


@pytest.mark.parametrize("name", ["paper", "heavy_tip", "zero_radius", "si_steel"])
@pytest.mark.parametrize("hub", ["free", "clamped"])
def test_rayleigh_ritz_upper_bounds_and_monotone(name, hub):
    system = SYSTEMS[name]
    exact = ExactModel(system).natural_frequencies(6, hub=hub)
    prev = None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", IllConditionedWarning)
        for n in range(6, 31):
            w = AssumedModesModel(system, n).natural_frequencies(6, hub=hub)
            assert np.all(w >= exact * (1 - 1e-12))
            if prev is not None:
                assert np.all(w <= prev * (1 + 1e-12))
            prev = w
    prev = None
    for e in (3, 6, 12, 24, 48):
        w = FiniteElementModel(system, e).natural_frequencies(6, hub=hub)
        assert np.all(w >= exact * (1 - 1e-12))
        if prev is not None:
            assert np.all(w <= prev * (1 + 1e-12))
        prev = w


def test_fem_convergence_rate_is_four_and_reaches_1e8():
    system = HubBeam.paper()
    res = convergence(system, "fem", [8, 16, 32, 64], n_modes=4)
    for mode in (2, 3, 4):
        assert 3.7 < res.rate(mode) < 4.3
    res1 = convergence(system, "fem", [4, 8, 16, 32], n_modes=1)
    assert 3.7 < res1.rate(1) < 4.3
    fine = convergence(system, "fem", [400], n_modes=8)
    assert np.max(np.abs(fine.errors)) < 1e-8
    table = str(res)
    assert "mode 4" in table and "64" in table


def test_sparse_eigen_solution_keeps_the_low_modes():
    # Past DENSE_LIMIT DOFs frequencies come from sparse shift-invert Lanczos on the
    # square-root pencil: same answer as the dense SVD, and no eps·E⁴ loss in mode 1.
    system = HubBeam.paper()
    fe = FiniteElementModel(system, 300)
    for hub in ("free", "clamped"):
        dense = fe.natural_frequencies(12, hub=hub)
        sparse = fe._sparse_frequencies(12, hub)
        np.testing.assert_allclose(sparse, dense, rtol=1e-11)
    big = FiniteElementModel(system, 3000)
    assert big.ndof > 1300
    exact = ExactModel(system).natural_frequencies(8)
    w = big.natural_frequencies(8)
    # K-based shift-invert loses eps·E⁴ ≈ 2e-2 here; the square-root form keeps ~1e-10
    np.testing.assert_allclose(w, exact, rtol=1e-9)


def test_large_fe_transfer_functions_stay_accurate():
    # Past DENSE_LIMIT the transfer functions are sparse solves in square-root form; the
    # plain (K + s²M) solve would be off by percents at this mesh size.
    system = HubBeam.paper()
    fe = FiniteElementModel(system, 1000)
    assert fe.ndof > 1300
    ex = ExactModel(system)
    s = np.array([1j, 5j, 50j, 2 + 3j])
    np.testing.assert_allclose(fe.hub_angle(s), ex.hub_angle(s), rtol=1e-8)
    np.testing.assert_allclose(fe.deflection(s, 4.0), ex.deflection(s, 4.0), rtol=1e-8)
    np.testing.assert_allclose(
        fe.deflection(0.0, [2.0, 4.0]), ex.deflection(0.0, [2.0, 4.0]), rtol=1e-8
    )
    assert np.isinf(fe.hub_angle(0.0))


def test_transfer_functions_approach_exact():
    system = HubBeam.paper()
    ex = ExactModel(system)
    s = np.array([3j, 20j, 1 + 200j])
    want_h, want_d = ex.hub_angle(s), ex.deflection(s, 4.0)
    for make, sizes in (
        (FiniteElementModel, (5, 10, 20, 40)),
        (AssumedModesModel, (5, 10, 20, 40)),
    ):
        errs = []
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", IllConditionedWarning)
            for n in sizes:
                m = make(system, n)
                eh = np.max(np.abs(m.hub_angle(s) / want_h - 1))
                ed = np.max(np.abs(m.deflection(s, 4.0) / want_d - 1))
                errs.append(max(eh, ed))
        assert np.all(np.diff(errs) < 0), errs


@pytest.mark.parametrize(
    "make", [lambda s: FiniteElementModel(s, 16), lambda s: AssumedModesModel(s, 10)]
)
def test_state_space_agrees_with_own_transfer_functions(make):
    pytest.importorskip("control")
    m = make(HubBeam.paper())
    ss = m.state_space(outputs=("hub", "tip", "slope@2", "moment@0.5"))
    s = np.array([2j, 60j, 3 + 10j])
    h = ss(s)[:, 0, :]  # (outputs, inputs, points), as python-control
    np.testing.assert_allclose(h[0], m.hub_angle(s), rtol=1e-9)
    np.testing.assert_allclose(h[1], m.deflection(s, 4.0), rtol=1e-9)
    np.testing.assert_allclose(h[2], m.slope(s, 2.0), rtol=1e-9)
    np.testing.assert_allclose(h[3], m.bending_moment(s, 0.5), rtol=1e-9)
    sys = m.to_control(outputs=("hub",), damping=0.02)
    assert sys.nstates == 2 * m.ndof


def test_fem_mode_shapes_match_exact():
    system = HubBeam.paper()
    x = np.linspace(0, system.length, 9)
    for hub in ("free", "clamped"):
        a = ExactModel(system).mode_shapes(4, x, hub=hub)
        b = FiniteElementModel(system, 80).mode_shapes(4, x, hub=hub)
        np.testing.assert_allclose(b.omega, a.omega, rtol=1e-6)
        np.testing.assert_allclose(b.hub_angle, a.hub_angle, atol=1e-6)
        np.testing.assert_allclose(b.deflection, a.deflection, atol=1e-5)


def test_ill_conditioning_is_measured_and_warned():
    small = AssumedModesModel(HubBeam.paper(), 10)
    assert 1 < small.condition_number < 1e10
    with pytest.warns(IllConditionedWarning, match="condition number"):
        big = AssumedModesModel(HubBeam.paper(), 100)
    assert big.condition_number > 1e10


def test_bad_sizes():
    with pytest.raises(ValueError, match="n_modes = 0"):
        AssumedModesModel(HubBeam.paper(), 0)
    with pytest.raises(ValueError, match="n_elements"):
        FiniteElementModel(HubBeam.paper(), 2.5)
    with pytest.raises(ValueError, match="this model has 4 flexible modes"):
        FiniteElementModel(HubBeam.paper(), 2).natural_frequencies(5)
    with pytest.raises(ValueError, match="method"):
        convergence(HubBeam.paper(), "spectral", [4])


systems = strategies.systems()


@settings(max_examples=25, deadline=None)
@given(systems, st.sampled_from(["free", "clamped"]))
def test_property_rayleigh_ritz(system, hub):
    exact = ExactModel(system).natural_frequencies(4, hub=hub)
    prev_a = prev_f = None
    for n, e in ((4, 2), (6, 4), (9, 8), (14, 16)):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", IllConditionedWarning)
            wa = AssumedModesModel(system, n).natural_frequencies(4, hub=hub)
        wf = FiniteElementModel(system, e).natural_frequencies(4, hub=hub)
        assert np.all(wa >= exact * (1 - 1e-9)) and np.all(wf >= exact * (1 - 1e-9))
        if prev_a is not None:
            assert np.all(wa <= prev_a * (1 + 1e-9)) and np.all(wf <= prev_f * (1 + 1e-9))
        prev_a, prev_f = wa, wf


def test_banded_fe_transfer_functions_match_exact_at_e3000_and_with_appendages():
    """The banded arrow solve (hub eliminated, one refinement step) against the exact model,
    near the first resonance too, and with three appendages (the hub couples the bands)."""
    system = HubBeam.paper()
    ex = ExactModel(system)
    fe = FiniteElementModel(system, 3000)
    lo, up = fe._banded["l_u"]
    assert lo + up <= 16  # a narrow band: O(n·w²) per frequency
    s = np.array([0.7j, 51.7j, 300j, 2000j, 2 + 3j])
    np.testing.assert_allclose(fe.hub_angle(s), ex.hub_angle(s), rtol=1e-8)
    np.testing.assert_allclose(fe.deflection(s, 4.0), ex.deflection(s, 4.0), rtol=1e-8)
    # 6e-6 from mode 1 the response is amplified 1e5-fold; the solve keeps 1e-6
    near = np.array([5.5313j])
    np.testing.assert_allclose(fe.hub_angle(near), ex.hub_angle(near), rtol=2e-6)
    three = system.replace(appendages=3)
    fe3 = FiniteElementModel(three, 500)
    assert fe3.ndof > 1300
    ex3 = ExactModel(three)
    np.testing.assert_allclose(fe3.hub_angle(s[:3]), ex3.hub_angle(s[:3]), rtol=1e-8)
