"""Hypothesis strategies over physically valid systems."""

from hypothesis import strategies as st

from flexhub import HubBeam


def systems(wide: bool = False) -> st.SearchStrategy[HubBeam]:
    """Valid hub–beam–tip systems; ``wide`` stretches the ranges (mode counting)."""
    k = 10.0 if wide else 1.0
    return st.builds(
        HubBeam,
        hub_inertia=st.floats(1e-2 / k, 1e3 * k),
        hub_radius=st.floats(0.0, 2.0 + (k > 1)),
        length=st.floats(0.5 / (1 + (k > 1)), 10.0 * (1 + (k > 1))),
        linear_density=st.floats(0.01, 10.0),
        youngs_modulus=st.floats(1e6, 1e11),
        area_moment=st.floats(1e-10, 1e-5),
        tip_mass=st.floats(0.0, 10.0 * (1 + 4 * (k > 1))),
        tip_inertia=st.floats(0.0, 1.0 * (1 + 4 * (k > 1))),
    )
