"""The jet criteria on constructed particle sets whose answers are known by construction."""
import math

import astropy.constants as const
import astropy.units as u
import numpy as np
import pytest

from diskjet.jet_metrics import (MIN_OUTFLOW_FRACTION, disk_mask, half_mass_radius, jet_criteria,
                                 jet_criteria_code, outflow_mask)

R_IN = 1.0
GM = 1.0  # v_K(R_in) = 1 in these units
JET_HEIGHT = 1.0


def cone(n, half_angle_deg, speed, spin=0.0, sign=1.0, z_range=(10.0, 20.0), seed=0):
    """Particles on a cone surface R = |z| tan(theta), z uniform in z_range, rising at ``speed`` along z.

    ``spin`` adds an azimuthal speed (rotation about the axis).  For z uniform on [10, 20] the
    mass-weighted median of R is tan(theta) * 15 and <|z|> = 15 up to sampling: the
    collimation ratio is tan(theta) / tan(15 deg).
    """
    rng = np.random.default_rng(seed)
    # evenly spaced heights: the median and the mean of z are both the midpoint to round-off
    z = np.linspace(z_range[0], z_range[1], n + 2)[1:-1]
    radius = z * math.tan(math.radians(half_angle_deg))
    phi = rng.uniform(0.0, 2.0 * math.pi, n)
    pos = np.column_stack([radius * np.cos(phi), radius * np.sin(phi), sign * z])
    vel = np.column_stack([-spin * np.sin(phi), spin * np.cos(phi), np.full(n, sign * speed)])
    return pos, vel


def keplerian_ring(n, radius=1.5):
    """A cold ring in the midplane on circular orbits (bound, |z| = 0): the disk."""
    phi = np.linspace(0.0, 2.0 * math.pi, n, endpoint=False)
    v = math.sqrt(GM / radius)
    pos = np.column_stack([radius * np.cos(phi), radius * np.sin(phi), np.zeros(n)])
    vel = np.column_stack([-v * np.sin(phi), v * np.cos(phi), np.zeros(n)])
    return pos, vel


def bipolar(n_jet=2001, n_disk=4000, half_angle=10.0, speed=1.3, spin=0.0):
    north = cone(n_jet, half_angle, speed, spin=spin, sign=1.0, seed=1)
    south = cone(n_jet, half_angle, speed, spin=spin, sign=-1.0, seed=2)
    disk = keplerian_ring(n_disk)
    pos = np.vstack([north[0], south[0], disk[0]])
    vel = np.vstack([north[1], south[1], disk[1]])
    return pos, vel, np.full(pos.shape[0], 1e-6)


def test_half_mass_radius_of_equal_and_unequal_masses():
    # the midpoint rule: an odd number of equal masses gives the middle one, an even number the mean of the
    # middle two; a heavy particle holding over half the mass is the answer (exact)
    assert half_mass_radius([3.0, 1.0, 2.0], [1.0, 1.0, 1.0]) == 2.0
    assert half_mass_radius([1.0, 2.0, 3.0, 4.0], [1.0, 1.0, 1.0, 1.0]) == 2.5
    assert half_mass_radius([1.0, 2.0, 3.0], [1.0, 5.0, 1.0]) == 2.0
    assert math.isnan(half_mass_radius([], []))


@pytest.mark.parametrize("half_angle, collimated", [(8.0, True), (14.0, True), (16.0, False), (25.0, False)])
def test_cone_of_known_half_angle(half_angle, collimated):
    pos, vel, mass = bipolar(half_angle=half_angle)
    result = jet_criteria_code(pos, vel, mass, R_IN, GM, JET_HEIGHT)
    expected = math.tan(math.radians(half_angle)) / math.tan(math.radians(15.0))
    for side in ("north", "south"):
        # evenly spaced heights: the median and the mean height are 15 to round-off (1e-12)
        assert result.collimation[side] == pytest.approx(expected, rel=1e-9)
        assert result.half_angle_deg[side] == pytest.approx(half_angle, rel=1e-9)
        assert result.mean_height[side] == pytest.approx(15.0, rel=1e-12)
    assert result.passes()["collimated"] is collimated


def test_axial_speed_is_v_z_only_rotation_does_not_count():
    # the same jet rising at 0.8 v_K, once without rotation and once spinning at 3 v_K: the axial speed is
    # 0.8 v_K both times (exact: every particle has v_z sign(z) = 0.8), so it is not fast
    slow = jet_criteria_code(*bipolar(speed=0.8), R_IN, GM, JET_HEIGHT)
    spinning = jet_criteria_code(*bipolar(speed=0.8, spin=3.0), R_IN, GM, JET_HEIGHT)
    for result in (slow, spinning):
        for side in ("north", "south"):
            assert result.axial_speed_ratio[side] == pytest.approx(0.8, rel=1e-12)
        assert result.passes()["fast"] is False
    fast = jet_criteria_code(*bipolar(speed=1.2), R_IN, GM, JET_HEIGHT)
    assert fast.axial_speed_ratio["south"] == pytest.approx(1.2, rel=1e-12)
    assert fast.passes()["fast"] is True


def test_outflow_fraction_and_balance():
    pos, vel, mass = bipolar(n_jet=2001, n_disk=4000)
    result = jet_criteria_code(pos, vel, mass, R_IN, GM, JET_HEIGHT)
    # 2 x 2001 of 8002 equal masses are in the outflow
    assert result.outflow_fraction == pytest.approx(4002 / 8002, rel=1e-12)
    assert result.imbalance == pytest.approx(0.0, abs=1e-12)
    # remove 10% of the southern jet: imbalance |N - S| / mean = 200.1 / 1900.95
    south = np.nonzero(pos[:, 2] < 0)[0]
    keep = np.ones(mass.size, dtype=bool)
    keep[south[:200]] = False
    lopsided = jet_criteria_code(pos[keep], vel[keep], mass[keep], R_IN, GM, JET_HEIGHT)
    assert lopsided.imbalance == pytest.approx(200 / 1901.0, rel=1e-12)
    assert lopsided.passes()["balanced"] is False


def test_infall_and_low_gas_are_not_outflow():
    # gas above 2 R_in falling back (z v_z < 0), and gas rising below 2 R_in, is not outflow
    pos = np.array([[0.0, 0.0, 5.0], [0.0, 0.0, -5.0], [0.5, 0.0, 1.9], [0.5, 0.0, 2.1]])
    vel = np.array([[0.0, 0.0, -1.0], [0.0, 0.0, 1.0], [0.0, 0.0, 1.0], [0.0, 0.0, 1.0]])
    assert outflow_mask(pos, vel, R_IN).tolist() == [False, False, False, True]
    small = jet_criteria_code(pos, vel, np.ones(4), R_IN, GM, JET_HEIGHT)
    assert small.outflow_fraction == 0.25
    assert small.outflow_fraction < MIN_OUTFLOW_FRACTION * 10


def test_measured_from_the_star():
    # the whole set moved by (6, -2, 7) and boosted by (0.1, 0.2, -0.5): relative to the star nothing changes
    pos, vel, mass = bipolar(half_angle=12.0, speed=1.1, spin=0.5)
    at_origin = jet_criteria_code(pos, vel, mass, R_IN, GM, JET_HEIGHT)
    offset, boost = np.array([6.0, -2.0, 7.0]), np.array([0.1, 0.2, -0.5])
    moved = jet_criteria_code(pos + offset, vel + boost, mass, R_IN, GM, JET_HEIGHT, star_position=offset,
                              star_velocity=boost)
    for side in ("north", "south"):
        assert moved.collimation[side] == pytest.approx(at_origin.collimation[side], rel=1e-12)
        assert moved.axial_speed[side] == pytest.approx(at_origin.axial_speed[side], rel=1e-12)
    assert moved.outflow_fraction == at_origin.outflow_fraction
    assert moved.disk_mass == pytest.approx(at_origin.disk_mass, rel=1e-12)
    # measured about the origin instead, the jets sit 6.3 off the axis (over 15 deg at the slab's heights)
    # and the disk 7 above the plane
    wrong = jet_criteria_code(pos + offset, vel + boost, mass, R_IN, GM, JET_HEIGHT)
    assert at_origin.passes()["collimated"] and not wrong.passes()["collimated"]
    assert at_origin.disk_mass > 0 and wrong.disk_mass == 0


def test_disk_is_bound_gas_below_the_jet_height():
    pos, vel = keplerian_ring(100)
    unbound = vel * 1.5  # above escape speed sqrt(2) v_circ: not disk
    assert disk_mask(pos, vel, GM, JET_HEIGHT).all()
    assert not disk_mask(pos, unbound, GM, JET_HEIGHT).any()
    lifted = pos + np.array([0.0, 0.0, 1.2])
    assert not disk_mask(lifted, vel, GM, JET_HEIGHT).any()


def test_disk_kept_and_accretion():
    pos, vel, mass = bipolar()
    disk0 = float(mass[np.abs(pos[:, 2]) < 1.0].sum())
    kept = jet_criteria_code(pos, vel, mass, R_IN, GM, JET_HEIGHT, initial_disk_mass=disk0, accreted_mass=1e-9)
    assert kept.disk_kept == pytest.approx(1.0, rel=1e-12)
    assert kept.all_pass()
    lost = jet_criteria_code(pos, vel, mass, R_IN, GM, JET_HEIGHT, initial_disk_mass=2.5 * disk0,
                             accreted_mass=0.0)
    assert lost.disk_kept == pytest.approx(0.4, rel=1e-12)
    assert lost.passes()["disk kept"] is False and lost.passes()["accretes"] is False
    unknown = jet_criteria_code(pos, vel, mass, R_IN, GM, JET_HEIGHT)
    assert unknown.disk_kept is None and not unknown.all_pass()


def test_empty_slab_fails_collimation_and_speed():
    # a jet that has not reached 10 R_in yet: nothing to judge, so neither criterion holds
    pos, vel = cone(500, 5.0, 2.0, z_range=(3.0, 8.0))
    result = jet_criteria_code(pos, vel, np.ones(500), R_IN, GM, JET_HEIGHT)
    assert result.outflow_fraction == 1.0
    assert math.isnan(result.collimation["north"]) and result.slab_mass["north"] == 0.0
    assert result.passes()["collimated"] is False and result.passes()["fast"] is False


def test_quantities_at_the_edge():
    # the same bipolar jet in AU and km/s around one solar mass: v_K(1 au) = 29.78 km/s
    v_k = math.sqrt(const.G.value * const.M_sun.value / const.au.value) / 1e3
    pos, vel, mass = bipolar(speed=1.25)
    result = jet_criteria(pos * u.AU, vel * v_k * u.km / u.s, mass * u.solMass, inner_radius=1 * u.AU,
                          star_mass=1 * u.solMass, jet_height=1 * u.AU,
                          star_position=[0, 0, 0] * u.AU, star_velocity=[0, 0, 0] * u.km / u.s)
    assert result.keplerian_speed == pytest.approx(v_k, rel=1e-12)
    assert result.axial_speed_ratio["north"] == pytest.approx(1.25, rel=1e-12)
    with pytest.raises(u.UnitConversionError, match="inner_radius"):
        jet_criteria(pos * u.AU, vel * u.km / u.s, mass * u.solMass, inner_radius=1 * u.solMass,
                     star_mass=1 * u.solMass, jet_height=1 * u.AU)
    with pytest.raises(TypeError, match="position"):
        jet_criteria(pos, vel * u.km / u.s, mass * u.solMass, inner_radius=1 * u.AU, star_mass=1 * u.solMass,
                     jet_height=1 * u.AU)


def test_bad_arguments_name_the_parameter():
    pos, vel, mass = bipolar(n_jet=11, n_disk=10)
    with pytest.raises(ValueError, match="inner_radius"):
        jet_criteria_code(pos, vel, mass, -1.0, GM, JET_HEIGHT)
    with pytest.raises(ValueError, match="mass must have shape"):
        jet_criteria_code(pos, vel, mass[:-1], R_IN, GM, JET_HEIGHT)
    with pytest.raises(ValueError, match="velocity"):
        jet_criteria_code(pos, vel[:, :2], mass, R_IN, GM, JET_HEIGHT)
