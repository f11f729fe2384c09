"""Background-field objects, charges and the wiring of the Lorentz piece into the Simulation.

Field values are checked against hand-written numpy formulas (independent of
the compiled evaluation), in physical units; the wiring tests check that a
scene without charged particles runs no magnetic pass and allocates nothing.
"""
import astropy.constants as const
import astropy.units as u
import numba
import numpy as np
import pytest

import diskjet
from diskjet.core import lorentz as core_lorentz
from diskjet.physics.fields import push as fields_push
from diskjet.units import UnitError, gyro_frequency
from helpers import one_thread  # noqa: F401 (applies to every test here)

UNITS = diskjet.UnitSystem(u.AU, u.M_sun)
CGS = diskjet.UnitSystem(u.cm, u.g, u.s)
RNG = np.random.default_rng(42)


def code(kind, units=UNITS):
    return units.unit(kind)


def random_points(n=200, scale=3.0):
    return RNG.uniform(-scale, scale, size=(n, 3))


def particles(pos, vel, qm=None, units=UNITS):
    pos = np.atleast_2d(np.asarray(pos, float))
    vel = np.atleast_2d(np.asarray(vel, float))
    kwargs = {}
    if qm is not None:
        kwargs["charge_to_mass"] = np.broadcast_to(np.asarray(qm, float), (len(pos),)) * code("charge_to_mass", units)
    return diskjet.Particles(position=pos * code("length", units), velocity=vel * code("velocity", units),
                             mass=1e-10 * code("mass", units), units=units, **kwargs)


def close(a, b, rtol=1e-12, atol=0.0):
    np.testing.assert_allclose(a, b, rtol=rtol, atol=atol)


# ------------------------------------------------------------------- hand formulas (numpy, AU and G)
def toroidal_by_hand(x, b0, r0, p, z0=None, profile="tanh", r_in=0.0):
    R = np.hypot(x[:, 0], x[:, 1])
    amp = b0 * (R / r0) ** (-p)
    if r_in > 0:
        amp = np.where(R >= r_in, amp, b0 * (r_in / r0) ** (-p) * R / r_in)
    f = {"tanh": lambda z: np.tanh(z / z0) if z0 else None, "sign": np.sign,
         "constant": np.ones_like}[profile](x[:, 2])
    phi_hat = np.c_[-x[:, 1], x[:, 0], np.zeros(len(x))] / R[:, None]
    return (amp * f)[:, None] * phi_hat


def dipole_by_hand(x, b_pole, r0):
    mu = 0.5 * b_pole * r0 ** 3
    r = np.linalg.norm(x, axis=1)[:, None]
    zhat = np.array([0.0, 0.0, 1.0])
    return mu * (3.0 * x[:, 2:3] * x / r ** 5 - zhat / r ** 3)


# ------------------------------------------------------------------------------ field values
def test_uniform_field_value_in_any_units():
    field = diskjet.UniformField(B=[1.0, -2.0, 3.0] * u.uT)
    values = field.evaluate(random_points() * u.pc)
    assert values.unit == u.G
    close(values.to_value(u.uT), np.broadcast_to([1.0, -2.0, 3.0], values.shape))
    assert field.reference_strength.to_value(u.uT) == pytest.approx(np.sqrt(14.0), rel=1e-14)
    # one point gives one vector; another output unit on request
    assert field.evaluate([1, 2, 3] * u.km, unit=u.T).shape == (3,)
    close(field.evaluate([1, 2, 3] * u.km, unit=u.T).value, [1e-6, -2e-6, 3e-6])


@pytest.mark.parametrize("profile", ["tanh", "sign", "constant"])
def test_toroidal_field_against_hand_formula(profile):
    x = random_points()
    field = diskjet.ToroidalField(B0=2.5 * u.mG, reference_radius=1.5 * u.AU, power_law_index=1.3,
                                  scale_height=0.4 * u.AU, profile=profile)
    expected = toroidal_by_hand(x, 2.5e-3, 1.5, 1.3, 0.4, profile)
    close(field.evaluate(x * u.AU).to_value(u.G), expected, rtol=1e-12, atol=1e-18)
    # the same physical point given in km, evaluated in another unit system, gives the same field
    in_km = field.evaluate((x * u.AU).to(u.km), units=CGS)
    close(in_km.to_value(u.G), expected, rtol=1e-11, atol=1e-18)
    # purely azimuthal, and for the antisymmetric profiles odd in z
    B = field.evaluate(x * u.AU).to_value(u.G)
    close(np.sum(B * x, axis=1) - B[:, 2] * x[:, 2], 0.0, atol=1e-18)
    assert np.all(B[:, 2] == 0.0)
    mirrored = field.evaluate(x * [1, 1, -1] * u.AU).to_value(u.G)
    sign = 1.0 if profile == "constant" else -1.0
    close(mirrored, sign * B, rtol=1e-13, atol=1e-18)


def test_toroidal_field_inner_radius_and_axis():
    field = diskjet.ToroidalField(B0=1 * u.G, reference_radius=1 * u.AU, power_law_index=1, profile="sign",
                                  inner_radius=0.2 * u.AU)
    # inside R_in the amplitude falls linearly to 0; continuous at R_in; 0 on the axis
    by = field.evaluate([[0.1, 0, 1], [0.2, 0, 1], [0.2 + 1e-12, 0, 1], [0.4, 0, 1], [0, 0, 1]] * u.AU)[:, 1]
    close(by.to_value(u.G), [2.5, 5.0, 5.0, 2.5, 0.0], rtol=1e-10)
    # below the plane the field reverses; in the plane (sign profile) it vanishes
    close(field.evaluate([0.4, 0, -1] * u.AU).to_value(u.G), [0, -2.5, 0], rtol=1e-14)
    close(field.evaluate([0.4, 0, 0] * u.AU).to_value(u.G), [0, 0, 0])


def test_vertical_and_helical_fields():
    x = random_points()
    R = np.hypot(x[:, 0], x[:, 1])
    vertical = diskjet.VerticalField(B0=-3 * u.uG, reference_radius=2 * u.AU, power_law_index=0.5,
                                     inner_radius=0.5 * u.AU)
    expected = -3e-6 * (np.maximum(R, 0.5) / 2.0) ** -0.5
    B = vertical.evaluate(x * u.AU).to_value(u.G)
    close(B[:, 2], expected, rtol=1e-13)
    assert np.all(B[:, :2] == 0.0)
    close(diskjet.VerticalField(B0=1 * u.mG).evaluate(x * u.AU).to_value(u.mG), np.broadcast_to([0, 0, 1], x.shape))
    helical = diskjet.HelicalField(B_phi=2 * u.mG, B_z=-1 * u.mG, reference_radius=1 * u.AU, scale_height=0.3 * u.AU,
                                   vertical_power_law_index=1, inner_radius=0.1 * u.AU)
    expected = toroidal_by_hand(x, 2e-3, 1.0, 1.0, 0.3, "tanh")
    expected[:, 2] = -1e-3 * (np.maximum(R, 0.1) / 1.0) ** -1
    close(helical.evaluate(x * u.AU).to_value(u.G), expected, rtol=1e-12, atol=1e-18)
    assert helical.reference_strength.to_value(u.mG) == pytest.approx(np.sqrt(5.0))


def test_dipole_field_against_hand_formula_and_vacuum():
    x = random_points() + [0, 0, 0.01]
    x = x[np.linalg.norm(x, axis=1) > 0.5]
    field = diskjet.DipoleField(B0=1 * u.kG, reference_radius=0.1 * u.AU)
    close(field.evaluate(x * u.AU).to_value(u.G), dipole_by_hand(x, 1e3, 0.1), rtol=1e-12)
    close(field.evaluate([0, 0, 0.1] * u.AU).to_value(u.G), [0, 0, 1e3], rtol=1e-14)   # pole at R0: B0
    close(field.evaluate([0.1, 0, 0] * u.AU).to_value(u.G), [0, 0, -500], rtol=1e-14)  # equator at R0: -B0/2

    # divergence- and curl-free outside the source (central differences, error ~ eps^2)
    def jacobian(point, eps=1e-4):
        cols = []
        for k in range(3):
            d = np.zeros(3)
            d[k] = eps
            plus, minus = field.evaluate((point + d) * u.AU).value, field.evaluate((point - d) * u.AU).value
            cols.append((plus - minus) / (2 * eps))
        return np.array(cols).T  # J[i, k] = dB_i / dx_k

    for point in ([0.3, 0.2, 0.4], [-0.5, 0.1, -0.2]):
        J = jacobian(np.array(point))
        scale = np.abs(J).max()
        assert abs(np.trace(J)) < 1e-6 * scale
        assert np.abs(J - J.T).max() < 1e-6 * scale
    # inside the inner radius: uniform, 2 mu / r_in^3
    inner = diskjet.DipoleField(B0=1 * u.kG, reference_radius=0.1 * u.AU, inner_radius=0.05 * u.AU)
    close(inner.evaluate([[0.01, 0.02, -0.01], [0, 0, 0]] * u.AU).to_value(u.G), [[0, 0, 8e3], [0, 0, 8e3]])


def test_split_monopole_field():
    x = random_points()
    field = diskjet.SplitMonopoleField(B0=4 * u.mG, reference_radius=2 * u.AU)
    r = np.linalg.norm(x, axis=1)[:, None]
    close(field.evaluate(x * u.AU).to_value(u.G), 4e-3 * (2 / r) ** 2 * np.sign(x[:, 2:3]) * x / r, rtol=1e-12)
    smooth = diskjet.SplitMonopoleField(B0=4 * u.mG, reference_radius=2 * u.AU, scale_height=0.5 * u.AU,
                                        inner_radius=1 * u.AU)
    expected = np.where(r >= 1, 4e-3 * (2 / r) ** 2, 4e-3 * 4 * r) * np.tanh(x[:, 2:3] / 0.5) * x / r
    close(smooth.evaluate(x * u.AU).to_value(u.G), expected, rtol=1e-12)


def test_fields_add_up():
    a = diskjet.ToroidalField(B0=1 * u.mG, reference_radius=1 * u.AU, scale_height=0.1 * u.AU)
    b = diskjet.DipoleField(B0=10 * u.mG, reference_radius=0.5 * u.AU, inner_radius=0.1 * u.AU)
    c = diskjet.UniformField(B=[0.1, 0, 0.2] * u.mG)
    x = random_points() * u.AU
    total = a + b + c
    assert isinstance(total, diskjet.FieldSum) and len(total.terms) == 3  # nested sums are flattened
    close(total.evaluate(x).value, (a.evaluate(x) + b.evaluate(x) + c.evaluate(x)).value, rtol=1e-12, atol=1e-18)
    close(sum([a, b, c]).evaluate(x).value, total.evaluate(x).value)
    with pytest.raises(TypeError):
        a + 1.0
    with pytest.raises(TypeError, match="field_strength"):
        total.reference_strength
    assert total.to_dict()["terms"][0]["type"] == "ToroidalField"


# ---------------------------------------------------------------------------- custom fields
@numba.njit
def _toroidal_in_mG(x, y, z):
    # B_phi = 1 mG (R / 1 AU)^-1 tanh(z / 0.1 AU), with positions in AU
    R = (x * x + y * y) ** 0.5
    amp = np.tanh(z / 0.1) / R
    return -amp * y / R, amp * x / R, 0.0


@numba.njit
def _uniform_code(x, y, z):
    return 0.0, 0.0, 2.0


def test_custom_field_matches_the_preset_it_copies():
    preset = diskjet.ToroidalField(B0=1 * u.mG, reference_radius=1 * u.AU, scale_height=0.1 * u.AU)
    custom = diskjet.CustomField(_toroidal_in_mG, length_unit=u.AU, field_unit=u.mG)
    x = random_points() * u.AU
    close(custom.evaluate(x).value, preset.evaluate(x).value, rtol=1e-12, atol=1e-18)
    # in another unit system the scale factors carry the units
    close(custom.evaluate(x.to(u.cm), units=CGS).value, preset.evaluate(x).value, rtol=1e-11, atol=1e-18)
    # a custom field adds to presets
    extra = diskjet.VerticalField(B0=0.5 * u.mG)
    close((custom + extra).evaluate(x).value, (preset + extra).evaluate(x).value, rtol=1e-12, atol=1e-18)


def test_custom_field_in_code_units_pushes_like_the_preset():
    # the same uniform field given both ways: the charged orbits agree to round-off
    runs = []
    for field in (diskjet.CustomField(_uniform_code), diskjet.UniformField(B=[0, 0, 2.0] * code("magnetic_field"))):
        sim = diskjet.Simulation(particles([[1, 0, 0], [0, 1, 0]], [[0.3, 0.2, 0.1], [0, -1, 0.5]], qm=[1.5, -2.0]),
                                 units=UNITS, field=field)
        sim.evolve(t_end=3 * code("time"))
        runs.append(sim.state["position"].copy())
    close(runs[0], runs[1], rtol=0, atol=1e-13)
    with pytest.raises(UnitError, match="code units"):
        diskjet.CustomField(_uniform_code).evaluate([1, 0, 0] * u.AU)
    value = diskjet.CustomField(_uniform_code).evaluate([1, 0, 0] * u.AU, units=UNITS)
    close(value.to_value(u.G), [0, 0, 2.0])


def test_custom_field_errors():
    with pytest.raises(TypeError, match="numba.njit"):
        diskjet.CustomField(lambda x, y, z: (0.0, 0.0, 1.0))

    @numba.njit
    def two_components(x, y, z):
        return x, y

    with pytest.raises(TypeError, match="Bx, By, Bz"):
        diskjet.CustomField(two_components)
    with pytest.raises(UnitError, match="CustomField.field_unit"):
        diskjet.CustomField(_uniform_code, length_unit=u.AU, field_unit=u.km)


# ----------------------------------------------------------------------------- wrong inputs
@pytest.mark.parametrize("make, name", [
    (lambda: diskjet.ToroidalField(B0=1 * u.C / u.kg, reference_radius=1 * u.AU, scale_height=0.1 * u.AU),
     "ToroidalField.B0"),
    (lambda: diskjet.ToroidalField(B0=1 * u.G, reference_radius=1 * u.G, scale_height=0.1 * u.AU),
     "ToroidalField.reference_radius"),
    (lambda: diskjet.ToroidalField(B0=1.0, reference_radius=1 * u.AU, scale_height=0.1 * u.AU), "ToroidalField.B0"),
    (lambda: diskjet.UniformField(B=[0, 0, 1] * u.C / u.kg), "UniformField.B"),
    (lambda: diskjet.VerticalField(B0="1 km"), "VerticalField.B0"),
    (lambda: diskjet.DipoleField(B0=1 * u.G, reference_radius=1 * u.s), "DipoleField.reference_radius"),
    (lambda: diskjet.HelicalField(B_phi=1 * u.G, B_z=1 * u.erg, reference_radius=1 * u.AU, profile="sign"),
     "HelicalField.B_z"),
    (lambda: diskjet.SplitMonopoleField(B0=1 * u.G, reference_radius=1 * u.AU, scale_height=1 * u.G),
     "SplitMonopoleField.scale_height"),
])
def test_wrong_unit_names_the_parameter(make, name):
    with pytest.raises(UnitError, match=name.replace(".", r"\.")):
        make()


def test_other_bad_inputs():
    with pytest.raises(ValueError, match="3 components"):
        diskjet.UniformField(B=[0, 1] * u.G)
    with pytest.raises(ValueError, match="scale_height is required"):
        diskjet.ToroidalField(B0=1 * u.G, reference_radius=1 * u.AU)
    with pytest.raises(ValueError, match="inner_radius is required"):
        diskjet.VerticalField(B0=1 * u.G, reference_radius=1 * u.AU, power_law_index=1)
    with pytest.raises(ValueError, match="reference_radius is required"):
        diskjet.VerticalField(B0=1 * u.G, power_law_index=-1)
    with pytest.raises(ValueError, match="did you mean 'scale_height'"):
        diskjet.ToroidalField(B0=1 * u.G, reference_radius=1 * u.AU, scale_hight=0.1 * u.AU)
    with pytest.raises(ValueError, match="profile"):
        diskjet.ToroidalField(B0=1 * u.G, reference_radius=1 * u.AU, scale_height=1 * u.AU, profile="odd")
    with pytest.raises(TypeError, match="magnetic field"):
        diskjet.Lorentz(1 * u.G)
    with pytest.raises(ValueError, match="gyration_factor"):
        diskjet.Lorentz(diskjet.VerticalField(B0=1 * u.G), gyration_factor=-1.0)
    with pytest.raises(ValueError, match="rotation"):
        diskjet.Lorentz(diskjet.VerticalField(B0=1 * u.G), rotation="leapfrog")
    with pytest.raises(ValueError, match="shape"):
        diskjet.VerticalField(B0=1 * u.G).evaluate([1, 2] * u.AU)


# ------------------------------------------------------------------------- code units of the push
def test_code_gyro_frequency_is_q_over_m_times_b():
    # a proton in 1 G gyrates at 9.58e3 rad/s; in cgs code units with a 1 mG field unit the code product
    # (q/m)_code * B_code must give the same frequency in code 1/s
    units = diskjet.UnitSystem(u.cm, u.g, u.s, magnetic_field=1 * u.mG)
    qm = (const.e.si / const.m_p).to(u.C / u.kg)
    p = diskjet.Particles(position=[[1.0, 0, 0]] * u.cm, velocity=[[0, 1.0, 0]] * u.cm / u.s, mass=1 * u.g,
                          charge_to_mass=qm, units=units)
    field = diskjet.UniformField(B=[0, 0, 1] * u.G)
    sim = diskjet.Simulation(p, units=units, field=field)
    kinds, params, _ = field.code(units)
    assert params[0, 2] == pytest.approx(1000.0, rel=1e-14)  # 1 G in code units of 1 mG
    piece = sim.field._pusher()
    w = piece.max_gyrofrequency(sim)
    assert w == pytest.approx(gyro_frequency(qm, 1 * u.G).to_value(1 / u.s), rel=1e-12)
    assert w == pytest.approx(9.58e3, rel=1e-3)
    assert sim.timestep.to_value(u.s) == pytest.approx(fields_push.DEFAULT_GYRATION_FACTOR / w, rel=1e-12)


def test_gyration_step_criterion_can_be_switched_off():
    field = diskjet.UniformField(B=[0, 0, 4.0] * code("magnetic_field"))
    sim = diskjet.Simulation(particles([0, 0, 0], [1, 0, 0], qm=-0.5), units=UNITS,
                             field=diskjet.Lorentz(field, gyration_factor=0.2))
    assert sim.timestep.to_value(code("time")) == pytest.approx(0.2 / 2.0, rel=1e-14)
    sim = diskjet.Simulation(particles([0, 0, 0], [1, 0, 0], qm=-0.5), units=UNITS,
                             field=diskjet.Lorentz(field, gyration_factor=None))
    with pytest.raises(diskjet.SimulationError, match="no time-step criterion"):
        sim.timestep
    sim = diskjet.Simulation(particles([0, 0, 0], [1, 0, 0], qm=-0.5), units=UNITS, field=field,
                             timestepping=diskjet.TimeStepping(max_step=0.01 * code("time")))
    assert sim.timestep.to_value(code("time")) == pytest.approx(0.01)


# ------------------------------------------------------------------------------- charges
def test_charge_to_mass_for_magnetisation():
    field = diskjet.ToroidalField(B0=3 * u.mG, reference_radius=2 * u.AU, scale_height=0.05 * u.AU)
    qm = diskjet.charge_to_mass_for_magnetisation(100.0, 1 * u.M_sun, 2 * u.AU, field)
    omega_k = np.sqrt(const.G * u.M_sun / (2 * u.AU) ** 3)
    assert (gyro_frequency(qm, 3 * u.mG) / omega_k).to_value(u.one) == pytest.approx(100.0, rel=1e-12)
    assert qm.unit == u.C / u.kg
    # sign of the magnetisation = sign of the charge; arrays give one value each; a Quantity strength works
    many = diskjet.charge_to_mass_for_magnetisation([-10.0, 0.0, 50.0], 1 * u.M_sun, 2 * u.AU, 3 * u.mG)
    close(many.value, [-0.1 * qm.value, 0.0, 0.5 * qm.value], rtol=1e-12)
    # in a simulation: a particle at R0 well above the plane (f = 1) gyrates 100 times per orbital radian
    p = diskjet.Particles(position=[[2.0, 0.0, 1.0]] * u.AU, velocity=[[0, 0.5, 0]] * u.km / u.s,
                          mass=1e-10 * u.M_sun, charge_to_mass=qm, units=UNITS)
    sim = diskjet.Simulation(p, units=UNITS, field=field)
    w = sim.field._pusher().max_gyrofrequency(sim)
    assert w / np.sqrt(1.0 / 2.0 ** 3) == pytest.approx(100.0 * np.tanh(20.0), rel=1e-9)
    with pytest.raises(UnitError, match="central_mass"):
        diskjet.charge_to_mass_for_magnetisation(1.0, 1 * u.AU, 2 * u.AU, field)
    with pytest.raises(UnitError, match="field_strength"):
        diskjet.charge_to_mass_for_magnetisation(1.0, 1 * u.M_sun, 2 * u.AU, 1 * u.C / u.kg)


def test_charge_to_mass_by_region():
    pos = np.array([[1, 0, 0.2], [1, 0, -0.2], [5, 0, 0.0], [0.5, 0, 0.0]]) * u.AU
    qm = diskjet.charge_to_mass_by_region(pos, [
        (lambda p: np.hypot(p[:, 0], p[:, 1]) < 2 * u.AU, 1e-3 * u.C / u.g),       # inner disk
        (np.array([False, True, False, False]), -2 * u.C / u.kg),                  # override: one particle
    ], default=0.5 * u.C / u.kg)
    close(qm.to_value(u.C / u.kg), [1.0, -2.0, 0.5, 1.0])
    per_particle = diskjet.charge_to_mass_by_region(pos, [(pos[:, 2] > 0, np.arange(4) * u.C / u.kg)])
    close(per_particle.value, [0.0, 0.0, 0.0, 0.0])
    close(diskjet.charge_to_mass_by_region(pos, [(pos[:, 2] >= 0, np.arange(4) * u.C / u.kg)]).value, [0, 0, 2, 3])
    with pytest.raises(ValueError, match="shape"):
        diskjet.charge_to_mass_by_region(pos, [(np.array([True]), 1 * u.C / u.kg)])
    with pytest.raises(UnitError, match=r"regions\[0\] value"):
        diskjet.charge_to_mass_by_region(pos, [(pos[:, 2] > 0, 1 * u.G)])


# ---------------------------------------------------- nothing runs or exists without charges
def _free_run(field, qm, monkeypatch=None):
    sim = diskjet.Simulation(particles([[1, 0, 0], [0, 2, 0]], [[0, 1, 0], [-0.5, 0, 0.1]], qm=qm), units=UNITS,
                             field=field, timestepping=diskjet.TimeStepping(max_step=0.01 * code("time")))
    sim.evolve(t_end=0.2 * code("time"))
    return sim


@pytest.mark.parametrize("qm", [None, 0.0])
def test_no_charged_particle_no_magnetic_pass_no_arrays(qm, monkeypatch):
    field = diskjet.ToroidalField(B0=1 * u.G, reference_radius=1 * u.AU, scale_height=0.1 * u.AU)
    reference = _free_run(None, qm)

    def forbidden(*args):
        raise AssertionError("a magnetic pass ran without charged particles")

    for name in ("rotation_half_kick", "gyration_vectors", "field_values"):
        monkeypatch.setattr(core_lorentz, name, forbidden)
    sim = _free_run(field, qm)
    assert set(sim.state) == set(reference.state)
    assert not any("field" in name or "lorentz" in name or "magnetic" in name for name in sim.state)
    assert sim.field.half_kick(sim, 0.01) is False
    assert sim.field.timestep(sim) == np.inf
    # the neutral orbits are those of a run without a field, bit for bit
    assert np.array_equal(sim.state["position"], reference.state["position"])
    assert np.array_equal(sim.state["velocity"], reference.state["velocity"])


def test_neutral_particles_in_a_charged_run_get_the_plain_kick():
    field = diskjet.UniformField(B=[0, 0, 3.0] * code("magnetic_field"))
    reference = _free_run(None, [0.0, 0.0])
    sim = _free_run(field, [0.0, 1.0])
    assert fields_push.RESIDUAL in sim.state  # charged runs carry the round-off residual of |v|^2
    assert np.array_equal(sim.state["position"][0], reference.state["position"][0])
    assert not np.allclose(sim.state["position"][1], reference.state["position"][1])


def test_the_field_is_evaluated_once_per_step(monkeypatch):
    # both half kicks at one position (end of a step, start of the next) and the gyration step share one
    # evaluation of (q/m) B; the result is bit for bit that of evaluating it at every use
    field = diskjet.HelicalField(B_phi=3 * code("magnetic_field"), B_z=1 * code("magnetic_field"),
                                 reference_radius=1 * u.AU, scale_height=0.2 * u.AU)
    calls = []
    evaluate = core_lorentz.gyration_vectors

    def counted(*args):
        calls.append(1)
        return evaluate(*args)

    monkeypatch.setattr(core_lorentz, "gyration_vectors", counted)
    sim = _free_run(field, [1.0, -2.0])
    assert len(calls) == sim.steps_taken + 1   # one per step and one at the start
    always = diskjet.Lorentz(field)
    original = always._gyration_vectors

    def uncached(sim_, b):
        b.fresh = False
        original(sim_, b)

    always._gyration_vectors = uncached
    again = _free_run(always, [1.0, -2.0])
    assert len(calls) > 3 * sim.steps_taken
    assert np.array_equal(again.state["position"], sim.state["position"])
    assert np.array_equal(again.state["velocity"], sim.state["velocity"])


def test_a_checkpoint_restarts_a_charged_run_bit_for_bit(tmp_path):
    field = diskjet.ToroidalField(B0=2 * code("magnetic_field"), reference_radius=1 * u.AU, scale_height=0.1 * u.AU)

    def build():
        return diskjet.Simulation(particles([[1, 0, 0.1], [0, 2, -0.2]], [[0, 1, 0], [-0.5, 0, 0.1]], qm=[3.0, -1.0]),
                                  units=UNITS, field=field)

    sim = build()
    for _ in range(20):
        sim.step()
    sim.save_checkpoint(tmp_path / "run.npz")
    for _ in range(30):
        sim.step()
    again = build().load_checkpoint(tmp_path / "run.npz")
    for _ in range(30):
        again.step()
    for name in ("position", "velocity", fields_push.RESIDUAL):
        assert np.array_equal(again.state[name], sim.state[name])
    assert again.time_code == sim.time_code


def test_removing_the_charged_particles_stops_the_pass():
    field = diskjet.UniformField(B=[0, 0, 3.0] * code("magnetic_field"))
    sim = _free_run(field, [0.0, 1.0])
    assert sim.field.half_kick(sim, 0.0) is True
    sim.remove_particles(np.array([False, True]))
    assert sim.field.half_kick(sim, 0.0) is False
    assert sim.field.timestep(sim) == np.inf


def test_one_field_object_in_two_simulations():
    field = diskjet.UniformField(B=[0, 0, 1.0] * code("magnetic_field"))
    a = diskjet.Simulation(particles([0, 0, 0], [1, 0, 0], qm=1.0), units=UNITS, field=field)
    b = diskjet.Simulation(particles([0, 0, 0], [1, 0, 0], qm=0.0), units=UNITS, field=field,
                           timestepping=diskjet.TimeStepping(max_step=0.1 * code("time")))
    a.step()
    b.step()
    assert field.half_kick(a, 0.0) is True and field.half_kick(b, 0.0) is False


def test_charged_gas_with_hydro_runs_and_keeps_arrays_in_step():
    # a small isothermal box of charged and neutral gas in a uniform field: the Morton reordering of the
    # hydro run permutes the residual with the other arrays (charged ids keep their q/m and residual);
    # on every thread there is
    numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    n = 10
    g = (np.arange(n) + 0.5) / n
    pos = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
    pos += RNG.uniform(-0.05, 0.05, pos.shape) / n
    vel = RNG.normal(0, 0.1, pos.shape)
    qm = np.where(np.arange(len(pos)) % 2 == 0, 30.0, 0.0)
    units = UNITS
    p = diskjet.Particles(position=pos * code("length"), velocity=vel * code("velocity"),
                          mass=1e-6 / len(pos) * code("mass"), charge_to_mass=qm * code("charge_to_mass"), units=units)
    sim = diskjet.Simulation(p, units=units,
                             hydro=diskjet.Hydro(eos=diskjet.Isothermal(sound_speed=0.05 * code("velocity"))),
                             boundary=diskjet.PeriodicBox(lower=[0, 0, 0] * u.AU, upper=[1, 1, 1] * u.AU),
                             field=diskjet.UniformField(B=[0, 0, 1.0] * code("magnetic_field")))
    assert sim.timestep.to_value(code("time")) <= 0.1 / 30.0 * (1 + 1e-12)
    for _ in range(5):
        sim.step()
    s = sim.state
    close(s["charge_to_mass"], np.where(s["ids"] % 2 == 0, 30.0, 0.0))
    assert np.all(s[fields_push.RESIDUAL][s["charge_to_mass"] == 0] == 0.0)
    # the residual is a round-off of |v|^2: at most a few units in its last place
    assert np.all(np.abs(s[fields_push.RESIDUAL]) <= 4 * np.finfo(float).eps * np.sum(s["velocity"] ** 2, axis=1))
    assert np.all(np.isfinite(s["velocity"]))
