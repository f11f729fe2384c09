"""The disk scene's two field models: what each builds, the ionised inner disk, and the settings each refuses."""
import math
import tomllib

import astropy.constants as const
import astropy.units as u
import numpy as np
import pytest

from diskjet.physics.fields import HourglassField, ToroidalField
from diskjet.scenes import load_scene, scene_from_document

SMALL = ["n_particles=400"]


def built(*overrides):
    scene = load_scene("accretion_disk", overrides=SMALL + list(overrides))
    return scene, scene.build()


def same(a, b):
    """Whether two parameter values are the same to the bit (Quantities: unit and every component)."""
    if isinstance(a, u.Quantity) or isinstance(b, u.Quantity):
        return a.unit == b.unit and np.array_equal(a.value, b.value)
    return a == b


def magnetisation_of(sim, qm, field_strength):
    """omega_c / Omega_K at 1 au of charge-to-mass ``qm`` (code units) in a field of ``field_strength``."""
    units = sim.units
    omega_k = np.sqrt(const.G * 1 * u.solMass / (1 * u.AU) ** 3)
    return float((units.to_physical(qm, "charge_to_mass") * abs(field_strength) / omega_k).to_value(""))


def test_default_is_the_hourglass_anchored_in_the_disk_with_an_ionised_inner_disk():
    scene, sim = built()
    field = sim.field.field
    assert isinstance(field, HourglassField)
    assert field.keplerian_mass == 1 * u.solMass and field.profile == "smooth"
    qm = sim.state["charge_to_mass"]
    radius = np.hypot(sim.state["position"][:, 0], sim.state["position"][:, 1])
    # charged exactly inside 1.6 R_in = 1.6 au, with omega_c / Omega_K = 100 in the midplane field (0.5 mG)
    assert np.all(qm[radius < 1.6] != 0) and np.all(qm[radius >= 1.6] == 0)
    assert 0 < np.count_nonzero(qm) < qm.size
    assert magnetisation_of(sim, qm[radius < 1.6][0], 0.5 * u.mG) == pytest.approx(100.0, rel=1e-12)
    assert sim.field.gyration_factor == 3.0
    # the resolved scene holds the model's defaults, and reading it back gives the same scene
    values = scene.parameters
    assert values["magnetisation"] == 100.0 and values["ionised_radius"] == 1.6 * u.AU
    again = scene_from_document(tomllib.loads(scene.resolved_text()))
    assert again.parameters.keys() == values.keys()
    for name, value in values.items():  # Quantities compared value by value (star_velocity has three)
        assert same(again.parameters[name], value), name
    # the field is centred on the star, which is at rest at the origin
    assert sim.field.centre == "central_mass"
    assert values["star_velocity"].shape == (3,) and not np.any(values["star_velocity"].value)


def test_seed_model_is_one_setting_away():
    _, sim = built('field_model="toroidal"')
    field = sim.field.field
    assert isinstance(field, ToroidalField) and field.B0 == -1 * u.mG
    qm = sim.state["charge_to_mass"]
    # every particle charged, omega_c / Omega_K = 2 in |B0| = 1 mG, gyration steps of 0.3 rad
    assert np.all(qm == qm[0]) and qm[0] > 0
    assert magnetisation_of(sim, qm[0], 1 * u.mG) == pytest.approx(2.0, rel=1e-12)
    assert sim.field.gyration_factor == 0.3


def test_seed_model_builds_what_the_toroidal_parameters_say():
    # the seed proposal's model with every field parameter given is the same simulation to the bit
    _, implicit = built('field_model="toroidal"')
    _, explicit = built('field_model="toroidal"', 'field_strength="-1 mG"', "magnetisation=2.0", "gyration_factor=0.3",
                        'ionised_radius="0 AU"')
    np.testing.assert_array_equal(implicit.state["charge_to_mass"], explicit.state["charge_to_mass"])
    assert repr(implicit.field) == repr(explicit.field)


def test_ionised_radius_chooses_the_charged_gas():
    _, every = built('ionised_radius="0 AU"')
    assert np.all(every.state["charge_to_mass"] != 0)
    _, wide = built('ionised_radius="3 AU"')
    radius = np.hypot(wide.state["position"][:, 0], wide.state["position"][:, 1])
    assert np.all((wide.state["charge_to_mass"] != 0) == (radius < 3.0))
    # inside the disk's hole nothing would be charged: refused (below)


def test_toroidal_part_of_the_hourglass_model():
    _, sim = built('toroidal_field_strength="0.2 mG"')
    field = sim.field.field
    terms = field.terms
    assert isinstance(terms[0], ToroidalField) and terms[0].B0 == 0.2 * u.mG
    assert isinstance(terms[1], HourglassField)
    # the charges are still given in the hourglass field's 0.5 mG
    qm = sim.state["charge_to_mass"]
    assert magnetisation_of(sim, qm[qm != 0][0], 0.5 * u.mG) == pytest.approx(100.0, rel=1e-12)


def test_no_field_in_either_model():
    for model in ("hourglass", "toroidal"):
        for off in ('field_strength="0 G"', "magnetisation=0"):
            _, sim = built(f'field_model="{model}"', off)
            assert sim.field is None and not np.any(sim.state.get("charge_to_mass", np.zeros(1)))


@pytest.mark.parametrize("overrides, name", [
    (['poloidal_field_strength="1 mG"'], "poloidal_field_strength"),
    (['field_model="toroidal"', 'toroidal_field_strength="1 mG"'], "toroidal_field_strength"),
    (['field_model="dipole"'], "field_model"),
    (['ionised_radius="-1 AU"'], "ionised_radius"),
    (['ionised_radius="0.5 AU"'], "ionised_radius"),
    (['ionised_radius="1 AU"'], "ionised_radius"),
    # the hourglass field's lines anchored beyond the disk, in the infall ring (4-6 au) and empty space
    (['ionised_radius="5 AU"'], r"ionised_radius \(5.0 AU\) is beyond outer_radius \(4.0 AU\)"),
    (['outer_radius="1.5 AU"', 'infall_outer_radius="3 AU"'], r"ionised_radius \(1.6 AU: the default, 1.6 inner"),
    # or in gas inside the star's accretion radius only
    (['accretion_radius="1.2 AU"', 'ionised_radius="1.1 AU"'], r"ionised_radius \(1.1 AU\) must lie beyond "
                                                               r"accretion_radius \(1.2 AU\)"),
    (["gyration_factor=0"], "gyration_factor"),
    (['field_centre="star"'], "field_centre"),
    (['star_velocity="[1.0, 2.0] km / s"'], "star_velocity must have three components"),
    (['star_velocity="3 km / s"'], "star_velocity must have three components"),
    (['star_velocity="[1.0, 0.0, 0.0] AU"'], "star_velocity must be a velocity"),
    (['initial_conditions="disc.h5"', 'star_velocity="[1.0, 0.0, 0.0] km / s"'], "star_velocity.*initial_conditions"),
])
def test_settings_that_cannot_work_are_refused_before_the_run(overrides, name):
    with pytest.raises(ValueError, match=name):
        load_scene("accretion_disk", overrides=overrides)


def test_the_toroidal_model_may_charge_the_infall_ring():
    # the fountain rises from the infall ring: its charges may reach beyond the disk (no anchored lines there)
    _, sim = built('field_model="toroidal"', 'ionised_radius="5 AU"')
    radius = np.hypot(sim.state["position"][:, 0], sim.state["position"][:, 1])
    assert np.all((sim.state["charge_to_mass"] != 0) == (radius < 5.0)) and np.any(radius > 4.0)


def test_star_velocity_moves_the_whole_system_and_the_field_follows_the_star():
    _, rest = built()
    _, moving = built('star_velocity="[3.0, 0.0, -2.0] km / s"')
    v = (np.array([3.0, 0.0, -2.0]) * u.km / u.s).to_value(rest.units.unit("velocity"))
    # every particle and the star: the velocities at rest plus the boost (to the rounding of the sum)
    np.testing.assert_allclose(moving.state["velocity"], rest.state["velocity"] + v, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(moving.state["position"], rest.state["position"])
    np.testing.assert_array_equal(moving.state["charge_to_mass"], rest.state["charge_to_mass"])
    np.testing.assert_array_equal(moving.central_mass.velocity_code[0], v)
    assert moving.field.centre == "central_mass"
    centre, velocity = moving.field.centre_code(moving)
    np.testing.assert_array_equal(centre, np.zeros(3))
    np.testing.assert_array_equal(velocity, v)
    _, fixed_frame = built('star_velocity="[3.0, 0.0, -2.0] km / s"', 'field_centre="origin"')
    assert fixed_frame.field.centre == "origin" and not np.any(fixed_frame.field.centre_code(fixed_frame)[1])


def test_keplerian_footpoints_rotate_the_lines():
    # the field lines through the midplane at 1 au move at the Keplerian speed there (29.78 km/s)
    _, sim = built()
    drift = sim.field.field.drift_velocity([1.0, 0.0, 0.0] * u.AU)
    v_k = math.sqrt(const.G.value * const.M_sun.value / const.au.value) / 1e3
    assert drift[1].to_value(u.km / u.s) == pytest.approx(v_k, rel=1e-6)
