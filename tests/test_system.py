"""HubBeam: validation, constructors, derived quantities."""

import math

import pytest

from flexhub import HubBeam

PAPER = HubBeam.paper()


def test_paper_values_and_total_inertia():
    p = PAPER
    assert (p.hub_inertia, p.hub_radius, p.length) == (8.0, 1.0, 4.0)
    assert p.bending_stiffness == pytest.approx(0.1584e10 * 0.47095e-7)
    # J of Eq. 8 written out independently: hub + tip mass at r+L + tip inertia + ∫ρ(r+x)²dx
    integral = sum(
        p.linear_density * (1.0 + (i + 0.5) * 4.0 / 20000) ** 2 * 4.0 / 20000 for i in range(20000)
    )
    j = 8.0 + 0.1569 * 25.0 + 0.0018 + integral
    assert p.total_inertia == pytest.approx(j, rel=1e-8)


@pytest.mark.parametrize(
    ("field", "value", "phrase"),
    [
        ("length", 0.0, "> 0"),
        ("length", -1.0, "> 0"),
        ("youngs_modulus", 0.0, "> 0"),
        ("area_moment", -1e-9, "> 0"),
        ("linear_density", 0.0, "> 0"),
        ("hub_inertia", 0.0, "> 0"),
        ("hub_radius", -0.1, ">= 0"),
        ("tip_mass", -1.0, ">= 0"),
        ("tip_inertia", -1.0, ">= 0"),
        ("length", math.nan, "finite"),
        ("hub_inertia", math.inf, "finite"),
        ("length", "4", "real number"),
        ("tip_mass", True, "real number"),
    ],
)
def test_bad_values_name_field_and_range(field, value, phrase):
    with pytest.raises(ValueError) as err:
        PAPER.replace(**{field: value})
    msg = str(err.value)
    assert field in msg and phrase in msg


def test_from_dict_unknown_missing_and_defaults():
    d = PAPER.to_dict()
    assert HubBeam.from_dict(d) == PAPER
    with pytest.raises(ValueError, match="unknown parameter 'colour'"):
        HubBeam.from_dict({**d, "colour": "red"})
    d2 = dict(d)
    del d2["length"]
    with pytest.raises(ValueError, match="missing required parameter 'length'"):
        HubBeam.from_dict(d2)
    d3 = {k: v for k, v in d.items() if k not in ("tip_mass", "tip_inertia")}
    assert HubBeam.from_dict(d3).tip_mass == 0.0


def test_from_toml(tmp_path):
    f = tmp_path / "sat.toml"
    f.write_text(
        'name = "sat"\nunits = "SI"\nhub_inertia = 5.0\nhub_radius = 0.3\nlength = 2.0\n'
        "linear_density = 2.7\nyoungs_modulus = 70e9\narea_moment = 8.3e-10\n"
    )
    s = HubBeam.from_toml(f)
    assert s.name == "sat" and s.units == "SI" and s.length == 2.0 and s.tip_mass == 0.0
    bad = tmp_path / "bad.toml"
    bad.write_text("length = = 3")
    with pytest.raises(ValueError, match="not valid TOML"):
        HubBeam.from_toml(bad)
    with pytest.raises(ValueError, match="does not exist"):
        HubBeam.from_toml(tmp_path / "nope.toml")
    neg = tmp_path / "neg.toml"
    neg.write_text(f.read_text().replace("length = 2.0", "length = -2.0"))
    with pytest.raises(ValueError, match="length"):
        HubBeam.from_toml(neg)


def test_replace_is_a_validated_copy():
    q = PAPER.replace(tip_mass=0.0)
    assert q.tip_mass == 0.0 and PAPER.tip_mass == 0.1569
    with pytest.raises(ValueError):
        PAPER.replace(length=0)
