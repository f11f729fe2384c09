"""Tests for diskjet.units: code-unit conversion at the physical boundary."""

import math

import numpy as np
import pytest
import astropy.constants as const
import astropy.units as u
from astropy.tests.helper import assert_quantity_allclose
from hypothesis import given, settings, strategies as st

from diskjet.units import (
    KINDS,
    UnitError,
    UnitSystem,
    gyro_frequency,
    parse_quantity,
    require_quantity,
)

ASTRO = UnitSystem(u.AU, u.solMass)
CGS = UnitSystem(u.cm, u.g, u.s)
GALACTIC = UnitSystem(1 * u.kpc, 1e10 * u.solMass, magnetic_field=1e-6 * u.G)
SYSTEMS = [ASTRO, CGS, GALACTIC, UnitSystem(10 * u.pc, 1e6 * u.solMass, 1 * u.Myr)]

# Physical input units for each kind (several per kind, mixing SI, cgs, astro).
INPUT_UNITS = {
    "length": [u.AU, u.cm, u.pc, u.km],
    "mass": [u.solMass, u.g, u.kg, u.M_earth],
    "time": [u.yr, u.s, u.Myr, u.day],
    "velocity": [u.km / u.s, u.cm / u.s, u.AU / u.yr],
    "acceleration": [u.m / u.s**2, u.cm / u.s**2, u.pc / u.Myr**2],
    "specific_energy": [u.erg / u.g, u.J / u.kg, (u.km / u.s) ** 2],
    "energy": [u.erg, u.J, u.eV],
    "power": [u.erg / u.s, u.W, u.solLum],
    "density": [u.g / u.cm**3, u.solMass / u.pc**3, u.kg / u.m**3],
    "surface_density": [u.g / u.cm**2, u.solMass / u.pc**2],
    "pressure": [u.dyn / u.cm**2, u.Pa, u.bar],
    "momentum": [u.g * u.cm / u.s, u.kg * u.m / u.s],
    "angular_momentum": [u.g * u.cm**2 / u.s, u.solMass * u.AU**2 / u.yr],
    "specific_angular_momentum": [u.cm**2 / u.s, u.km * u.kpc / u.s],
    "mass_rate": [u.solMass / u.yr, u.g / u.s],
    "frequency": [1 / u.s, u.Hz, 1 / u.yr, u.rad / u.s, u.deg / u.day],
    "magnetic_field": [u.G, u.T, u.uG],
    "charge_to_mass": [u.C / u.kg, u.C / u.g],
    "dimensionless": [u.dimensionless_unscaled, u.percent],
}


def _equiv(kind):
    return u.dimensionless_angles() if kind == "frequency" else []


def _assert_same(a, b, kind, rtol=1e-12):
    ref = KINDS[kind].reference
    np.testing.assert_allclose(
        a.to_value(ref, _equiv(kind)), b.to_value(ref, _equiv(kind)), rtol=rtol, atol=0
    )


def test_input_units_cover_every_kind():
    assert set(INPUT_UNITS) == set(KINDS)


# --------------------------------------------------------------- base sizes


def test_one_year_is_two_pi_code_times():
    t = ASTRO.to_code(1 * u.yr, "time", "t")
    assert t == pytest.approx(2 * math.pi, rel=1e-4)


def test_G_is_exactly_one_when_time_derived():
    assert ASTRO.G == 1.0
    assert GALACTIC.G == 1.0
    assert ASTRO.time_from_G
    g = (const.G * ASTRO.time**2 * ASTRO.mass / ASTRO.length**3).decompose()
    assert g.value == pytest.approx(1.0, rel=1e-12)


def test_G_in_cgs_with_time_given():
    assert isinstance(CGS.G, float)
    assert CGS.G == pytest.approx(6.674e-8, rel=1e-3)
    assert not CGS.time_from_G
    # G as a physical quantity converts to the same code number
    assert CGS.to_code(const.G * u.g * u.s**2 / u.cm**3, "dimensionless", "G") == pytest.approx(
        CGS.G, rel=1e-12
    )


def test_base_attributes_are_quantities():
    for name in ("length", "mass", "time", "magnetic_field"):
        assert isinstance(getattr(ASTRO, name), u.Quantity)
    assert_quantity_allclose(ASTRO.length, 1 * u.AU)
    assert_quantity_allclose(ASTRO.mass, 1 * u.solMass)
    assert_quantity_allclose(ASTRO.magnetic_field, 1 * u.G)
    assert_quantity_allclose(GALACTIC.length, 1 * u.kpc)
    assert_quantity_allclose(GALACTIC.magnetic_field, 1e-6 * u.G)


def test_quantity_and_scaled_unit_base_sizes_agree():
    a = UnitSystem(10 * u.pc, 1e6 * u.solMass)
    b = UnitSystem(u.Unit(10 * u.pc), u.Unit(1e6 * u.solMass))
    c = UnitSystem("10 pc", "1e6 solMass")
    assert a == b == c
    assert a.to_code(10 * u.pc, "length", "r") == pytest.approx(1.0, rel=1e-14)


def test_velocity_code_unit_au_msun():
    v = ASTRO.to_physical(1.0, "velocity", unit=u.km / u.s)
    assert v.unit == u.km / u.s
    assert v.value == pytest.approx(29.78, rel=1e-3)


@pytest.mark.parametrize(
    "kwargs, fragment",
    [
        (dict(length=3 * u.solMass, mass=u.solMass), "UnitSystem length must be a length, got 3.0 solMass"),
        (dict(length=u.AU, mass=u.km), "UnitSystem mass must be a mass"),
        (dict(length=u.AU, mass=u.solMass, time=u.AU), "UnitSystem time must be a time"),
        (dict(length=u.AU, mass=u.solMass, magnetic_field=u.s), "UnitSystem magnetic_field"),
        (dict(length=-1 * u.AU, mass=u.solMass), "length must be finite and > 0"),
        (dict(length=0 * u.AU, mass=u.solMass), "length must be finite and > 0"),
        (dict(length=u.AU, mass=np.inf * u.solMass), "mass must be finite and > 0"),
        (dict(length=1.0, mass=u.solMass), "UnitSystem length"),
    ],
)
def test_unit_system_rejects_bad_base_sizes(kwargs, fragment):
    with pytest.raises(UnitError, match=fragment.replace("(", r"\(").replace(")", r"\)")):
        UnitSystem(**kwargs)


# ------------------------------------------------------------------ unit()


def test_unit_kinds_have_expected_physical_types():
    for system in SYSTEMS:
        for kind, info in KINDS.items():
            unit = system.unit(kind)
            assert isinstance(unit, u.UnitBase)
            assert unit.is_equivalent(info.reference), kind


def test_unit_composition():
    assert ASTRO.unit("length") == u.AU
    assert ASTRO.unit("density") == u.solMass / u.AU**3
    assert ASTRO.unit("frequency").to(1 / u.s) == pytest.approx(
        1 / ASTRO.time.to_value(u.s), rel=1e-12
    )
    expected_e = (ASTRO.mass * ASTRO.length**2 / ASTRO.time**2).to_value(u.J)
    assert ASTRO.unit("energy").to(u.J) == pytest.approx(expected_e, rel=1e-12)
    expected_c2m = (1 / (ASTRO.time * ASTRO.magnetic_field)).to_value(u.C / u.kg)
    assert ASTRO.unit("charge_to_mass").to(u.C / u.kg) == pytest.approx(expected_c2m, rel=1e-12)
    assert set(ASTRO.unit("charge_to_mass").bases) == {u.C, u.kg}
    assert CGS.unit("pressure").to(u.dyn / u.cm**2) == pytest.approx(1.0, rel=1e-12)
    assert ASTRO.unit("dimensionless") == u.dimensionless_unscaled


def test_unknown_kind_lists_valid_kinds():
    with pytest.raises(ValueError, match="specific_energy") as info:
        ASTRO.unit("spin")
    assert "spin" in str(info.value)
    with pytest.raises(ValueError, match="charge_to_mass"):
        ASTRO.to_code(1 * u.AU, "distance", "r")
    with pytest.raises(ValueError, match="valid kinds"):
        ASTRO.to_physical(1.0, "distance")


# ---------------------------------------------------------------- round trips

_magnitude = st.floats(min_value=-30, max_value=30, allow_nan=False).map(lambda e: 10.0**e)
_sign = st.sampled_from([1.0, -1.0])
_kind = st.sampled_from(sorted(KINDS))


@settings(max_examples=300, deadline=None)
@given(
    kind=_kind,
    magnitude=_magnitude,
    sign=_sign,
    system=st.sampled_from(SYSTEMS),
    unit_index=st.integers(min_value=0, max_value=10),
)
def test_round_trip_scalar(kind, magnitude, sign, system, unit_index):
    units = INPUT_UNITS[kind]
    q = sign * magnitude * units[unit_index % len(units)]
    code = system.to_code(q, kind, "x")
    assert type(code) is float
    back = system.to_physical(code, kind)
    assert back.unit == system.unit(kind)
    _assert_same(back, q, kind)
    again = system.to_physical(code, kind, unit=q.unit)
    assert again.unit == q.unit
    assert again.value == pytest.approx(q.value, rel=1e-12)


@settings(max_examples=50, deadline=None)
@given(
    kind=_kind,
    exponents=st.lists(st.floats(min_value=-30, max_value=30), min_size=1, max_size=8),
    system=st.sampled_from(SYSTEMS),
)
def test_round_trip_array(kind, exponents, system):
    values = np.array([(-1) ** i * 10.0**e for i, e in enumerate(exponents)])
    q = values * INPUT_UNITS[kind][0]
    code = system.to_code(q, kind, "x")
    assert isinstance(code, np.ndarray) and code.dtype == np.float64
    assert code.shape == values.shape
    _assert_same(system.to_physical(code, kind), q, kind)


def test_round_trip_every_kind_explicitly():
    # Every kind, with a unit that differs from the code unit.
    for kind, units in INPUT_UNITS.items():
        for unit in units:
            q = 3.7 * unit
            _assert_same(ASTRO.to_physical(ASTRO.to_code(q, kind, "x"), kind), q, kind)


def test_to_code_values():
    assert ASTRO.to_code(1 * u.AU, "length", "r") == 1.0
    assert ASTRO.to_code(1.5e13 * u.cm, "length", "r") == pytest.approx(1.00268, rel=1e-5)
    assert ASTRO.to_code(2 * u.solMass / u.AU**3, "density", "rho") == pytest.approx(2.0, rel=1e-14)
    assert CGS.to_code(1 * u.km / u.s, "velocity", "v") == pytest.approx(1e5, rel=1e-14)
    assert CGS.to_code(1 * u.T, "magnetic_field", "B") == pytest.approx(1e4, rel=1e-14)


def test_frequency_accepts_angular_units():
    a = ASTRO.to_code(2 * math.pi * u.rad / u.yr, "frequency", "omega")
    b = ASTRO.to_code(2 * math.pi / u.yr, "frequency", "omega")
    assert a == pytest.approx(b, rel=1e-14)
    assert a == pytest.approx(1.0, rel=1e-4)
    with pytest.raises(UnitError, match="omega"):
        ASTRO.to_code(1 * u.rad, "frequency", "omega")


def test_magnetic_field_gauss_or_tesla():
    assert ASTRO.to_code(1 * u.T, "magnetic_field", "B") == pytest.approx(1e4, rel=1e-14)
    assert GALACTIC.to_code(3 * u.uG, "magnetic_field", "B") == pytest.approx(3.0, rel=1e-12)


def test_charge_to_mass_c_per_g():
    a = ASTRO.to_code(1 * u.C / u.g, "charge_to_mass", "q_over_m")
    b = ASTRO.to_code(1000 * u.C / u.kg, "charge_to_mass", "q_over_m")
    assert a == pytest.approx(b, rel=1e-14)


# ------------------------------------------------------------ error messages


@pytest.mark.parametrize(
    "value, kind, label",
    [
        (3.0 * u.solMass, "length", "a length"),
        (1 * u.AU, "velocity", "a velocity"),
        (1 * u.km / u.s, "specific_energy", "a specific energy"),
        (1 * u.G, "charge_to_mass", "a charge-to-mass ratio"),
        (1 * u.C / u.kg, "magnetic_field", "a magnetic field"),
        (1 * u.erg, "power", "a power"),
        (1 * u.erg / u.s, "energy", "an energy"),
        (1 * u.AU, "dimensionless", "dimensionless"),
        (1 * u.rad, "dimensionless", "dimensionless"),
        (1 * u.s, "frequency", "a frequency"),
    ],
)
def test_wrong_unit_message(value, kind, label):
    with pytest.raises(UnitError) as info:
        ASTRO.to_code(value, kind, "inner_radius")
    msg = str(info.value)
    assert "inner_radius" in msg
    assert label in msg
    assert value.unit.to_string() in msg


def test_wrong_unit_exact_message():
    with pytest.raises(UnitError) as info:
        ASTRO.to_code(3.0 * u.solMass, "length", "inner_radius")
    assert str(info.value) == "inner_radius must be a length, got 3.0 solMass"


def test_unit_error_is_value_error():
    assert issubclass(UnitError, ValueError)


@pytest.mark.parametrize("plain", [3.0, 3, np.float64(3.0), np.array([1.0, 2.0]), None])
def test_plain_number_refused(plain):
    with pytest.raises(UnitError) as info:
        ASTRO.to_code(plain, "length", "outer_radius")
    msg = str(info.value)
    assert msg.startswith("outer_radius must be a Quantity with units of length")
    assert "3 * u.AU" in msg


def test_plain_number_message_text():
    with pytest.raises(UnitError) as info:
        ASTRO.to_code(3.0, "velocity", "v_jet")
    assert str(info.value) == (
        "v_jet must be a Quantity with units of velocity (for example 30 * u.km / u.s), "
        "got the plain number 3.0"
    )


def test_dimensionless_accepts_plain_numbers():
    assert ASTRO.to_code(0.1, "dimensionless", "alpha") == 0.1
    assert type(ASTRO.to_code(2, "dimensionless", "alpha")) is float
    assert ASTRO.to_code(5 * u.percent, "dimensionless", "alpha") == pytest.approx(0.05)
    arr = ASTRO.to_code(np.array([1, 2]), "dimensionless", "alpha")
    assert arr.dtype == np.float64 and list(arr) == [1.0, 2.0]
    assert ASTRO.to_code("3", "dimensionless", "alpha") == 3.0
    with pytest.raises(UnitError, match="alpha"):
        ASTRO.to_code(None, "dimensionless", "alpha")


@pytest.mark.parametrize(
    "value",
    [np.nan * u.AU, np.inf * u.AU, -np.inf * u.AU, np.array([1.0, np.nan]) * u.AU],
)
def test_non_finite_refused(value):
    with pytest.raises(UnitError, match="r_in has non-finite values"):
        ASTRO.to_code(value, "length", "r_in")


def test_non_finite_dimensionless_refused():
    with pytest.raises(UnitError, match="alpha has non-finite values"):
        ASTRO.to_code(float("nan"), "dimensionless", "alpha")


def test_strings_accepted_by_to_code():
    assert ASTRO.to_code("1 AU", "length", "r") == 1.0
    assert CGS.to_code("1e-3 g/cm3", "density", "rho") == pytest.approx(1e-3, rel=1e-14)
    with pytest.raises(UnitError, match="r must be a length"):
        ASTRO.to_code("1 s", "length", "r")
    with pytest.raises(UnitError, match="r.*'1 furlongz'"):
        ASTRO.to_code("1 furlongz", "length", "r")


def test_to_physical_with_unit():
    q = ASTRO.to_physical(np.array([1.0, 2.0]), "velocity", unit=u.km / u.s)
    assert q.unit == u.km / u.s
    assert q.value == pytest.approx([29.7847, 59.5694], rel=1e-4)
    w = ASTRO.to_physical(1.0, "frequency", unit=u.rad / u.yr)
    assert w.value == pytest.approx(2 * math.pi, rel=1e-4)
    with pytest.raises(UnitError, match="velocity"):
        ASTRO.to_physical(1.0, "velocity", unit=u.km)
    with pytest.raises(UnitError):
        ASTRO.to_physical(1.0 * u.AU, "length")


# ------------------------------------------------------- parse / require


@pytest.mark.parametrize(
    "text, expected",
    [
        ("1 AU", 1 * u.AU),
        ("0.2 s", 0.2 * u.s),
        ("1e-3 g/cm3", 1e-3 * u.g / u.cm**3),
        ("1.5e4 K", 1.5e4 * u.K),
        ("3", 3 * u.dimensionless_unscaled),
    ],
)
def test_parse_quantity(text, expected):
    q = parse_quantity(text, "p")
    assert isinstance(q, u.Quantity)
    assert q.unit == expected.unit
    assert q.value == expected.value


def test_parse_quantity_errors_and_passthrough():
    q = 2 * u.km
    assert parse_quantity(q, "p") is q
    with pytest.raises(UnitError) as info:
        parse_quantity("two parsecs", "distance")
    assert "distance" in str(info.value) and "'two parsecs'" in str(info.value)
    with pytest.raises(UnitError, match="distance"):
        parse_quantity(3.0, "distance")


def test_require_quantity():
    q = 10 * u.km / u.s
    out = require_quantity(q, "velocity", "v_wind")
    assert out is q
    assert require_quantity("5 km/s", "velocity", "v_wind").unit == u.km / u.s
    assert require_quantity(0.3, "dimensionless", "alpha").value == 0.3
    assert require_quantity(1 * u.rad / u.s, "frequency", "omega").unit == u.rad / u.s
    with pytest.raises(UnitError, match="v_wind must be a velocity, got 10.0 km"):
        require_quantity(10.0 * u.km, "velocity", "v_wind")
    with pytest.raises(UnitError, match="v_wind must be a Quantity with units of velocity"):
        require_quantity(10.0, "velocity", "v_wind")
    with pytest.raises(UnitError, match="v_wind has non-finite values"):
        require_quantity(np.nan * u.km / u.s, "velocity", "v_wind")
    assert np.isinf(require_quantity(np.inf * u.AU, "length", "r_out", finite=False).value)
    with pytest.raises(ValueError, match="valid kinds"):
        require_quantity(q, "speed", "v_wind")


# -------------------------------------------------------- gyro-frequency


def test_gyro_frequency_proton():
    w = gyro_frequency(9.58e7 * u.C / u.kg, 1 * u.G)
    assert w.unit.is_equivalent(1 / u.s)
    assert w.to_value(1 / u.s) == pytest.approx(9.58e3, rel=1e-3)
    w2 = gyro_frequency(const.e.si / const.m_p, 1 * u.G)
    assert w2.to_value(1 / u.s) == pytest.approx(9.58e3, rel=1e-3)
    assert w2.to_value(u.rad / u.s, u.dimensionless_angles()) == pytest.approx(9.58e3, rel=1e-3)
    assert gyro_frequency(9.58e7 * u.C / u.kg, 1e-4 * u.T).to_value(1 / u.s) == pytest.approx(
        9.58e3, rel=1e-12
    )
    with pytest.raises(UnitError, match="magnetic_field"):
        gyro_frequency(9.58e7 * u.C / u.kg, 1 * u.km)


@pytest.mark.parametrize("system", SYSTEMS)
@pytest.mark.parametrize("b", [1 * u.G, 3e-6 * u.G, 0.1 * u.T])
def test_gyro_frequency_consistent_in_code_units(system, b):
    qm = const.e.si / const.m_p
    code_qm = system.to_code(qm, "charge_to_mass", "q_over_m")
    code_b = system.to_code(b, "magnetic_field", "B")
    code_w = system.to_code(gyro_frequency(qm, b), "frequency", "omega")
    assert code_qm * code_b == pytest.approx(code_w, rel=1e-12)


# ------------------------------------------- repr / eq / dict / describe


def test_repr():
    text = repr(ASTRO)
    assert "G = 1" in text
    assert text.startswith("UnitSystem(length=1 AU, mass=1 solMass, time=0.1591")
    assert "yr" in text
    assert "G = 6.6743e-08" in repr(CGS)
    assert "magnetic_field=1e-06 G" in repr(GALACTIC)


def test_equality():
    assert UnitSystem(u.AU, u.solMass) == ASTRO
    assert UnitSystem(1.496e13 * u.cm, u.solMass) != ASTRO
    assert UnitSystem(u.AU, u.solMass, magnetic_field=u.T) != ASTRO
    assert UnitSystem(u.AU, u.solMass, time=ASTRO.time) == ASTRO
    assert UnitSystem(u.AU, u.solMass, time=u.yr) != ASTRO
    assert ASTRO != "AU"


@pytest.mark.parametrize("system", SYSTEMS + [UnitSystem(0.1 * u.AU, 0.3 * u.solMass, 2 * u.day, 7 * u.mG)])
def test_dict_round_trip(system):
    d = system.to_dict()
    assert all(isinstance(k, str) and isinstance(v, str) for k, v in d.items())
    back = UnitSystem.from_dict(d)
    assert back == system
    assert back.G == system.G
    assert back.time_from_G == system.time_from_G
    for name in ("length", "mass", "time", "magnetic_field"):
        assert getattr(back, name).to_value(KINDS[name].reference) == getattr(
            system, name
        ).to_value(KINDS[name].reference)
    assert back.to_dict() == d


def test_to_dict_format():
    d = ASTRO.to_dict()
    assert d["length"] == "1.0 AU"
    assert d["mass"] == "1.0 solMass"
    assert d["magnetic_field"] == "1.0 G"
    assert d["time_from_G"] == "true"
    assert UnitSystem.from_dict({"length": "1.0 AU", "mass": "1.0 solMass"}).G == 1.0


def test_describe():
    text = ASTRO.describe()
    assert isinstance(text, str) and "\n" not in text
    assert "AU" in text and "solMass" in text and "G = 1" in text
    assert "29.78" in text
