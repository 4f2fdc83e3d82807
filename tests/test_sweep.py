"""Design sweeps, sensitivities and uncertainty against one-system computations."""

import json
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor

import numpy as np
import pytest

from flexhub import PD, ExactModel, HubBeam, frequency_sensitivities, sweep, uncertainty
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
    c = np.array([-1, 9, -45, 0, 45, -9, 1]) / 60.0
    for j, field in enumerate(SMOOTH):
        v = getattr(system, field)
        h = 1e-3 * v

        def w(d, field=field, v=v):
            return ExactModel(system.replace(**{field: v + d})).natural_frequencies(4)

        fd = sum(ck * w(k * h) for ck, k in zip(c, range(-3, 4), strict=True) if ck) / h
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
