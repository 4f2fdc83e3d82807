"""The seed's GSS and its closed form, against expm, quadrature, RK45 and ExactModel."""

import numpy as np
import pytest
import scipy.linalg as sla
from scipy.integrate import quad_vec

from flexhub import ExactModel, HubBeam
from flexhub.exact.gss import GSS, GSSAccuracyWarning, fundamental_family, fundamental_seed

PAPER = HubBeam.paper()
G = GSS(PAPER)
# real s (β > 0), s = jω (β < 0) between and near modes, complex s; |σ|L from 1 to 8
POINTS = [2.0, 9.0, 1j, 3j, 20j, 50j, 150j, 200j, 2 + 7j, -3 + 40j, 10 - 100j]


def _rel(a, b):
    return np.abs(a - b).max() / np.abs(b).max()


@pytest.mark.parametrize("s", POINTS)
@pytest.mark.parametrize("x", [0.7, 2.0, 4.0])
def test_matrix_exponentials_match_expm(s, x):
    assert _rel(G.expQ(s, x), sla.expm(G.Q(s) * x)) < 1e-12
    assert _rel(G.expA(s, x), sla.expm(G.A(s) * x)) < 1e-12


@pytest.mark.parametrize("s", POINTS)
def test_eigen_decomposition(s):
    lam, vr, vl = G.eigen(s)
    Q = G.Q(s)
    np.testing.assert_allclose(lam**4, -G.beta(s), rtol=1e-12)
    assert _rel(Q @ vr, vr * lam) < 1e-12
    assert _rel(vl.conj().T @ Q, lam[:, None] * vl.conj().T) < 1e-12
    for x in (0.5, 4.0):
        assert _rel(vr @ np.diag(np.exp(lam * x)) @ vl.conj().T, sla.expm(Q * x)) < 1e-11


@pytest.mark.parametrize("s", [2.0, 3j, 50j, 2 + 7j])
@pytest.mark.parametrize("x", [1.1, 4.0])
def test_convolution_integrals_match_quadrature(s, x):
    A = G.A(s)
    beta, r = complex(G.beta(s)), PAPER.hub_radius

    def integrand(tau):
        b = np.zeros(6, complex)
        b[5] = -beta * (r + tau)
        return sla.expm(A * (x - tau)) @ b

    ref, _ = quad_vec(integrand, 0.0, x, epsabs=1e-14, epsrel=1e-13)
    assert _rel(G.convolution(s, x), ref) < 1e-10


def test_paper_check_figures_2_and_3():
    pc = G.paper_check(s=2.0, theta=0.1)  # μ² = 4, θ̄ = 0.1, x = 0…4 ft
    assert pc.x[0] == 0.0 and pc.x[-1] == 4.0
    assert np.max(pc.error) <= 1e-8 * np.max(np.abs(pc.closed_form))
    assert np.abs(pc.closed_form.imag).max() == 0


@pytest.mark.parametrize("s", POINTS)
def test_closed_form_vs_rk45_and_boundary_conditions(s):
    x = np.linspace(0.0, PAPER.length, 41)
    theta = 0.1
    Z = G.states(s, x, theta)
    Zn = G.integrate(s, x, theta)
    assert _rel(Z[2], Zn[2]) < 1e-8
    # Eq. 13 at x = 0 and x = L
    assert np.all(Z[:4, 0] == 0)
    alpha, gamma = G.alpha_gamma(s)
    L, r = PAPER.length, PAPER.hub_radius
    zL = Z[:, -1]
    # 1e-12, relaxed with the closed form's own e^{|σ|L} growth of rounding
    tol = max(1e-12, 1e-13 * np.exp(G.sigma_L(s))) * np.abs(zL).max()
    assert abs(zL[4] + alpha * (zL[3] + theta)) < tol
    assert abs(zL[5] - gamma * (zL[2] + (r + L) * theta)) < tol


@pytest.mark.parametrize("s", [2.0, 20j, 2 + 7j])
def test_tip_states_eqs_28_29_against_rk45(s):
    z5, z6, z3L, z4L = G.tip_states(s)
    Zn = G.integrate(s, [0.0, PAPER.length])
    np.testing.assert_allclose([z5, z6], Zn[4:, 0], rtol=1e-9)
    np.testing.assert_allclose([z3L, z4L], Zn[2:4, 1], rtol=1e-9)


@pytest.mark.parametrize("s", POINTS)
def test_gss_transfer_functions_match_exact_model(s):
    ex = ExactModel(PAPER)
    assert abs(G.hub_angle(s) / ex.hub_angle(s) - 1) < 1e-10
    for x in (1.3, 4.0):
        assert abs(G.deflection(s, x) / ex.deflection(s, x) - 1) < 1e-10


def test_printed_fundamental_function_is_wrong_on_the_frequency_axis():
    # errata's own example: β = −0.5, x = 1.3: expm gives 1.0596, Re cos(σx) gives 1.6594
    Q = np.array([[0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1], [0.5, 0, 0, 0]])
    ref = sla.expm(Q * 1.3)[0, 0]
    assert abs(fundamental_family(-0.5, 1.3)[0] - ref) < 1e-14
    assert abs(fundamental_seed(-0.5, 1.3) - ref) > 0.5
    # ... and right for real β > 0, as in the paper's μ² = 4 check
    Qp = Q.copy()
    Qp[3, 0] = -0.5
    assert abs(fundamental_seed(0.5, 1.3) - sla.expm(Qp * 1.3)[0, 0]) < 1e-14
    x = np.linspace(0, 4, 9)
    assert _rel(G.states_seed(2.0, x), G.states(2.0, x)) < 1e-12
    assert _rel(G.states_seed(7j, x), G.states(7j, x)) > 0.1


def test_accuracy_warning_beyond_the_valid_range():
    s = 1j * PAPER.frequency_scale * 9.0**2  # |σ|L = 9
    with pytest.warns(GSSAccuracyWarning, match="use ExactModel"):
        G.hub_angle(s)
    np.testing.assert_allclose(G.sigma_L(1j * PAPER.frequency_scale * 16.0), 4.0)
