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
import numpy as np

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
