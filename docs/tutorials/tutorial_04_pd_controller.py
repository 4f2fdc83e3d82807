"""
4. A PD slew controller, designed and checked on the exact plant
================================================================

Design a hub PD law on the rigid body, then check it where it matters: on the exact,
infinite-dimensional plant, with its closed-loop poles certified complete, its margins on the
exact loop gain, and its root locus.
"""

# %%
# Design on the rigid body
# ------------------------
# On the rigid body J θ'' = u, the law u = k_p (r − θ) − k_d θ' places the poles of
# J s² + k_d s + k_p. For a bandwidth ω_c and damping ratio ζ: k_p = J ω_c², k_d = 2 ζ J ω_c.
import matplotlib.pyplot as plt
import numpy as np

from flexhub import PD, ExactModel, HubBeam, root_locus

system = HubBeam.paper()
exact = ExactModel(system)
J = system.total_inertia
omega_c, zeta = 1.0, 0.7
kp, kd = J * omega_c**2, 2 * zeta * J * omega_c
print(f"J = {J:.5g} slug ft^2: kp = {kp:.5g} lbf ft/rad, kd = {kd:.5g} lbf ft s/rad")

# %%
# Closed-loop poles on the exact plant
# ------------------------------------
# ``poles(n)`` returns the first n closed-loop poles (Im s ≥ 0), certified by an
# argument-principle count: the certificate gives the radius and the count of zeros inside.
loop = exact.closed_loop(PD(kp, kd), sensor="hub")
table = loop.damping(6)
for s, z in zip(table.poles, table.damping_ratio, strict=True):
    print(f"pole {s.real:+10.5f} {s.imag:+10.5f}j rad/s   zeta = {z:.5f}")
cert = loop.certificate(6)
print(f"certified: {cert.count.zeros} zeros inside |s| < {cert.radius:.4g} rad/s")
stability = loop.stability()
print(f"stable: {stability.stable}; right-half-plane poles: {stability.rhp_poles}")
print(f"{stability.poles.size} poles certified below {stability.radius:.4g} rad/s")
print("beyond that radius:", stability.tail)

# %%
# Margins on the exact loop gain
# ------------------------------
margins = loop.margins()
if np.isinf(margins.gain_margin):
    print("gain margin: infinite (the phase of the loop gain never crosses -180 deg)")
else:
    gm_db = 20 * np.log10(margins.gain_margin)
    print(f"gain margin {gm_db:.2f} dB at {margins.phase_crossover:.4g} rad/s")
print(f"phase margin {margins.phase_margin:.2f} deg at {margins.gain_crossover:.4g} rad/s")

# %%
# Root locus
# ----------
# The poles as the gains scale together, up to 4 times the design: the first flexible mode
# gains damping from the collocated rate feedback.
gains = np.linspace(0.05, 4.0, 40)
locus = root_locus(exact, PD(kp, kd), gains, n=6)
fig, ax = plt.subplots(figsize=(6.4, 4.4), layout="constrained")
locus.plot(ax=ax)
ax.set_xlim(-3.0, 0.5)
ax.set_ylim(-0.5, 60.0)
ax.set_title("Root locus of k × PD on the exact plant")
