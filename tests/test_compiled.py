"""The optional compiled kernels (numba, ``flexhub[fast]``) against the numpy paths and mpmath.

On s = jω the kernel is the numpy path's arithmetic on numpy's transcendental values above
λ = 1.5, and its Horner sums in the same order below: θ/u must be equal bit for bit. At
complex s there is no kernel: the numpy path runs, so bit for bit there too.
"""

import sys

import numpy as np
import pytest
from hypothesis import given, settings

import strategies
from flexhub import ExactModel, HubBeam
from flexhub.exact import compiled
from flexhub.exact.functions import SMALL_LAMBDA
from reference import reference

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
