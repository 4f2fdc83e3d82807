"""Damping and several appendages in the exact model, against independent references.

References: the mpmath solve of the damped boundary-value problem in ȳ itself
(:func:`reference.damped_bvp_mp`, written apart from the code's w-substitution), closed forms
(Kelvin–Voigt's ``s² + τω²s + ω²``, mass-proportional damping of a bare clamped beam), and
finite elements with honestly assembled appendages and the consistent damping matrix.
"""

import dataclasses
import warnings

import mpmath as mp
import numpy as np
import pytest
from scipy.linalg import expm

from flexhub import (
    PD,
    BangBang,
    CertificationError,
    ExactModel,
    FiniteElementModel,
    HubBeam,
    closed_loop,
)
from flexhub.exact.transfer import DampedSystemWarning
from flexhub.lti.roots import certify_disk
from reference import damped_bvp_mp

PAPER = HubBeam.paper()
DAMPED = {
    "kelvin_voigt": PAPER.replace(kelvin_voigt=1e-4),
    "beam_viscous": PAPER.replace(beam_viscous=0.05),
    "hub_viscous": PAPER.replace(hub_viscous=2.0),
    "all_heavy_tip": PAPER.replace(
        kelvin_voigt=3e-4, beam_viscous=0.02, hub_viscous=1.0, tip_mass=0.3, tip_inertia=0.01
    ),
    "heavy_viscous": PAPER.replace(beam_viscous=0.5),
    "three_damped": PAPER.replace(appendages=3, beam_viscous=0.01, hub_viscous=0.3),
}
POINTS = [0.3 + 2j, 30j, 5 + 70j, -3 + 400j, 1e3 * (1 + 1j), 0.01j, 2.0, -1.2 + 0.3j]


@pytest.mark.parametrize("name", sorted(DAMPED))
def test_damped_transfer_functions_match_mpmath_bvp(name):
    system = DAMPED[name]
    model = ExactModel(system)
    # include a point next to s = −c/ρ, where the code's substitution κ has its pole
    pts = POINTS + (
        [-system.beam_viscous / system.linear_density + 1e-3j] if system.beam_viscous else []
    )
    xs = [0.0, 1.0, 4.0]
    for s in pts:
        theta, ys, _ = damped_bvp_mp(system, s, xs)
        assert abs(model.hub_angle(s) / theta - 1) < 1e-12, s
        y = model.deflection(s, np.array(xs))
        np.testing.assert_allclose(y, ys, rtol=0, atol=1e-12 * abs(ys[-1]))


def test_zero_damping_changes_nothing():
    """The paper system with the new fields zero is the same object and gives the same numbers."""
    assert PAPER.replace(kelvin_voigt=0.0, beam_viscous=0.0, hub_viscous=0.0) == PAPER
    assert not PAPER.is_damped and PAPER.appendages == 1
    m = ExactModel(PAPER)
    np.testing.assert_allclose(m.natural_frequencies(3), [5.5313, 51.7418, 155.9169], atol=1e-4)
    assert np.array_equal(m.poles(3), 1j * m.natural_frequencies(3))


@pytest.mark.parametrize("hub", ["free", "clamped"])
def test_kelvin_voigt_poles_solve_the_modal_quadratic(hub):
    tau = 1e-4
    damped = ExactModel(PAPER.replace(kelvin_voigt=tau))
    w = ExactModel(PAPER).natural_frequencies(15, hub)
    p = damped.poles(15, hub)
    assert np.all(p.imag > 0) and np.all(np.diff(np.abs(p)) > 0)
    resid = np.abs(p**2 + tau * w**2 * p + w**2) / np.abs(p) ** 2
    assert resid.max() < 1e-12
    zeta = damped.pole_table(15, hub).damping_ratio
    np.testing.assert_allclose(zeta, tau * w / 2, rtol=1e-12)


def test_mass_proportional_damping_of_a_bare_clamped_beam():
    """No tip body, hub clamped: ȳ damped by c is exactly ζ_k = c/(2ρω_k)."""
    bare = PAPER.replace(tip_mass=0.0, tip_inertia=0.0)
    c = 0.3
    w = ExactModel(bare).natural_frequencies(6, "clamped")
    a = c / (2 * bare.linear_density)
    expected = -a + 1j * np.sqrt(w**2 - a**2)
    got = ExactModel(bare.replace(beam_viscous=c)).poles(6, "clamped")
    np.testing.assert_allclose(got, expected, rtol=1e-12)


@pytest.mark.parametrize("name", ["all_heavy_tip", "heavy_viscous"])
def test_damped_poles_are_zeros_of_the_mpmath_determinant(name):
    system = DAMPED[name]
    poles = ExactModel(system).poles(3)
    for p in poles:
        with mp.workdps(30):
            det = lambda s: damped_bvp_mp(system, s, digits=30, solve=False)[2]  # noqa: E731
            start = mp.mpc(p) * (1 + 1e-6)
            # mpmath's own check is absolute (|det|² below 1e-33 at 30 digits), which a
            # determinant of size 5e9 can miss by one rounding of the start; judge the zero
            # against the determinant's size a millionth away instead
            root = mp.findroot(det, start, verify=False)
            assert abs(det(root)) <= 1e-20 * abs(det(start))
        assert abs(complex(root) - p) < 1e-11 * abs(p)


@pytest.mark.parametrize("name", ["beam_viscous", "all_heavy_tip", "three_damped"])
def test_damped_poles_agree_with_finite_elements_converging(name):
    system = DAMPED[name]
    exact = ExactModel(system).poles(6)
    errs = [np.abs(FiniteElementModel(system, e).poles(6) / exact - 1).max() for e in (8, 16, 32)]
    assert errs[0] > errs[1] > errs[2] and errs[2] < 3e-5, errs


def test_damped_certificate_is_complete_and_fails_when_a_pole_is_left_out():
    model = ExactModel(DAMPED["all_heavy_tip"])
    p = model.poles(8)
    cert = model.pole_certificate(8)
    inside = cert.poles
    assert cert.count.zeros == int(np.sum(np.where(inside.imag > 0, 2, 1))) + 1  # + rigid 0
    damping = model._damping
    assert damping is not None

    def logf(z):
        d = damping.characteristic(z)
        return np.log(d[1]) + d[2]

    with pytest.raises(CertificationError, match="counts"):
        certify_disk(logf, np.delete(inside, 3), 6, 1)
    assert np.array_equal(p, inside[:8])


def test_natural_frequencies_of_a_damped_system_say_they_are_undamped():
    with pytest.warns(DampedSystemWarning, match="undamped"):
        w = ExactModel(DAMPED["kelvin_voigt"]).natural_frequencies(3)
    np.testing.assert_array_equal(w, ExactModel(PAPER).natural_frequencies(3))


def test_kelvin_voigt_poles_stop_at_the_accumulation_radius():
    model = ExactModel(PAPER.replace(kelvin_voigt=1e-3))
    with pytest.raises(ValueError, match="1/τ"):
        model.poles(40)


# ---------------------------------------------------------------------- several appendages
FOUR = PAPER.replace(appendages=4)


def test_four_appendages_hub_transfer_matches_assembled_finite_elements():
    exact = ExactModel(FOUR)
    s = np.array([0.5 + 3j, 2 + 40j, -1 + 120j])
    errs = [
        np.abs(FiniteElementModel(FOUR, e).hub_angle(s) / exact.hub_angle(s) - 1).max()
        for e in (8, 16, 32)
    ]
    assert errs[0] > errs[1] > errs[2] and errs[2] < 1e-6, errs
    # and the mpmath reference, which adds four root loads to the hub
    for z in s:
        assert abs(exact.hub_angle(z) / damped_bvp_mp(FOUR, z)[0] - 1) < 1e-12


def test_four_appendages_frequencies_are_both_families_with_multiplicity():
    exact = ExactModel(FOUR)
    w = exact.natural_frequencies(12)
    fe = FiniteElementModel(FOUR, 24).natural_frequencies(12)
    np.testing.assert_allclose(w, fe, rtol=1e-5)
    one = ExactModel(PAPER.replace(hub_inertia=PAPER.hub_inertia / 4))
    clamped = ExactModel(PAPER).natural_frequencies(3, "clamped")
    coupled = one.natural_frequencies(3)
    expected = np.sort(np.concatenate([coupled, np.repeat(clamped, 3)]))
    np.testing.assert_allclose(w, expected, rtol=1e-14)
    fam = exact.mode_shapes(12, [4.0]).family
    assert fam.count("hub-still") == 9 and fam.count("coupled") == 3
    assert exact.mode_count(w[-1] * (1 + 1e-9)) == 12 and exact.mode_count(w[-1] * (1 - 1e-9)) == 11


def test_hub_still_family_is_uncontrollable_and_unobservable_in_the_hub():
    exact = ExactModel(FOUR)
    ss = exact.state_space(("hub", "tip"), n_modes=12)
    mm = exact.modal_model(12)
    still = np.array([f == "hub-still" for f in mm.family])
    n = 13
    b = ss.B[n:, 0][1:]
    assert np.all(b[still] == 0) and np.all(b[~still] != 0)
    assert np.all(ss.C[0, 1:n][still] == 0)
    assert np.any(ss.C[1, 1:n][still] != 0)  # appendage 1's tip sees the first of each group
    # the finite-element model (all four appendages assembled) has no resonance there
    w_still = ExactModel(PAPER).natural_frequencies(1, "clamped")[0]
    fe = FiniteElementModel(FOUR, 24)
    g = fe.hub_angle(1j * w_still * np.array([0.999, 1.0, 1.001]))
    # no pole at the hub-still frequency: θ/u is finite there, and in fact passes through the
    # zero it has as the clamped-hub frequency of the coupled family
    assert np.all(np.isfinite(g)) and abs(g[1]) < 1e-4 * abs(g[0])


def test_closed_loop_on_damped_and_four_appendage_plants_matches_finite_elements():
    for system in (DAMPED["all_heavy_tip"], FOUR.replace(kelvin_voigt=1e-4)):
        law = PD(kp=20.0, kd=30.0)
        exact = closed_loop(ExactModel(system), law).poles(8)
        fe = closed_loop(FiniteElementModel(system, 30), law).poles(8)
        assert np.abs(fe / exact - 1).max() < 1e-4


# ---------------------------------------------------------------------- time responses
def test_damped_slew_matches_finite_elements_and_their_matrix_exponential():
    system = DAMPED["beam_viscous"]
    slew = BangBang(amplitude=4 * system.total_inertia / 100, duration=10.0)
    t = np.linspace(0.0, 20.0, 201)
    outs = ("hub", "tip")
    exact = ExactModel(system).forced_response(t, slew, outs)
    fe_model = FiniteElementModel(system, 12)
    fe = fe_model.forced_response(t, slew, outs)
    for k in outs:
        assert np.abs(exact[k] - fe[k]).max() < 1e-6 * np.abs(exact[k]).max()
    # the same finite-element model stepped by scipy.linalg.expm (independent of the residue
    # sum): the torque is constant on every step of the grid (switches at 5 and 10 s)
    M = fe_model.mass_matrix.toarray()
    K = fe_model.stiffness_matrix.toarray()
    C = fe_model.damping_matrix.toarray()
    Minv = np.linalg.inv(M)
    n = M.shape[0]
    aug = np.zeros((2 * n + 1, 2 * n + 1))
    aug[:n, n : 2 * n] = np.eye(n)
    aug[n : 2 * n, :n] = -Minv @ K
    aug[n : 2 * n, n : 2 * n] = -Minv @ C
    aug[n : 2 * n, -1] = Minv[:, 0]
    step = expm(aug * (t[1] - t[0]))
    z = np.zeros(2 * n + 1)
    hub = [0.0]
    for k in range(t.size - 1):
        z[-1] = slew(np.array([0.5 * (t[k] + t[k + 1])]))[0]
        z = step @ z
        hub.append(z[0])
    assert np.abs(np.array(hub) - fe["hub"]).max() < 1e-9
    # rest-to-rest: no external torque, so the structure settles at the sized angle
    assert abs(exact["hub"][-1] - 1.0) < 1e-3
    assert abs(ExactModel(system).forced_response([200.0], slew)["hub"][0] - 1.0) < 1e-9


def test_bad_damping_and_appendage_inputs_name_the_field():
    for field, bad in [
        ("kelvin_voigt", -1e-4),
        ("beam_viscous", float("nan")),
        ("hub_viscous", -2),
    ]:
        with pytest.raises(ValueError, match=field):
            PAPER.replace(**{field: bad})
    for bad in (0, 2.5, True, "4", 65):
        with pytest.raises(ValueError, match="appendages"):
            PAPER.replace(appendages=bad)
    data = dataclasses.asdict(FOUR.replace(kelvin_voigt=1e-4))
    assert HubBeam.from_dict(data) == FOUR.replace(kelvin_voigt=1e-4)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        ExactModel(FOUR).natural_frequencies(2)  # undamped: no warning


def test_cli_modes_of_a_damped_system_lists_its_poles(tmp_path):
    import json
    import subprocess
    import sys
    from pathlib import Path

    system = DAMPED["all_heavy_tip"]
    f = tmp_path / "damped.toml"
    fields = {k: v for k, v in dataclasses.asdict(system).items() if k not in ("name", "units")}
    f.write_text("\n".join(f"{k} = {v!r}" for k, v in fields.items()) + "\n")
    exe = str(Path(sys.executable).with_name("flexhub"))
    proc = subprocess.run(
        [exe, "modes", "--system", str(f), "--n", "4", "--json"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout)
    p = np.array(out["poles_real"]) + 1j * np.array(out["poles_imag"])
    np.testing.assert_allclose(p, ExactModel(system).poles(4), rtol=1e-14)
    np.testing.assert_allclose(out["damping_ratios"], -p.real / np.abs(p), rtol=1e-14)
