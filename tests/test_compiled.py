"""The optional compiled kernels (numba, ``flexhub[fast]``) against the numpy paths and mpmath.

On s = jω the kernel is the numpy path's arithmetic on numpy's transcendental values above
λ = 1.5, and its Horner sums in the same order below: θ/u must be equal bit for bit. At
complex s there is no kernel: the numpy path runs, so bit for bit there too.
"""

import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import strategies
from flexhub import ExactModel, HubBeam
from flexhub.exact import compiled
from flexhub.exact.functions import SMALL_LAMBDA
from reference import SYSTEMS, reference, roots_mp

pytest.importorskip("numba")


def _both(f):
    """``f()`` with the numpy paths and with the kernels; the default restored after."""
    try:
        compiled.use(False)
        a = f()
        compiled.use(True)
        return a, f()
    finally:
        compiled.use(None)


@pytest.fixture
def both():
    return _both


def _omegas(system: HubBeam, n: int = 20001) -> np.ndarray:
    w0 = system.frequency_scale
    w = np.geomspace(1e-4 * w0, 1e5 * w0, n)
    return np.concatenate([w, -w[::7], [1e-150 * w0, SMALL_LAMBDA**2 * w0]])


def _check(system: HubBeam, both) -> None:
    ex = ExactModel(system)
    w = _omegas(system)
    ref, got = both(lambda: ex.hub_angle(1j * w))
    lam = np.sqrt(np.abs(w) / system.frequency_scale)
    assert got.dtype == np.complex128 and not got.imag.any()
    assert (lam <= SMALL_LAMBDA).any() and (lam > SMALL_LAMBDA).any()  # both branches
    np.testing.assert_array_equal(got, ref)  # bit for bit, on both branches


def test_theta_u_on_jw_is_the_numpy_path(both):
    _check(HubBeam.paper(), both)


@settings(max_examples=15, deadline=None)
@given(strategies.systems())
def test_theta_u_on_jw_is_the_numpy_path_for_any_system(system):
    _check(system, _both)  # not the fixture: hypothesis reruns the body


def test_theta_u_compiled_against_mpmath(both):
    system = HubBeam.paper()
    ex = ExactModel(system)
    w0 = system.frequency_scale
    # both branches, next to the first pole and zero and far up the axis
    w = np.array([0.3, 1.4**2, 1.6**2, 7.3, 40.0, 900.0]) * w0
    _, got = both(lambda: ex.hub_angle(1j * w))
    want = np.array([reference(system, 1j * v)["theta"] for v in w])
    np.testing.assert_allclose(got, want, rtol=1e-12)


def test_kernels_only_when_asked(monkeypatch):
    monkeypatch.delenv("FLEXHUB_COMPILED", raising=False)
    assert compiled.wanted() is False  # the default: the numpy paths
    monkeypatch.setenv("FLEXHUB_COMPILED", "1")
    assert compiled.wanted() is True
    compiled.use(False)
    try:
        assert compiled.wanted() is False  # use() overrides the environment
    finally:
        compiled.use(None)
    monkeypatch.setenv("FLEXHUB_COMPILED", "yes")
    with pytest.raises(ValueError, match="FLEXHUB_COMPILED must be 0 or 1"):
        compiled.wanted()
    with pytest.raises(TypeError, match="on must be True, False or None"):
        compiled.use("yes")  # type: ignore[arg-type]


def test_asked_for_without_numba_says_how_to_install(monkeypatch):
    monkeypatch.setitem(sys.modules, "numba", None)  # import numba now fails
    monkeypatch.setattr(compiled, "_kernels", {})
    compiled.use(True)
    try:
        with pytest.raises(ImportError, match=r"pip install 'flexhub\[fast\]'"):
            ExactModel().hub_angle(1j * np.array([1.0, 10.0]))
    finally:
        compiled.use(None)


def test_theta_u_at_complex_s_is_the_numpy_path_bit_for_bit(both):
    # no kernel at complex s (one could not repeat numpy's fused complex multiply): with the
    # kernels on, the numpy path, to the last bit, on a sweep with both regimes in one chunk
    # and one regime a chunk, points on the axes among them
    ex = ExactModel(HubBeam.paper())
    w0 = ex.system.frequency_scale
    lam = np.geomspace(1e-2, 300.0, 40000)
    s = w0 * lam**2 * np.exp(1j * np.linspace(-3.1, 3.1, lam.size))
    s[::997] = 1j * s[::997].imag
    g0, g1 = both(lambda: ex.hub_angle(s))
    np.testing.assert_array_equal(g1, g0)


def test_theta_u_at_complex_s_compiled_against_mpmath(both):
    system = HubBeam.paper()
    ex = ExactModel(system)
    w0 = system.frequency_scale
    s = (
        np.array([0.3, 1.6, 7.3, 40.0, 900.0]) ** 2
        * w0
        * np.exp(1j * np.array([0.4, 2.0, -1.0, 2.9, 1.2]))
    )
    _, got = both(lambda: ex.hub_angle(s))
    want = np.array([reference(system, v)["theta"] for v in s])
    np.testing.assert_allclose(got, want, rtol=1e-11)


# ---- the root search's Halley refinement ---------------------------------------------------


def _lambdas(system: HubBeam, n: int, hub: str) -> np.ndarray:
    from flexhub.exact import modes

    return modes.natural_lambdas(tuple(float(v) for v in system.dimensionless), n, hub)


@pytest.mark.parametrize("hub", ["free", "clamped"])
def test_natural_frequencies_compiled_are_the_numpy_paths_to_an_ulp(both, hub):
    # every test system; 3000 roots take one chunk of cells, 12000 the one-point-a-root phase
    for name in sorted(SYSTEMS):
        for n in (3000, 12000) if name == "paper" else (3000,):
            ref, got = both(lambda name=name, n=n: _lambdas(SYSTEMS[name], n, hub))
            assert got.shape == ref.shape == (n,)
            ulps = np.abs(got - ref) / np.spacing(ref)
            assert ulps.max() <= 2, (name, n, ulps.max())
            # different bits (Horner where numpy takes a matrix product) seldom move a root
            assert np.count_nonzero(ulps) <= 3, (name, n)


def test_natural_frequencies_compiled_against_mpmath(both):
    system = HubBeam.paper()
    idx = np.array([1, 2, 5, 30, 100, 1000, 3000]) - 1  # the series branch, five and two terms
    _, got = both(lambda: _lambdas(system, 3000, "free"))
    ref = roots_mp(system, got[idx], "free", digits=30)
    np.testing.assert_allclose(got[idx], ref, rtol=2.5e-16, atol=0)


def test_compiled_rows_are_the_derivatives_of_the_numpy_path():
    from flexhub.exact.functions import (
        HIGH_LAMBDA,
        _derivative_table,
        _high_table,
        _tip_series_lists,
        characteristic_one_derivatives,
    )

    dims = tuple(float(v) for v in HubBeam.paper().dimensionless)
    compiled._kernel("halley")  # compiles _ROWS
    for hub in ("free", "clamped"):
        series = np.asarray(_tip_series_lists(dims)[0 if hub == "clamped" else 1])
        tables = (_derivative_table(dims, hub), _high_table(dims, hub), series)
        lam = np.concatenate([np.linspace(0.05, SMALL_LAMBDA, 7), np.geomspace(1.51, 3e3, 40)])
        got = np.array([compiled._ROWS(x, *tables, SMALL_LAMBDA, HIGH_LAMBDA) for x in lam]).T
        # one point at a time: each on the route the kernel takes (two terms from λ = 64)
        want = np.column_stack(
            [characteristic_one_derivatives(lam[i : i + 1], dims, hub) for i in range(lam.size)]
        )
        low = lam <= SMALL_LAMBDA
        np.testing.assert_array_equal(got[:, low], want[:, low])  # the same code, bit for bit
        size = np.abs(want).max(axis=0)  # each row's error against the largest at that λ
        err = np.abs(got - want).max(axis=0) / size
        assert err[~low].max() < 1e-13 and (lam >= HIGH_LAMBDA).sum() > 10


def test_compiled_search_hands_open_brackets_to_regula_falsi(both, monkeypatch):
    # derivative rows of NaN: every Halley step is a bisection, 30 of them leave each bracket
    # above λ = 1.5 open, and refine_brackets (which needs f alone) must finish them
    from flexhub.exact import functions

    def spoilt(table_of):
        def table(dims, hub):
            t = table_of(dims, hub).copy()
            t[t.shape[0] // 4 :] = np.nan  # all but f's rows
            return t

        return table

    from flexhub.lti.roots import refine_brackets

    calls, widths = [], []

    def counted(f, lo, up, **kw):
        calls.append(lo.size)
        widths.append(float(np.max(up - lo)))
        return refine_brackets(f, lo, up, **kw)

    system = HubBeam.paper()
    ref, _ = both(lambda: _lambdas(system, 40, "free"))
    monkeypatch.setattr(compiled, "_derivative_table", spoilt(functions._derivative_table))
    monkeypatch.setattr(compiled, "_high_table", spoilt(functions._high_table))
    monkeypatch.setattr(compiled, "refine_brackets", counted)
    _, got = both(lambda: _lambdas(system, 40, "free"))
    assert calls == [39]  # all but the first root (λ₁ = 1.30, on the series branch)
    assert widths[0] < 1e-6  # handed over as the 30 bisections left them, not cells of π/2
    assert got[0] == ref[0]
    # regula falsi closes each bracket to 2 ulps and takes its midpoint
    assert (np.abs(got - ref) / np.spacing(ref)).max() <= 2


def test_compiled_values_are_the_f_halley_steps_on_and_the_numpy_functions():
    from flexhub.exact.functions import (
        HIGH_LAMBDA,
        characteristic_one,
        characteristic_one_derivatives,
    )

    dims = tuple(float(v) for v in HubBeam.paper().dimensionless)
    lam = np.concatenate([np.linspace(0.0, SMALL_LAMBDA, 9), np.geomspace(1.51, 3e5, 200)])
    for hub in ("free", "clamped"):
        got = compiled.characteristic_one(lam, dims, hub)
        _, tables = compiled._tables(dims, hub)
        np.testing.assert_array_equal(
            got, [compiled._ROWS(x, *tables, SMALL_LAMBDA, HIGH_LAMBDA)[0] for x in lam]
        )
        # the numpy function one point at a time (each on the route the kernel takes), to
        # rounding of the largest of f … f‴ there
        want = np.array([characteristic_one(lam[i : i + 1], dims, hub)[0] for i in range(lam.size)])
        size = np.abs(characteristic_one_derivatives(lam, dims, hub)).max(axis=0)
        assert np.all(np.abs(got - want) <= 1e-13 * size)
        assert np.array_equal(np.sign(got), np.sign(want))


@settings(max_examples=12, deadline=None)
@given(strategies.systems(wide=True), st.sampled_from(["free", "clamped"]))
def test_compiled_root_search_on_random_systems(system, hub):
    # the kernels' roots, certified by the count on either side of each (an independent
    # four-function formula), and within 2 ulps of the numpy path's
    from flexhub.exact.modes import count_below

    n = 1500
    ref, got = _both(lambda: _lambdas(system, n, hub))
    assert (np.abs(got - ref) / np.spacing(ref)).max() <= 2
    dims = system.dimensionless
    np.testing.assert_array_equal(count_below(dims, got * (1 - 1e-12), hub), np.arange(n))
    np.testing.assert_array_equal(count_below(dims, got * (1 + 1e-12), hub), np.arange(1, n + 1))
