"""The optional compiled kernels (numba, ``flexhub[fast]``) against the numpy paths and mpmath.

On s = jω the kernel is the numpy path's arithmetic on numpy's transcendental values above
λ = 1.5, and its Horner sums in the same order below: θ/u must be equal bit for bit. At
complex s the kernels must stay within the rounding bound of the numpy path's expressions.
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

U = np.finfo(float).eps / 2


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


class _Mag:
    """An expression evaluated in magnitudes: |a ± b| → |a| + |b|, |ab| → |a||b|. What a
    floating-point evaluation of the same expression can be off by is a small multiple of
    the unit roundoff times this value."""

    def __init__(self, v):
        self.v = np.abs(v.v if isinstance(v, _Mag) else v)

    def __add__(self, o):
        return _Mag(self.v + _Mag(o).v)

    __radd__ = __sub__ = __rsub__ = __add__

    def __mul__(self, o):
        return _Mag(self.v * _Mag(o).v)

    __rmul__ = __mul__

    def __neg__(self):
        return self


def _rounding_bound(lam, dims):
    """The magnitude evaluation of characteristic_complex's expression (as written there)."""
    from flexhub.exact.functions import _dc_real, _df_real

    E, F = _Mag(np.exp(-lam)), _Mag(np.exp(1j * lam))
    E2, F2 = E * E, F * F
    chs, shs, cs, ss = 1.0 + E2, 1.0 - E2, 1.0 + F2, 1.0 - F2
    shc, chs_ = shs * cs, chs * ss
    t = (4.0 * E * F, shc + chs_, shc - chs_, chs * cs, shs * ss)
    m = _Mag(lam)
    return _dc_real(m, t, *dims).v, _df_real(m, t, *dims).v


def test_theta_u_products_at_complex_s_within_rounding_of_the_numpy_path(both):
    # the kernels' θ/u above |λ| = 1.5 against the numpy path's, within the rounding bound of
    # the expressions (evaluated in magnitudes) carried through the ratio scale·Δ_c/Δ_f
    from flexhub.exact.functions import canonical_lambda_of, characteristic_complex

    for system in (HubBeam.paper(), HubBeam.paper().replace(tip_mass=0.0, hub_radius=0.0)):
        ex = ExactModel(system)
        dims = system.dimensionless
        r = np.geomspace(1.5, 3e3, 4001) ** 2  # |z| = |λ|²
        z = r * np.exp(1j * np.linspace(-3.1, 3.1, r.size))
        flip = np.signbit((-(z * z)).imag)
        g0, g1 = both(lambda ex=ex, z=z, flip=flip: ex._hub_products(z, -(z * z)))
        lam = canonical_lambda_of(z, flip)
        dc, df = characteristic_complex(lam, *dims)
        bc, bf = _rounding_bound(lam, dims)
        scale = system.length / system.bending_stiffness
        g = np.abs(dc / df)
        # observed up to 3 units; 16 leaves room for another machine's rounding
        bound = 16 * U * scale * (bc / np.abs(df) + np.abs(dc) * bf / np.abs(df) ** 2 + g)
        assert np.all(np.abs(g1 - g0) <= bound), np.max(np.abs(g1 - g0) / bound)
        zc = z.conj()  # s and conj(s): conjugate values, bit for bit
        _, h1 = both(lambda ex=ex, zc=zc: ex._hub_products(zc, -(zc * zc)))
        np.testing.assert_array_equal(h1, g1.conj())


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
