"""
5. A rest-to-rest slew: bang-bang against a smooth profile
==========================================================

Turn the spacecraft by 1 rad in 10 s and stop. A bang-bang torque is the fastest on the rigid
body, but its jumps excite the appendage; the versine (1 − cos) profile is smooth. The exact
model integrates each piece of the torque in closed form: no time step and no interpolation
across a jump.
"""

# %%
# Size the profiles on the rigid body
# -----------------------------------
# ``rest_to_rest`` sizes a profile so that the rigid body J θ'' = u turns by the angle in the
# given time and stops: for bang-bang the amplitude is 4 J θ_f / T².
import matplotlib.pyplot as plt
import numpy as np

from flexhub import ExactModel, HubBeam, rest_to_rest
from flexhub.plotting import beam_snapshots

system = HubBeam.paper()
exact = ExactModel(system)
angle, duration = 1.0, 10.0
J = system.total_inertia
profiles = {
    "bang-bang": rest_to_rest("bang-bang", angle, duration, J),
    "versine": rest_to_rest("versine", angle, duration, J),
}
print(f"bang-bang amplitude {4 * J * angle / duration**2:.5g} lbf ft")

# %%
# Exact responses
# ---------------
# ``forced_response`` picks the number of modes from a tolerance (by default 10⁻⁶ of each
# output's peak) and reports the bound on what the modes left out add (``resp.bound``).
t = np.linspace(0.0, 15.0, 3001)
outputs = ("hub", "tip", "moment@0")
responses = {name: exact.forced_response(t, torque, outputs) for name, torque in profiles.items()}
fig, axes = plt.subplots(3, 1, figsize=(7, 7), sharex=True, layout="constrained")
for name, resp in responses.items():
    for ax, out in zip(axes, outputs, strict=True):
        ax.plot(resp.t, resp[out], label=name)
        ax.set_ylabel(f"{out} ({resp.units[out]})")
axes[0].legend()
axes[-1].set_xlabel("t (s)")

# %%
# Peak root bending moment and residual vibration
# -----------------------------------------------
# After the torque ends the rigid body has turned by exactly the sized angle; what is left is
# the free vibration of the flexible modes, and its energy.
summary = {}
for name, resp in responses.items():
    summary[name] = {
        "rigid_angle": resp.rigid_angle,
        "peak_moment": float(np.max(np.abs(resp["moment@0"]))),
        "residual_energy": resp.residual_energy,
        "modes": resp.n_modes,
    }
    s = summary[name]
    print(
        f"{name:9s}: rigid angle {s['rigid_angle']:.12f} rad, peak root moment "
        f"{s['peak_moment']:.5g} lbf ft, residual energy {s['residual_energy']:.3e} ft lbf "
        f"({s['modes']} modes)"
    )
ratio = summary["bang-bang"]["residual_energy"] / summary["versine"]["residual_energy"]
print(f"the smooth profile leaves {ratio:.3g} times less vibration energy")

# %%
# The beam in time
# ----------------
# Snapshots of the hub and appendage during the bang-bang slew, the deflection exaggerated (the
# factor is in the title). ``flexhub slew --animate slew.gif`` writes the animation.
fig, ax, _ = beam_snapshots(exact, profiles["bang-bang"], [0.0, 2.5, 5.0, 7.5, 10.0])
