"""
2. Your own spacecraft from a TOML file, in SI units
====================================================

A system is a plain TOML file whose top-level keys are the ``HubBeam`` field names, in any one
consistent unit system. Here: a small satellite with a 2 m aluminium boom and a magnetometer at
its tip, in kg, m, s and N.
"""

# %%
# Describe the system
# -------------------
import tempfile
from pathlib import Path

import numpy as np

from flexhub import ExactModel, FiniteElementModel, HubBeam

toml = """
name = "smallsat boom"
units = "SI (kg, m, s, N)"
hub_inertia = 2.5          # kg m^2
hub_radius = 0.3           # m
length = 2.0               # m
linear_density = 0.35      # kg/m   (aluminium tube, 20 mm x 2 mm)
youngs_modulus = 70e9      # Pa
area_moment = 4.6e-9       # m^4
tip_mass = 0.2             # kg
tip_inertia = 1.0e-4       # kg m^2
"""
folder = Path(tempfile.mkdtemp())
(folder / "smallsat.toml").write_text(toml, encoding="utf-8")
system = HubBeam.from_toml(folder / "smallsat.toml")
print(system)

# %%
# Sanity checks
# -------------
# Every field is validated by name when the system is built: a negative, infinite or
# non-numeric value, or a combination whose scales overflow, is a ``ValueError`` that names
# the field and its allowed range. The CLI turns it into one line and exit status 2.
try:
    system.replace(length=-2.0)
except ValueError as exc:
    print("rejected:", exc)
try:
    HubBeam.from_dict({**system.to_dict(), "tip_mas": 0.2})
except ValueError as exc:
    print("rejected:", exc)

# %%
# The rigid-body inertia J and the dimensionless ratios tell whether the hub or the boom
# dominates: I_hub/J is the share of the inertia the hub carries.
J = system.total_inertia
print(f"J = {J:.6g} kg m^2; I_hub/J = {system.hub_inertia / J:.3f}")
print(f"frequency scale sqrt(EI/(rho L^4)) = {system.frequency_scale:.6g} rad/s")

# %%
# Frequencies, checked against finite elements
# --------------------------------------------
# The exact frequencies beside a finite-element model of 100 elements: the elements converge to
# the exact values from above.
exact = ExactModel(system)
omega = exact.natural_frequencies(4)
omega_fe = FiniteElementModel(system, 100).natural_frequencies(4)
for k in range(4):
    print(
        f"mode {k + 1}: exact {omega[k]:.8g} rad/s ({omega[k] / (2 * np.pi):.5g} Hz), "
        f"FE(100) relative error {omega_fe[k] / omega[k] - 1:.1e}"
    )
