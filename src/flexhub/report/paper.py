"""The seed's numerical example (Sections III.C–IV.C), computed end to end.

:func:`compute` returns every number, curve and verdict of the reproduction as plain data; it
uses the numerical core only. :mod:`flexhub.report.write` turns it into figures, tables,
CSV/JSON and the report pages. Nothing shown to the reader is typed in, except the seed's own
printed values (Table 2), which are quoted for comparison.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla
from numpy.typing import NDArray

from ..approx.assumed_modes import AssumedModesModel, IllConditionedWarning
from ..approx.finite_elements import FiniteElementModel
from ..exact.gss import GSS, PaperCheck, fundamental_family, fundamental_seed
from ..exact.transfer import ExactModel
from ..lti.frequency_response import FrequencyResponse
from ..studies.convergence import ConvergenceResult, convergence
from ..system import HubBeam

#: Table 2 of the seed: the first six flexible frequencies from 20 assumed modes (rad/s).
SEED_TABLE2 = (5.531, 51.7566, 156.6555, 306.0268, 497.9744, 751.0886)
SEED_N_MODES = 20
#: Finite elements with as many DOFs as the seed's 20-mode assumed-modes model (21).
FEM_ELEMENTS = 10
#: A frequency-response error below this (relative) counts as "captured well".
CAPTURED = 1e-3

Progress = Callable[[str], None]


@dataclass
class Claim:
    """One statement of the seed, and what the verified model shows."""

    quote: str
    holds: bool
    evidence: str


@dataclass
class PaperResults:
    system: HubBeam
    checks: dict[str, PaperCheck]
    seed_z3: dict[str, NDArray[np.complex128]]
    fundamental: dict[str, NDArray[np.float64]]
    responses: dict[str, dict[str, list[FrequencyResponse]]]
    table2: list[dict[str, float]]
    clamped: NDArray[np.float64]
    convergence: dict[str, ConvergenceResult]
    claims: list[Claim] = field(default_factory=list)
    fem_elements: int = FEM_ELEMENTS
    jw_omega: float = 0.0

    @property
    def is_seed_system(self) -> bool:
        """Whether this is Table 1's system, to which the seed's printed values belong."""
        return self.system == HubBeam.paper()


def _band(
    lo: float, hi: float, resonances: NDArray[np.float64], n: int = 1500
) -> NDArray[np.float64]:
    """A log grid, refined geometrically around each resonance so peaks show their height."""
    w = [np.geomspace(lo, hi, n)]
    offsets = np.geomspace(1e-7, 3e-2, 60)
    for r in resonances:
        w.append(r * (1 - offsets))
        w.append(r * (1 + offsets))
    grid = np.unique(np.concatenate(w))
    return grid[(grid >= lo) & (grid <= hi)]


@dataclass(frozen=True)
class Models:
    """The reproduction's models of one system, and its first six exact frequencies (rad/s)."""

    system: HubBeam
    exact: ExactModel
    assumed: AssumedModesModel
    fem: FiniteElementModel
    w_exact: NDArray[np.float64]


def paper_models(system: HubBeam | None = None) -> Models:
    """The exact model, the seed's 20 assumed modes and 10 finite elements (Table 1's system
    when ``system`` is ``None``)."""
    sysm = HubBeam.paper() if system is None else system
    exact = ExactModel(sysm)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", IllConditionedWarning)
        am = AssumedModesModel(sysm, SEED_N_MODES)
    return Models(
        sysm, exact, am, FiniteElementModel(sysm, FEM_ELEMENTS), exact.natural_frequencies(6)
    )


Responses = dict[str, dict[str, list[FrequencyResponse]]]


def compute(
    system: HubBeam | None = None,
    progress: Progress | None = None,
    *,
    models: Models | None = None,
    responses: Responses | None = None,
) -> PaperResults:
    """Every number of the reproduction, from the models (one named step per part).

    ``models`` and ``responses``: the models (:func:`paper_models`) and the frequency responses
    (:func:`frequency_responses`) when they are already computed, so that their figures can
    be drawn while the rest is computed (:func:`flexhub.report.write.reproduce`); ``system``
    must then be ``None`` or the models' system.
    """
    say = progress or (lambda _msg: None)
    if models is not None and system is not None and system != models.system:
        raise ValueError("system must be the models' system (or None)")
    m = paper_models(system) if models is None else models
    sysm, exact, am, fem, w_ex = m.system, m.exact, m.assumed, m.fem, m.w_exact
    gss = GSS(sysm)
    jw = float(np.sqrt(w_ex[0] * w_ex[1]))  # between modes 1 and 2, on s = jω

    say("Figs. 2-3: GSS closed form against RK45 integration")
    checks, seed_z3, fundamental = _gss_checks(gss, jw)
    if responses is None:
        say("Figs. 4-6: frequency responses (exact, assumed modes, finite elements)")
        responses = frequency_responses(m)
    say("Table 2: natural frequencies")
    table2 = _table2(w_ex, am, fem)
    clamped = exact.natural_frequencies(6, hub="clamped")
    say("Convergence of assumed modes and finite elements")
    conv = {
        "assumed-modes": convergence(sysm, "assumed-modes", [6, 8, 10, 15, 20, 30, 40, 60, 80], 6),
        "fem": convergence(sysm, "fem", [3, 4, 6, 8, 12, 16, 24, 32, 48, 64], 6),
    }
    res = PaperResults(
        sysm, checks, seed_z3, fundamental, responses, table2, clamped, conv, jw_omega=jw
    )
    res.claims = _claims(res, gss)
    return res


def _gss_checks(
    gss: GSS, jw: float
) -> tuple[
    dict[str, PaperCheck], dict[str, NDArray[np.complex128]], dict[str, NDArray[np.float64]]
]:
    """Figs. 2–3 at μ² = 4 and on s = jω, the printed form's z₃, and f(x) three ways."""
    checks = {"real": gss.paper_check(2.0, 0.1), "jw": gss.paper_check(1j * jw, 0.1)}
    seed_z3 = {k: gss.states_seed(c.s, c.x, c.theta)[2] for k, c in checks.items()}
    beta = complex(gss.beta(1j * jw))
    xs = checks["jw"].x
    fundamental = {
        "x": xs,
        "corrected": fundamental_family(beta, xs)[0].real,
        "seed": fundamental_seed(beta, xs).real,
        "expm": _expm_f(beta, xs),
    }
    return checks, seed_z3, fundamental


def frequency_responses(m: Models) -> Responses:
    """Figs. 4–6: tip and hub responses of the three models, by band and output, on bands
    refined at resonances."""
    exact, am, fem, w_ex = m.exact, m.assumed, m.fem, m.w_exact
    peaks = np.concatenate(
        [
            w_ex,
            am.natural_frequencies(8),
            fem.natural_frequencies(8),
            exact.natural_frequencies(8, hub="clamped"),
        ]
    )
    bands = {
        "mode1": _band(0.6 * w_ex[0], 1.6 * w_ex[0], peaks),
        "mode2": _band(0.85 * w_ex[1], 1.15 * w_ex[1], peaks),
        "modes3to6": _band(0.7 * w_ex[2], 1.2 * w_ex[5], peaks, 3000),
    }
    return {
        band: {
            out: [m.frequency_response(omega, out) for m in (exact, am, fem)]
            for out in ("tip", "hub")
        }
        for band, omega in bands.items()
    }


def _table2(
    w_ex: NDArray[np.float64], am: AssumedModesModel, fem: FiniteElementModel
) -> list[dict[str, float]]:
    """Table 2: the seed's values beside assumed modes, finite elements and exact."""
    w_am = am.natural_frequencies(6)
    w_fem = fem.natural_frequencies(6)
    return [
        {
            "mode": k + 1,
            "seed_table2": SEED_TABLE2[k],
            "assumed_modes_20": float(w_am[k]),
            "finite_elements": float(w_fem[k]),
            "exact": float(w_ex[k]),
            "seed_error_percent": 100.0 * (SEED_TABLE2[k] - w_ex[k]) / w_ex[k],
            "assumed_modes_error_percent": 100.0 * (w_am[k] - w_ex[k]) / w_ex[k],
            "finite_elements_error_percent": 100.0 * (w_fem[k] - w_ex[k]) / w_ex[k],
        }
        for k in range(6)
    ]


def _expm_f(beta: complex, x: NDArray[np.float64]) -> NDArray[np.float64]:
    """f(x) = exp(Qx)[0, 0] by scipy's expm: the independent reference for the fundamental."""
    Q = np.diag(np.ones(3, dtype=complex), 1)
    Q[3, 0] = -beta
    return np.array([sla.expm(Q * xi)[0, 0].real for xi in x])


def _claims(res: PaperResults, gss: GSS) -> list[Claim]:
    t = res.table2
    am_err = np.array([row["assumed_modes_error_percent"] for row in t]) / 100.0
    real, jw = res.checks["real"], res.checks["jw"]
    scale_jw = np.max(np.abs(jw.closed_form))
    rel = float(np.max(real.error) / np.max(np.abs(real.closed_form)))
    rel_jw = float(np.max(jw.error) / scale_jw)
    seed_off = float(np.max(np.abs(res.seed_z3["jw"] - jw.closed_form)) / scale_jw)
    conv_am = res.convergence["assumed-modes"].errors
    e1, e2 = float(am_err[0]), float(am_err[1])
    bad = ", ".join(str(k + 1) for k in range(6) if am_err[k] > CAPTURED)
    w6 = 0.99 * t[5]["exact"]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        g_gss = complex(gss.hub_angle(1j * w6))
    g_ex = complex(ExactModel(res.system).hub_angle(1j * w6))
    gss_err = abs(g_gss / g_ex - 1)
    sl6 = float(gss.sigma_L(1j * w6))
    fe = res.convergence["fem"]
    e_fe, n_fe = fe.errors, fe.sizes
    with np.errstate(invalid="ignore", divide="ignore"):  # a sign change: NaN, no rate
        local = np.log(e_fe[-2] / e_fe[-1]) / np.log(n_fe[-1] / n_fe[-2])
    # Hermite cubics converge as h^4 to the true frequencies: an error of the exact values
    # above the finest element error would stop that fall (a floor) or flip the sign.
    no_floor = bool(np.all(e_fe[-1] > 0) and np.all(local > 3.5))
    finite = local[np.isfinite(local)]
    lo, hi = (float(finite.min()), float(finite.max())) if finite.size else (np.nan, np.nan)
    return [
        Claim(
            "The closed form solution is verified versus numerical integration of the GSS "
            "system of equations and the results agree to the extent of the machine precision.",
            rel < 1e-10,
            f"At μ² = 4, θ̄ = 0.1 the GSS closed form and RK45 (rtol 1e-12) differ by at most "
            f"{rel:.1e} of max|z₃| along the beam. With the corrected fundamental function "
            f"this also holds on s = jω (ω = {res.jw_omega:.3g} rad/s: {rel_jw:.1e}); the "
            f"printed Re{{cos σx}} form is off there by {seed_off:.0%} of max|z₃|.",
        ),
        Claim(
            "The first mode, however, is not captured well [by 20 assumed modes].",
            e1 > CAPTURED,
            f"20 assumed modes put mode 1 at {t[0]['assumed_modes_20']:.6g} rad/s against the "
            f"exact {t[0]['exact']:.6g} rad/s: a relative error of {e1:.1e}. In Fig. 4 the "
            "curves lie on each other; the first mode is captured well, and it is the "
            "best-converged mode.",
        ),
        Claim(
            "In this case the second mode is accurately captured by both methods.",
            e2 < CAPTURED,
            f"Mode 2: assumed modes {t[1]['assumed_modes_20']:.6g} rad/s, exact "
            f"{t[1]['exact']:.6g} rad/s, relative error {e2:.1e}.",
        ),
        Claim(
            "As expected the series solution is seen to converge from above.",
            bool(np.all(conv_am[np.isfinite(conv_am)] > 0)),
            "Every assumed-modes frequency at every size is above the exact one, and falls "
            f"as modes are added (Rayleigh–Ritz). At N = 20 the error grows from {e1:.1e} "
            f"(mode 1) to {am_err[5]:.1e} (mode 6).",
        ),
        Claim(
            "The closed form solution proves to be more accurate with no truncation errors.",
            no_floor,
            "The exact model's frequencies are roots of its characteristic equation "
            f"(certified by Wittrick–Williams counting), and finite elements converge to them "
            f"with no floor: from E = {n_fe[-2]} to {n_fe[-1]} every mode's error still falls "
            f"as h^{lo:.2f} to h^{hi:.2f} (Hermite cubics: h^4), "
            f"to {np.min(np.abs(e_fe[-1])):.1e}–{np.max(np.abs(e_fe[-1])):.1e}. 20 assumed "
            f"modes miss modes {bad} by more than {CAPTURED:.0e}. The paper's GSS closed form "
            "itself loses digits at "
            f"high frequency by cancellation: near mode 6 (ω = {w6:.4g} rad/s, "
            f"|σ|L = {sl6:.1f}) its θ/u differs from flexhub's scaled exact form by "
            f"{gss_err:.1e} relative.",
        ),
    ]
