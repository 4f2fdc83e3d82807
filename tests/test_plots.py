"""Figures: content (labels with units, curves, data ranges), not pixels."""

import numpy as np
import pytest

from flexhub import AssumedModesModel, ExactModel, HubBeam, convergence
from flexhub.exact.gss import GSS

plotting = pytest.importorskip("flexhub.plotting")


def test_bode_plot_content():
    s = HubBeam.paper()
    w = np.geomspace(1, 100, 300)
    frs = [m.frequency_response(w, "tip") for m in (ExactModel(s), AssumedModesModel(s, 8))]
    _fig, axes, lines = plotting.bode_plot([frs], ["tip"], ["ft/(lbf·ft)"], markers=[5.5])
    assert axes.shape == (2, 1)
    assert len(lines) == 4
    assert "ft/(lbf·ft)" in axes[0, 0].get_ylabel() and "dB" in axes[0, 0].get_ylabel()
    assert axes[1, 0].get_ylabel() == "phase (deg)" and "rad/s" in axes[1, 0].get_xlabel()
    x, y = lines[0].get_data()
    np.testing.assert_allclose(x, w)
    np.testing.assert_allclose(y, 20 * np.log10(np.abs(frs[0].response)))


def test_z3_and_error_plots():
    chk = GSS().paper_check()
    _fig, axes, lines = plotting.z3_plot(chk, GSS().states_seed(chk.s, chk.x, 0.1)[2])
    assert len(lines) == 3 and "ft" in axes[0, 0].get_xlabel() and "ft" in axes[0, 0].get_ylabel()
    _fig, axes, lines = plotting.error_plot({"real": chk}, {"real": "μ² = 4"})
    y = lines[0].get_ydata()
    assert np.all(y > 0) and np.max(y) < 1e-12


def test_convergence_plot():
    r = convergence(HubBeam.paper(), "fem", [4, 8, 16], 3)
    _fig, axes, lines = plotting.convergence_plot([r], ["elements"])
    assert len(lines) == 3 and axes[0, 0].get_xscale() == "log"
    assert "relative error" in axes[0, 0].get_ylabel()


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    import matplotlib.pyplot as plt

    plt.close("all")


def test_beam_snapshots_and_animation(tmp_path):
    import flexhub

    P = HubBeam.paper()
    m = flexhub.FiniteElementModel(P, 6)
    prof = flexhub.rest_to_rest("bang-bang", 1.0, 10.0, P.total_inertia)
    _fig, axes, lines = plotting.beam_snapshots(m, prof, [0.0, 5.0, 10.0], exaggeration=10.0)
    assert "× 10" in axes[0, 0].get_title()
    # the last snapshot's root sits on the hub circle at the hub angle
    th = m.forced_response([10.0], prof, ("hub",))["hub"][0]
    beams = [ln for ln in lines if len(ln.get_xdata()) == 41]
    x, y = beams[-1].get_data()
    assert np.hypot(x[0], y[0]) == pytest.approx(P.hub_radius)
    assert np.arctan2(y[0], x[0]) == pytest.approx(th, abs=1e-12)
    gif = tmp_path / "slew.gif"
    calls = []
    k = plotting.animate_slew(
        m, prof, np.linspace(0, 12, 6), str(gif), fps=5, progress=lambda i, n: calls.append(n)
    )
    assert calls == [6] * 6  # one report per frame written: what the CLI's progress bar counts
    from PIL import Image

    with Image.open(gif) as im:
        assert im.format == "GIF" and im.n_frames == 6
    assert k > 0
