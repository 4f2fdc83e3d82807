"""Design sweeps, sensitivities and uncertainty against one-system computations."""

import json
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor

import numpy as np
import pytest

from flexhub import (
    PD,
    ExactModel,
    HubBeam,
    closed_loop_sensitivities,
    frequency_sensitivities,
    sweep,
    uncertainty,
)
from flexhub.studies.sweep import SMOOTH

xr = pytest.importorskip("xarray")
P = HubBeam.paper()
GRID = {"tip_mass": np.linspace(0.0, 1.0, 5), "length": np.linspace(2.0, 8.0, 4)}


def test_vectorised_frequencies_equal_one_system_at_a_time():
    ds = sweep(P, GRID, quantities=["omega", "omega_clamped"], n_modes=6)
    assert ds["omega"].dims == ("tip_mass", "length", "mode")
    for i, m in enumerate(GRID["tip_mass"]):
        for j, L in enumerate(GRID["length"]):
            model = ExactModel(P.replace(tip_mass=m, length=L))
            np.testing.assert_allclose(ds["omega"][i, j], model.natural_frequencies(6), rtol=1e-14)
            np.testing.assert_allclose(
                ds["omega_clamped"][i, j], model.natural_frequencies(6, "clamped"), rtol=1e-14
            )


def test_points_poles_and_closed_loop_quantities():
    pts = [{"kelvin_voigt": 1e-4}, {"beam_viscous": 0.02, "hub_viscous": 0.5}]
    ds = sweep(
        P,
        points=pts,
        quantities=["poles", "closed_loop_poles", "phase_margin_deg"],
        n_modes=4,
        controller=PD(20.0, 30.0),
    )
    for k, p in enumerate(pts):
        model = ExactModel(P.replace(**p))
        np.testing.assert_allclose(ds["poles"][k], model.poles(4), rtol=1e-12)
        loop = model.closed_loop(PD(20.0, 30.0))
        np.testing.assert_allclose(ds["closed_loop_poles"][k], loop.poles(4), rtol=1e-12)
        assert abs(float(ds["phase_margin_deg"][k]) - loop.margins().phase_margin) < 1e-9
    assert ds["kelvin_voigt"].dims == ("point",)


@pytest.mark.parametrize("pool", [ThreadPoolExecutor, ProcessPoolExecutor])
def test_executors_give_the_serial_numbers(pool):
    grid = {"tip_mass": [0.0, 0.2, 0.4], "appendages": [1, 2]}  # several appendages: per system
    serial = sweep(P, grid, quantities=["omega", "poles"], n_modes=3)
    with pool(max_workers=2) as ex:
        par = sweep(P, grid, quantities=["omega", "poles"], n_modes=3, executor=ex, chunk=2)
    xr.testing.assert_equal(serial, par)


def test_a_local_dask_cluster_gives_the_serial_numbers():
    distributed = pytest.importorskip("distributed")
    grid = {"tip_mass": [0.0, 0.3], "hub_viscous": [0.0, 1.0]}
    serial = sweep(P, grid, quantities=["poles"], n_modes=3)
    with (
        distributed.LocalCluster(
            n_workers=2, threads_per_worker=1, dashboard_address=None, processes=True
        ) as cluster,
        distributed.Client(cluster) as c,
    ):
        par = sweep(P, grid, quantities=["poles"], n_modes=3, executor=c.get_executor(), chunk=1)
    xr.testing.assert_equal(serial, par)


def _stencil(fn, v, h, forward):
    """Sixth-order central or fourth-order forward difference of fn at v (independent route)."""
    if forward:
        c, ks = np.array([-25.0, 48.0, -36.0, 16.0, -3.0]) / 12.0, range(5)
    else:
        c, ks = np.array([-1, 9, -45, 0, 45, -9, 1]) / 60.0, range(-3, 4)
    return sum(ck * fn(v + k * h) for ck, k in zip(c, ks, strict=True) if ck) / h


@pytest.mark.parametrize("seed", range(5))
def test_sensitivities_match_sixth_order_finite_differences(seed):
    """Implicit differentiation against re-solved frequencies (independent), 1e-8 of the peak."""
    rng = np.random.default_rng(seed)
    system = P.replace(
        tip_mass=rng.uniform(0, 1),
        hub_radius=rng.uniform(0.1, 2),
        length=rng.uniform(2, 8),
        tip_inertia=rng.uniform(0, 0.05),
        hub_inertia=rng.uniform(1, 20),
    )
    sens = frequency_sensitivities(system, 4)
    for j, field in enumerate(SMOOTH):
        v = getattr(system, field)

        def w(x, field=field):
            return ExactModel(system.replace(**{field: x})).natural_frequencies(4)

        fd = _stencil(w, v, 1e-3 * v, forward=False)
        assert np.abs(sens[:, j] - fd).max() < 1e-8 * np.abs(fd).max(), field


def test_clamped_sensitivity_to_the_hub_inertia_is_zero():
    clamped = frequency_sensitivities(P, 3, "clamped")
    assert np.all(clamped[:, SMOOTH.index("hub_inertia")] == 0)  # a clamped hub cannot feel it


def test_uncertainty_monte_carlo_agrees_with_the_first_order_estimate():
    ds = uncertainty(
        P,
        {"tip_mass": ("normal", 0.1569, 0.005), "length": ("uniform", 3.98, 4.02)},
        n_samples=400,
        n_modes=3,
        seed=1,
    )
    mc, lin = ds["mc_std"].values, ds["linear_std"].values
    assert np.all(np.abs(mc / lin - 1) < 0.15)  # MC error of a std from 400 samples ≈ 3.5 %
    np.testing.assert_allclose(ds["mc_mean"], ds["linear_mean"], rtol=1e-3)


def test_exports_csv_netcdf_json(tmp_path):
    ds = sweep(P, GRID, quantities=["omega"], n_modes=2)
    ds.to_dataframe().to_csv(tmp_path / "s.csv")
    assert (tmp_path / "s.csv").read_text().startswith("tip_mass,length,mode,omega")
    ds.to_netcdf(tmp_path / "s.nc", engine="scipy")
    back = xr.open_dataset(tmp_path / "s.nc", engine="scipy")
    np.testing.assert_array_equal(back["omega"], ds["omega"])
    json.dumps(ds.to_dict(data="list"))


def test_bad_sweeps_say_why():
    with pytest.raises(ValueError, match="cannot vary 'colour'"):
        sweep(P, {"colour": [1, 2]})
    with pytest.raises(ValueError, match="unknown quantity"):
        sweep(P, {"tip_mass": [0.1]}, quantities=["speed"])
    with pytest.raises(ValueError, match="needs a controller"):
        sweep(P, {"tip_mass": [0.1]}, quantities=["closed_loop_poles"])
    with pytest.raises(ValueError, match="exactly one"):
        sweep(P)
    with pytest.raises(ValueError, match="tip_mass"):
        sweep(P, {"tip_mass": [-1.0]})


def test_cli_sweep_csv_json_netcdf_plot_and_errors(tmp_path):
    import subprocess
    import sys
    from pathlib import Path

    exe = str(Path(sys.executable).with_name("flexhub"))

    def run(*a):
        return subprocess.run([exe, "sweep", *a], capture_output=True, text=True, timeout=300)

    proc = run(
        "--vary",
        "tip_mass=0:1:3",
        "--vary",
        "length=2:8:2",
        "--quantity",
        "omega1",
        "--quantity",
        "omega2",
        "--json",
    )
    assert proc.returncode == 0, proc.stderr
    rows = json.loads(proc.stdout)["rows"]
    assert len(rows) == 6
    m, L, w1, w2 = rows[3]
    ref = ExactModel(P.replace(tip_mass=m, length=L)).natural_frequencies(2)
    np.testing.assert_allclose([w1, w2], ref, rtol=1e-14)
    out = run(
        "--vary",
        "tip_mass=0,0.5",
        "--quantity",
        "phase_margin_deg",
        "--kp",
        "20",
        "--kd",
        "30",
        "--csv",
        str(tmp_path / "s.csv"),
        "--netcdf",
        str(tmp_path / "s.nc"),
        "--plot",
        str(tmp_path / "s.png"),
        "--quiet",
    )
    assert out.returncode == 0, out.stderr
    assert (tmp_path / "s.png").stat().st_size > 1000
    back = xr.open_dataset(tmp_path / "s.nc", engine="scipy")
    assert back["phase_margin_deg"].shape == (2,)
    for bad, phrase in [
        (("--vary", "colour=1:2:3"), "cannot vary"),
        (("--vary", "tip_mass=0:1:3", "--quantity", "speed"), "--quantity"),
        (("--vary", "tip_mass=0:1:3", "--quantity", "cl_zeta1"), "--kp"),
        (("--vary", "tip_mass=a:b:3"), "not numbers"),
        ((), "--vary"),
    ]:
        proc = run(*bad)
        assert proc.returncode == 2 and phrase in proc.stderr and proc.stderr.count("\n") == 1


def test_slew_quantities_equal_the_single_system_response():
    from flexhub import rest_to_rest

    ds = sweep(
        P,
        {"tip_mass": [0.0, 0.3]},
        quantities=["slew_peak_root_moment", "slew_residual_energy"],
        slew=("bang-bang", 1.0, 10.0),
    )
    for k, m in enumerate([0.0, 0.3]):
        sy = P.replace(tip_mass=m)
        t = np.linspace(0.0, 15.0, 1501)
        r = ExactModel(sy).forced_response(
            t, rest_to_rest("bang-bang", 1.0, 10.0, sy.total_inertia), ("moment@0",)
        )
        assert float(ds["slew_peak_root_moment"][k]) == np.max(np.abs(r["moment@0"]))
        assert float(ds["slew_residual_energy"][k]) == r.residual_energy
    with pytest.raises(ValueError, match="needs slew"):
        sweep(P, {"tip_mass": [0.0]}, quantities=["slew_peak_root_moment"])


@pytest.mark.parametrize("seed", range(5))
def test_closed_loop_pole_sensitivities_match_re_solved_poles(seed):
    """Implicit differentiation of F against differences of certified poles, 1e-8 of the peak."""
    rng = np.random.default_rng(100 + seed)
    system = P.replace(
        tip_mass=rng.uniform(0.05, 1),
        hub_radius=rng.uniform(0.1, 2),
        length=rng.uniform(3, 6),
        tip_inertia=rng.uniform(0.001, 0.05),
        hub_inertia=rng.uniform(4, 20),
    )
    law = PD(rng.uniform(5, 30), rng.uniform(10, 40))
    fields = SMOOTH[1:] if seed else SMOOTH  # the smooth set, in full on one system
    poles, sens = closed_loop_sensitivities(system, law, 3, fields=fields)
    for j, field in enumerate(fields):
        v = getattr(system, field)

        def s_of(x, field=field):
            return ExactModel(system.replace(**{field: x})).closed_loop(law).poles(3)

        fd = _stencil(s_of, v, 1e-3 * v, forward=False)
        assert np.abs(sens[:, j] - fd).max() < 1e-8 * np.abs(fd).max(), field
    np.testing.assert_allclose(poles, ExactModel(system).closed_loop(law).poles(3), rtol=1e-14)


def test_closed_loop_sensitivities_to_damping_from_an_undamped_plant():
    """At zero damping the step is one-sided; reference: re-solved poles, a 10x smaller step."""
    law = PD(20.0, 30.0)
    fields = ("kelvin_voigt", "beam_viscous", "hub_viscous")
    poles, sens = closed_loop_sensitivities(P, law, 3, fields=fields)
    steps = (1e-5 / np.abs(poles).max(), 1e-5 * P.linear_density * P.frequency_scale, 1e-4)
    for j, (field, h) in enumerate(zip(fields, steps, strict=True)):

        def s_of(x, field=field):
            return ExactModel(P.replace(**{field: x})).closed_loop(law).poles(3)

        fd = _stencil(s_of, 0.0, h, forward=True)
        assert np.abs(sens[:, j] - fd).max() < 1e-6 * np.abs(fd).max(), field
        assert np.all(fd.real < 0)  # damping moves every closed-loop pole to the left


def test_a_zero_gain_pole_at_the_origin_has_zero_sensitivity_and_bad_fields_say_why():
    poles, sens = closed_loop_sensitivities(P, PD(0.0, 10.0), 2, fields=("tip_mass",))
    assert poles[0] == 0 and sens[0, 0] == 0
    with pytest.raises(ValueError, match="field 'appendages' must be one of"):
        closed_loop_sensitivities(P, PD(1.0, 1.0), 2, fields=("appendages",))


def test_uncertainty_of_the_closed_loop_damping():
    law = PD(20.0, 30.0)
    ds = uncertainty(
        P,
        {"tip_mass": ("normal", 0.1569, 0.01), "hub_viscous": ("uniform", 0.0, 0.2)},
        n_samples=120,
        n_modes=3,
        seed=2,
        quantity="closed_loop_damping",
        controller=law,
    )
    assert ds["closed_loop_damping"].dims == ("point", "mode")
    k = 7
    one = ExactModel(
        P.replace(tip_mass=float(ds["tip_mass"][k]), hub_viscous=float(ds["hub_viscous"][k]))
    )
    zeta = one.closed_loop(law).damping(3).damping_ratio
    np.testing.assert_allclose(ds["closed_loop_damping"][k], zeta, rtol=1e-12)
    mc, lin = ds["mc_std"].values, ds["linear_std"].values
    assert np.all(np.abs(mc / lin - 1) < 0.2)  # MC error of a std from 120 samples ≈ 6.5 %
    with pytest.raises(ValueError, match="needs a controller"):
        uncertainty(P, {"tip_mass": ("normal", 0.15, 0.01)}, quantity="closed_loop_damping")


def test_cli_sweep_slew_quantities(tmp_path):
    import subprocess
    import sys
    from pathlib import Path

    from flexhub import rest_to_rest

    exe = str(Path(sys.executable).with_name("flexhub"))
    args = ["--vary", "tip_mass=0.1,0.3", "--quantity", "slew_peak_root_moment"]
    proc = subprocess.run(
        [
            exe,
            "sweep",
            *args,
            "--angle",
            "0.5",
            "--duration",
            "8",
            "--profile",
            "versine",
            "--json",
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    m, peak = json.loads(proc.stdout)["rows"][1]
    system = P.replace(tip_mass=m)
    t = np.linspace(0.0, 12.0, 1501)
    torque = rest_to_rest("versine", 0.5, 8.0, system.total_inertia)
    r = ExactModel(system).forced_response(t, torque, ("moment@0",))
    assert abs(peak - np.max(np.abs(r["moment@0"]))) <= 1e-12 * peak
    bad = subprocess.run([exe, "sweep", *args], capture_output=True, text=True, timeout=300)
    assert bad.returncode == 2 and "--angle" in bad.stderr and bad.stderr.count("\n") == 1
