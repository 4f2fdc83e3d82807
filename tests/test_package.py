"""Package-level contracts: version, public names, the core never imports matplotlib."""

import subprocess
import sys

import numpy as np

import flexhub


def test_version_and_public_api():
    assert flexhub.__version__.count(".") == 2
    for name in (
        "HubBeam",
        "ExactModel",
        "GSS",
        "AssumedModesModel",
        "FiniteElementModel",
        "FrequencyResponse",
        "StateSpaceModel",
        "convergence",
    ):
        assert hasattr(flexhub, name)


def test_core_does_not_import_matplotlib():
    code = (
        "import sys, numpy as np, flexhub\n"
        "m = flexhub.ExactModel(); m.hub_angle(1j); m.natural_frequencies(3)\n"
        "flexhub.AssumedModesModel(n_modes=5).hub_angle(1j)\n"
        "flexhub.GSS().paper_check(n=5)\n"
        "import flexhub.report.paper\n"
        "print('matplotlib' in sys.modules)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_every_model_answers_the_same_questions():
    s = flexhub.HubBeam.paper()
    models = [
        flexhub.ExactModel(s),
        flexhub.AssumedModesModel(s, 12),
        flexhub.FiniteElementModel(s, 12),
        flexhub.ExactModel(s).modal_model(8),
    ]
    ref = models[0].natural_frequencies(3)
    for m in models:
        assert isinstance(m, flexhub.Model)
        w = m.natural_frequencies(3)
        assert w.shape == (3,) and np.all(np.abs(w / ref - 1) < 1e-2)
        assert m.hub_angle(2j).shape == ()
        assert m.deflection(2j, [1.0, 4.0]).shape == (2,)
        assert m.frequency_response([1.0, 2.0], "tip").magnitude.shape == (2,)
        assert m.state_space(("hub",), n_modes=4).A.shape == (10, 10)
