"""
6. A design sweep, its sensitivities and its uncertainty
========================================================

How do the tip mass and the boom length move the first frequency and the closed-loop damping?
``flexhub.sweep`` computes quantities over a grid of systems and returns a labelled
``xarray.Dataset`` (``pip install "flexhub[sweep]"``); frequencies of many systems are found
together, in array code.
"""

# %%
# A grid of tip mass and length
# -----------------------------
import time

import numpy as np
from scipy.optimize import brentq

from flexhub import (
    PD,
    ExactModel,
    HubBeam,
    closed_loop_sensitivities,
    frequency_sensitivities,
    sweep,
    uncertainty,
)
from flexhub.plotting import sweep_plot
from flexhub.studies.sensitivity import SMOOTH

base = HubBeam.paper()
grid = {"tip_mass": np.linspace(0.0, 0.5, 11), "length": np.linspace(3.0, 5.0, 9)}
ds = sweep(base, grid, quantities=["omega"], n_modes=3, progress=False)
print(ds)
fig = sweep_plot(ds.assign(omega1=ds["omega"].sel(mode=1)), "omega1")

# %%
# A design loop
# -------------
# Which tip mass puts the first flexible frequency at 5 rad/s? A root finder asks a new
# system for its first frequency at each step: the exact one, certified by the mode count,
# at about the cost of a 20-assumed-modes model (benchmark 2's design loop). In a long loop,
# ``FLEXHUB_COMPILED=1`` with ``pip install "flexhub[fast]"`` takes about a third off.
asked = []


def first_frequency(tip_mass: float) -> float:
    asked.append(tip_mass)
    return float(ExactModel(base.replace(tip_mass=tip_mass)).natural_frequencies(1)[0])


t0 = time.perf_counter()
m_star = brentq(lambda m: first_frequency(m) - 5.0, 0.0, 0.5, xtol=1e-12)
elapsed = time.perf_counter() - t0
print(f"tip mass {m_star:.10f} slug puts mode 1 at {first_frequency(m_star):.12f} rad/s")
print(f"{len(asked) - 1} systems asked, {1e3 * elapsed / (len(asked) - 1):.2f} ms each")

# %%
# Closed-loop damping over the tip mass
# -------------------------------------
law = PD(13.048, 18.27)
cl = sweep(
    base,
    {"tip_mass": np.linspace(0.0, 0.5, 6)},
    quantities=["closed_loop_damping"],
    n_modes=3,
    controller=law,
    progress=False,
)
print(cl["closed_loop_damping"].to_pandas())

# %%
# Sensitivities
# -------------
# ∂ω_k/∂p by implicit differentiation of the characteristic equation, and ∂s/∂p for the
# closed-loop poles. Relative sensitivities (p/ω) ∂ω/∂p compare fields with different units.
dw = frequency_sensitivities(base, 3)
values = np.array([getattr(base, f) for f in SMOOTH])
omega0 = ExactModel(base).natural_frequencies(3)
relative = dw * values[None, :] / omega0[:, None]
for f, col in zip(SMOOTH, relative.T, strict=True):
    print(f"{f:15s}", "  ".join(f"{v:+.4f}" for v in col))
poles, dsdp = closed_loop_sensitivities(base, law, 3, fields=("tip_mass", "hub_viscous"))
print("closed-loop poles:", np.round(poles, 5))
print("d(pole)/d(tip_mass):", np.round(dsdp[:, 0], 5))

# %%
# Uncertainty
# -----------
# A tip mass known to ±5 % (one standard deviation) and a boom length uniform within ±1 cm:
# Monte Carlo through ``sweep`` beside the first-order estimate from the sensitivities.
unc = uncertainty(
    base,
    {
        "tip_mass": ("normal", base.tip_mass, 0.05 * base.tip_mass),
        "length": ("uniform", 3.96, 4.04),
    },
    n_samples=200,
    n_modes=3,
    seed=0,
)
for k in range(3):
    print(
        f"mode {k + 1}: Monte Carlo std {float(unc['mc_std'][k]):.4g} rad/s, "
        f"first-order {float(unc['linear_std'][k]):.4g} rad/s"
    )
