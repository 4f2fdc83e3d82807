"""The installed ``flexhub`` entry point: commands, JSON contracts, errors, the paper job."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from flexhub import AssumedModesModel, ExactModel, FiniteElementModel, HubBeam

EXE = Path(sys.executable).with_name("flexhub")


def run(*args, check=True):
    proc = subprocess.run([str(EXE), *args], capture_output=True, text=True, timeout=300)
    if check:
        assert proc.returncode == 0, proc.stderr
    return proc


def test_entry_point_is_installed():
    assert EXE.exists()
    assert run("--version").stdout.startswith("flexhub ")


def test_modes_json_contract():
    out = json.loads(run("modes", "--n", "5", "--json").stdout)
    np.testing.assert_allclose(
        out["natural_frequencies"], ExactModel().natural_frequencies(5), rtol=1e-15
    )
    out = json.loads(
        run(
            "modes", "--n", "3", "--hub", "clamped", "--method", "fem", "--size", "12", "--json"
        ).stdout
    )
    want = FiniteElementModel(HubBeam.paper(), 12).natural_frequencies(3, hub="clamped")
    np.testing.assert_allclose(out["natural_frequencies"], want, rtol=1e-12)
    text = run("modes", "--n", "2").stdout
    assert "rad/s" in text and "Hz" in text


def test_frf_json_and_csv(tmp_path):
    out = json.loads(run("frf", "--omega", "1,7.5,30", "--output", "hub", "--json").stdout)
    g = ExactModel().hub_angle(1j * np.array([1, 7.5, 30]))
    assert out["omega"] == [1.0, 7.5, 30.0]
    np.testing.assert_allclose(np.array(out["real"]) + 1j * np.array(out["imag"]), g, rtol=1e-14)
    csv = tmp_path / "frf.csv"
    png = tmp_path / "frf.png"
    run(
        "frf",
        "--omega-min",
        "1",
        "--omega-max",
        "100",
        "--num",
        "50",
        "--output",
        "x=2.0",
        "--method",
        "assumed-modes",
        "--csv",
        str(csv),
        "--plot",
        str(png),
    )
    data = np.loadtxt(csv, delimiter=",", skiprows=1)
    assert data.shape == (50, 5)
    want = AssumedModesModel(HubBeam.paper(), 20).deflection(1j * data[:, 0], 2.0)
    np.testing.assert_allclose(data[:, 3] + 1j * data[:, 4], want, rtol=1e-12)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_system_and_compare(tmp_path):
    f = tmp_path / "sat.toml"
    f.write_text(
        "hub_inertia = 5.0\nhub_radius = 0.3\nlength = 2.0\nlinear_density = 2.7\n"
        "youngs_modulus = 70e9\narea_moment = 8.3e-10\ntip_mass = 0.5\n"
    )
    out = json.loads(run("system", "--system", str(f), "--json").stdout)
    s = HubBeam.from_toml(f)
    assert out["total_inertia"] == pytest.approx(s.total_inertia, rel=1e-15)
    out = json.loads(
        run("compare", "--system", str(f), "--sizes", "4,8", "--n", "3", "--json").stdout
    )
    assert len(out["rows"]) == 2 * 2 * 3
    np.testing.assert_allclose(out["exact_rad_s"], ExactModel(s).natural_frequencies(3))
    assert "relative error" in run("compare", "--sizes", "4,8", "--n", "2").stdout


@pytest.mark.parametrize(
    ("args", "phrase"),
    [
        (["modes", "--n", "0"], "--n"),
        (["modes", "--method", "spectral"], "--method"),
        (["modes", "--hub", "pinned"], "--hub"),
        (["frf", "--output", "x=9"], "[0, 4]"),
        (["frf", "--omega-min", "10", "--omega-max", "1"], "--omega-min"),
        (["frf", "--omega", "1,a"], "--omega"),
        (["compare", "--sizes", "0,4"], "--sizes"),
        (["system", "--system", "/no/such/file.toml"], "does not exist"),
        (["nonsense"], "invalid choice"),
    ],
)
def test_bad_input_exits_2_with_one_line(args, phrase):
    proc = run(*args, check=False)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and phrase in lines[0], proc.stderr
    assert "Traceback" not in proc.stderr


@pytest.mark.parametrize(
    ("content", "phrase"),
    [
        ("length = = 1", "not valid TOML"),
        (
            "hub_inertia = 8.0\nhub_radius = 1\nlength = -4\nlinear_density = 0.02\n"
            "youngs_modulus = 1e9\narea_moment = 1e-7\n",
            "length",
        ),
        (
            "hub_inertia = 8.0\nhub_radius = 1\nlength = 4\nlinear_density = 0.02\n"
            "youngs_modulus = 1e9\narea_moment = 1e-7\ncolour = 'red'\n",
            "colour",
        ),
    ],
)
def test_bad_system_files(tmp_path, content, phrase):
    f = tmp_path / "s.toml"
    f.write_text(content)
    proc = run("modes", "--system", str(f), check=False)
    assert proc.returncode == 2 and phrase in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1


def test_failed_run_leaves_files_alone(tmp_path):
    good = tmp_path / "frf.csv"
    good.write_text("good\n")
    proc = run("frf", "--output", "x=99", "--csv", str(good), check=False)
    assert proc.returncode == 2 and good.read_text() == "good\n"
    proc = run("frf", "--output", "moment@-1", "--csv", str(tmp_path / "new.csv"), check=False)
    assert proc.returncode == 2 and not (tmp_path / "new.csv").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["frf.csv"]


@pytest.fixture(scope="module")
def paper_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("paper") / "out"
    proc = run("paper", "--out", str(out))
    assert "Table 2" in proc.stderr  # progress on stderr
    return out


EXPECTED = [
    "report.md",
    "report.html",
    "results.json",
    "claims.json",
    "table2.csv",
    "table2.json",
    "clamped_frequencies.csv",
    "clamped_frequencies.json",
    "convergence.csv",
    "convergence.json",
    "frf_mode1.csv",
    "frf_mode2.csv",
    "frf_modes3to6.csv",
    "z3_real.csv",
    "z3_jw.csv",
    "fundamental_jw.csv",
    "fig2_z3.png",
    "fig2_z3_jw.png",
    "fig3_error.png",
    "fig_fundamental_jw.png",
    "fig4_mode1.png",
    "fig5_mode2.png",
    "fig6_modes3to6.png",
    "fig_convergence.png",
]


def test_paper_writes_every_file(paper_dir):
    names = {p.name for p in paper_dir.iterdir()}
    assert set(EXPECTED) <= names
    assert not any(n.startswith(".") for n in names)
    html = (paper_dir / "report.html").read_text()
    assert html.count("data:image/png;base64,") == 8  # self-contained
    md = (paper_dir / "report.md").read_text()
    for png in (n for n in EXPECTED if n.endswith(".png")):
        assert f"({png})" in md


def test_paper_data_agree_with_the_library(paper_dir):
    system = HubBeam.paper()
    table = json.loads((paper_dir / "table2.json").read_text())
    exact = ExactModel(system).natural_frequencies(6)
    am = AssumedModesModel(system, 20).natural_frequencies(6)
    np.testing.assert_allclose([r["exact"] for r in table], exact, rtol=1e-15)
    np.testing.assert_allclose([r["assumed_modes_20"] for r in table], am, rtol=1e-12)
    assert [r["seed_table2"] for r in table] == [
        5.531,
        51.7566,
        156.6555,
        306.0268,
        497.9744,
        751.0886,
    ]
    clamped = json.loads((paper_dir / "clamped_frequencies.json").read_text())
    np.testing.assert_allclose(clamped, ExactModel(system).natural_frequencies(6, hub="clamped"))
    frf = np.loadtxt(paper_dir / "frf_mode2.csv", delimiter=",", skiprows=1)
    g = ExactModel(system).deflection(1j * frf[:, 0], system.length)
    np.testing.assert_allclose(frf[:, 1] + 1j * frf[:, 2], g, rtol=1e-12)
    z3 = np.loadtxt(paper_dir / "z3_real.csv", delimiter=",", skiprows=1)
    assert np.max(np.abs(z3[:, 1] - z3[:, 3])) < 1e-12
    claims = json.loads((paper_dir / "claims.json").read_text())
    first = next(c for c in claims if "first mode" in c["quote"])
    assert first["holds"] is False  # 20 assumed modes capture mode 1 to ~6e-6
    md = (paper_dir / "report.md").read_text()
    assert f"{exact[0]:.6g}" in md and "does not hold" in md
    assert "this is not Table 1's system" not in md


def test_no_truncation_verdict_fails_when_the_exact_values_are_off():
    """The last claim's verdict is computed: finite elements must keep converging to the
    exact frequencies at their h^4 rate. Exact values off by 1e-9 (relative) make that
    fall stop, or flip the sign, at the finest size, and the verdict turns."""
    import dataclasses

    from flexhub.exact.gss import GSS
    from flexhub.report import paper

    res = paper.compute()
    assert res.claims[4].holds is True
    fe = res.convergence["fem"]
    for delta in (1e-9, -1e-9):
        off = dataclasses.replace(fe, exact=fe.exact * (1 + delta))
        bad = dataclasses.replace(res, convergence={**res.convergence, "fem": off})
        assert paper._claims(bad, GSS(res.system))[4].holds is False, delta
    # a thousandth of the finest error is not enough to turn it
    tiny = dataclasses.replace(fe, exact=fe.exact * (1 + 1e-3 * np.min(fe.errors[-1])))
    ok = dataclasses.replace(res, convergence={**res.convergence, "fem": tiny})
    assert paper._claims(ok, GSS(res.system))[4].holds is True
    # models of one system and another system: refused, naming the parameter
    with pytest.raises(ValueError, match="system must be the models' system"):
        paper.compute(res.system.replace(tip_mass=0.0), models=paper.paper_models())


def test_paper_json_is_results_json(tmp_path):
    proc = run("paper", "--out", str(tmp_path / "p"), "--quiet", "--json")
    assert proc.stderr == ""
    data = json.loads(proc.stdout)
    assert data == json.loads((tmp_path / "p" / "results.json").read_text())
    assert len(data["table2"]) == 6


def test_paper_on_another_system_says_so(tmp_path):
    f = tmp_path / "s.toml"
    f.write_text(
        "hub_inertia = 5.0\nhub_radius = 0.3\nlength = 2.0\nlinear_density = 2.7\n"
        "youngs_modulus = 70e9\narea_moment = 8.3e-10\ntip_mass = 0.5\n"
    )
    run("paper", "--system", str(f), "--out", str(tmp_path / "p"), "--quiet")
    md = (tmp_path / "p" / "report.md").read_text()
    assert "this is not Table 1's system" in md
    table = json.loads((tmp_path / "p" / "table2.json").read_text())
    np.testing.assert_allclose(
        [r["exact"] for r in table], ExactModel(HubBeam.from_toml(f)).natural_frequencies(6)
    )


def test_paper_refuses_a_file_as_output(tmp_path):
    f = tmp_path / "x"
    f.write_text("keep")
    proc = run("paper", "--out", str(f), "--quiet", check=False)
    assert proc.returncode == 2 and f.read_text() == "keep"
    assert proc.stderr.count("\n") == 1


def test_failed_report_write_changes_nothing(tmp_path, monkeypatch):
    from flexhub import plotting
    from flexhub.report import write
    from flexhub.report.paper import compute

    out = tmp_path / "out"
    out.mkdir()
    (out / "report.md").write_text("good report")
    res = compute()
    calls = []
    real_save = plotting.save

    def failing_save(fig, path):
        calls.append(path)
        if len(calls) == 3:
            raise OSError(28, "No space left on device")
        real_save(fig, path)

    monkeypatch.setattr(plotting, "save", failing_save)
    with pytest.raises(OSError):
        write.write_report(res, out, processes=1)  # serial: the calls are counted here
    assert len(calls) == 3
    assert [p.name for p in tmp_path.iterdir()] == ["out"]  # no staging folder left behind
    assert [p.name for p in out.iterdir()] == ["report.md"]
    assert (out / "report.md").read_text() == "good report"


def test_reproduce_writes_the_files_of_compute_then_write_report(tmp_path, paper_dir):
    """The CLI's pipeline (Figs. 4-6 drawn in a child while the rest is computed) changes
    no byte: against the plain serial route, computed and written one after the other."""
    from flexhub.report.paper import compute
    from flexhub.report.write import write_report

    ref = write_report(compute(), tmp_path / "serial", processes=1)
    names = sorted(p.name for p in ref.iterdir())
    assert names == sorted(p.name for p in paper_dir.iterdir())
    for name in names:
        assert (ref / name).read_bytes() == (paper_dir / name).read_bytes(), name


def test_a_failure_while_the_child_draws_leaves_nothing(tmp_path, monkeypatch):
    import os

    from flexhub.report import write

    def full_disk(*args, **kwargs):
        raise OSError(28, "No space left on device (while the child draws)")

    monkeypatch.setattr(write, "compute", full_disk)
    forked = []
    real_fork = os.fork

    def fork():
        pid = real_fork()
        forked.append(pid)
        return pid

    monkeypatch.setattr(os, "fork", fork)
    with pytest.raises(OSError, match="while the child draws"):
        write.reproduce(tmp_path / "out", processes=2)
    assert len(forked) == 1  # the child had started on Figs. 4-6
    assert list(tmp_path.iterdir()) == []  # no target, no staging folder
    with pytest.raises(ChildProcessError):  # killed and reaped: no zombie left
        os.waitpid(forked[0], os.WNOHANG)


def test_loop_prints_poles_verdict_and_margins():
    out = json.loads(run("loop", "--kp", "13.048", "--kd", "18.27", "--n", "6", "--json").stdout)
    loop = ExactModel().closed_loop(__import__("flexhub").PD(13.048, 18.27))
    p = loop.poles(6)
    got = np.array([r["real"] + 1j * r["imag"] for r in out["poles"]])
    np.testing.assert_allclose(got, p, rtol=1e-14)
    assert out["stability"]["stable"] is True and out["stability"]["tail_proven"] is True
    assert out["margins"]["phase_margin"] == pytest.approx(loop.margins().phase_margin)
    assert out["margins"]["gain_margin"] is None  # infinite: valid JSON, not Infinity
    assert out["certificate"]["zeros_inside"] >= 12
    text = run("loop", "--kp", "500", "--kd", "100", "--n", "3").stdout
    assert "certified complete" in text and "phase margin" in text and "zeta" in text


def test_loop_plot(tmp_path):
    png = tmp_path / "loop.png"
    run("loop", "--kp", "13", "--kd", "18", "--n", "4", "--plot", str(png))
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize(
    ("args", "phrase"),
    [
        (["loop", "--kp", "1"], "--kd"),
        (["loop", "--kp", "nan", "--kd", "1"], "--kp"),
        (["loop", "--kp", "1", "--kd", "1", "--sensor", "strain@2"], "not understood"),
        (["loop", "--kp", "1", "--kd", "1", "--n", "0"], "--n"),
    ],
)
def test_loop_bad_input_exits_2_with_one_line(args, phrase):
    proc = run(*args, check=False)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and phrase in lines[0], proc.stderr


def test_slew_json_csv_and_plot(tmp_path):
    import flexhub

    out = json.loads(run("slew", "--angle", "1", "--duration", "10", "--num", "7", "--json").stdout)
    P = HubBeam.paper()
    prof = flexhub.rest_to_rest("bang-bang", 1.0, 10.0, P.total_inertia)
    want = ExactModel(P).forced_response(out["t_s"], prof, ("hub", "tip", "moment@0"))
    np.testing.assert_allclose(out["outputs"]["hub"], want["hub"], rtol=1e-13, atol=1e-15)
    np.testing.assert_allclose(out["outputs"]["tip"], want["tip"], rtol=1e-12, atol=1e-15)
    assert out["units"]["hub"] == "rad" and out["residual_energy"] > 0
    csv, png = tmp_path / "slew.csv", tmp_path / "slew.png"
    run(
        "slew",
        "--angle",
        "0.5",
        "--duration",
        "8",
        "--profile",
        "versine",
        "--num",
        "11",
        "--csv",
        str(csv),
        "--plot",
        str(png),
        "--outputs",
        "hub,velocity@L",
    )
    data = np.loadtxt(csv, delimiter=",", skiprows=1)
    assert data.shape == (11, 4) and png.read_bytes()[:4] == b"\x89PNG"
    text = run("slew", "--angle", "1", "--duration", "10", "--num", "5").stdout
    assert "rigid angle at the end of the profile: 1 rad" in text


@pytest.mark.parametrize(
    ("args", "phrase"),
    [
        (["slew", "--angle", "1"], "--duration"),
        (["slew", "--angle", "1", "--duration", "-2"], "--duration"),
        (["slew", "--angle", "1", "--duration", "2", "--profile", "spline"], "--profile"),
        (["slew", "--angle", "1", "--duration", "2", "--outputs", "strain"], "not understood"),
    ],
)
def test_slew_bad_input_exits_2_with_one_line(args, phrase):
    proc = run(*args, check=False)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and phrase in lines[0], proc.stderr


def test_closed_loop_slew():
    import flexhub

    out = json.loads(
        run(
            "slew",
            "--angle",
            "1",
            "--duration",
            "10",
            "--kp",
            "13.048",
            "--kd",
            "18.27",
            "--num",
            "6",
            "--outputs",
            "hub,tip",
            "--json",
        ).stdout
    )
    loop = ExactModel().closed_loop(flexhub.PD(13.048, 18.27))
    want = loop.forced_response(out["t_s"], flexhub.VersineAngle(1.0, 10.0), ("hub", "tip"))
    np.testing.assert_allclose(out["outputs"]["hub"], want["hub"], rtol=1e-12, atol=1e-14)
    proc = run("slew", "--angle", "1", "--duration", "10", "--kp", "1", check=False)
    assert proc.returncode == 2 and "--kp and --kd" in proc.stderr


def test_slew_animation_with_a_progress_bar_and_quiet(tmp_path):
    gif = tmp_path / "slew.gif"
    # the bar appears once a run has taken a second; an 80-frame GIF takes longer than that
    proc = run("slew", "--angle", "1", "--duration", "10", "--animate", str(gif))
    assert gif.stat().st_size > 10_000
    assert "flexhub slew" in proc.stderr and "/81 [" in proc.stderr
    proc = run(
        "slew", "--angle", "1", "--duration", "10", "--csv", str(tmp_path / "s.csv"), "--quiet"
    )
    assert proc.stderr == ""
