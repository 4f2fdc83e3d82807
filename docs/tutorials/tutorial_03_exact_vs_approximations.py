"""
3. Exact against assumed modes and finite elements
==================================================

How many assumed modes, or how many finite elements, does a given accuracy need? The exact
model answers it: ``flexhub.convergence`` builds each approximation at several sizes and measures
its frequency errors against the exact frequencies.
"""

# %%
# Convergence of the first six frequencies
# ----------------------------------------
import warnings

import numpy as np

from flexhub import AssumedModesModel, ExactModel, FiniteElementModel, HubBeam, convergence
from flexhub.approx.assumed_modes import IllConditionedWarning
from flexhub.plotting import convergence_plot

system = HubBeam.paper()
exact = ExactModel(system)
sizes = [4, 6, 8, 12, 16, 24, 32]
am = convergence(system, "assumed-modes", sizes, n_modes=6)
fe = convergence(system, "fem", sizes, n_modes=6)
fig, axes, _ = convergence_plot([am, fe], ["assumed modes N", "elements E"])

# %%
# Both are Rayleigh–Ritz methods: every approximate frequency is an upper bound on the exact one,
# so every error is positive. Hermite-cubic elements converge like E⁻⁴.
print("assumed modes, all errors > 0:", bool(np.all(am.errors[np.isfinite(am.errors)] > 0)))
print("finite elements, all errors > 0:", bool(np.all(fe.errors[np.isfinite(fe.errors)] > 0)))
print(f"finite-element rate on mode 2: E^-{fe.rate(2):.2f}")

# %%
# The smallest model for a given accuracy
# ---------------------------------------
# Search upwards for the smallest size whose first four frequencies are all within a relative
# tolerance, up to a size limit. The assumed modes' mass matrix grows ill-conditioned with N
# (``IllConditionedWarning``, silenced here while searching), which caps what they can reach.
n_modes = 4
target = exact.natural_frequencies(n_modes)


def smallest(make, tolerance, start, limit=40):
    """The smallest size in [start, limit] meeting the tolerance, and its error (or None)."""
    for n in range(start, limit + 1):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", IllConditionedWarning)
            error = float(np.max(make(n).natural_frequencies(n_modes) / target - 1))
        if error < tolerance:
            return n, error
    return None, None


def am_model(n):
    return AssumedModesModel(system, n)


def fe_model(n):
    return FiniteElementModel(system, n)


needed = {}
for tolerance in (3e-2, 1e-5):
    for label, make, start in (("assumed modes", am_model, n_modes), ("elements", fe_model, 2)):
        n, error = smallest(make, tolerance, start)
        needed[label, tolerance] = n
        if n is None:
            print(f"{tolerance:.0e}: {label} do not reach it with 40 or fewer")
        else:
            print(f"{tolerance:.0e}: {label} need {n} (max error {error:.1e})")

# %%
# The assumed modes of the seed converge slowly (their admissible functions do not satisfy the
# tip's natural boundary conditions), finite elements fast. The exact model has no such
# parameter: its frequencies are roots of the characteristic equation, and its transfer
# functions carry every mode.
