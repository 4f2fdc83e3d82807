"""
1. The paper's system: frequencies, mode shapes, Bode plots
===========================================================

The seed paper's numerical example (its Table 1) is built in: ``HubBeam.paper()``. Its units are
slug, ft, s and lbf, so frequencies come out in rad/s, deflections in ft and torques in lbf·ft.
"""

# %%
# The system and its exact natural frequencies
# --------------------------------------------
# ``natural_frequencies(n)`` returns the first n free-hub frequencies (the poles of θ/u), each
# refined to the last bit and certified by Wittrick–Williams counting: ``mode_count(ω)`` says how
# many lie below ω, so none can be missed. With ``hub="clamped"`` they are the zeros of θ/u.
import matplotlib.pyplot as plt
import numpy as np

from flexhub import ExactModel, HubBeam

system = HubBeam.paper()
exact = ExactModel(system)
print(system)

omega = exact.natural_frequencies(6)
omega_clamped = exact.natural_frequencies(6, hub="clamped")
for k, (wf, wc) in enumerate(zip(omega, omega_clamped, strict=True), start=1):
    print(f"mode {k}: free hub {wf:10.4f} rad/s   clamped hub {wc:10.4f} rad/s")
print("modes below 200 rad/s:", exact.mode_count(200.0))

# %%
# Mode shapes
# -----------
# Mass-normalised shapes of the absolute deflection w = ȳ + (r + x)θ; the hub turns with each
# free-hub mode (``hub_angle``).
x = np.linspace(0.0, system.length, 201)
shapes = exact.mode_shapes(4, x)
fig, ax = plt.subplots(figsize=(6.4, 3.6), layout="constrained")
for k in range(4):
    w = shapes.deflection[k] + (system.hub_radius + x) * shapes.hub_angle[k]
    ax.plot(x, w, label=f"mode {k + 1}, {shapes.omega[k]:.4g} rad/s")
ax.set(xlabel="x (ft)", ylabel="w (mass-normalised)", title="Free-hub mode shapes")
ax.legend(fontsize="small")

# %%
# Bode plots of the hub angle and the tip deflection
# --------------------------------------------------
# ``frequency_response`` evaluates the exact transfer function on s = jω: no modal truncation,
# the same accuracy at 1 rad/s and at 10⁴ rad/s.
w_grid = np.logspace(0, 3.2, 1500)
hub = exact.frequency_response(w_grid, "hub")
tip = exact.frequency_response(w_grid, "tip")
fig, axes = plt.subplots(2, 2, figsize=(8, 5), sharex=True)
hub.plot(axes=axes[:, 0])
tip.plot(axes=axes[:, 1])
axes[0, 0].set_title("θ/u (rad per lbf·ft)")
axes[0, 1].set_title("ȳ(L)/u (ft per lbf·ft)")

# %%
# Two limits every hub transfer function must meet: at low frequency only the rigid body is
# left (θ/u → 1/(J s²)), at high frequency only the hub (θ/u → 1/(I_hub s²)).
low, high = 1e-3j, 1e6j
rigid_ratio = abs(exact.hub_angle(low) * system.total_inertia * low**2)
hub_ratio = abs(exact.hub_angle(high) * system.hub_inertia * high**2)
print(f"|θ/u · J s²| at 1e-3 rad/s = {rigid_ratio:.12f}")
print(f"|θ/u · I_hub s²| at 1e6 rad/s = {hub_ratio:.6f}")
