"""Strong magnetic coupling: omega_c dt >> 1 with the gyration step criterion off.

Pass criteria: in a pure uniform field the speed of every particle is kept to
1e-13 (round-off), the parallel velocity exactly, and the perpendicular
displacement does not grow; in the disk scene at magnetisation 1000 (omega_c
dt up to ~150) the run completes, L_z is conserved to 1e-12, no speed grows
beyond 1.5 times the initial largest speed, and the mass bookkeeping is exact.
"""
import astropy.units as u
import numpy as np
import pytest

import diskjet
from conftest import SIZES
from diskjet.scenes import load_scene
from scenarios import SEED_DISK, conserved, drift


@pytest.mark.parametrize("size", SIZES)
def test_uniform_field_with_unresolved_gyration_keeps_every_speed(size, stress_report):
    n, steps = {"short": (100, 2000), "full": (2000, 20000)}[size]
    rng = np.random.default_rng(5)
    units = diskjet.UnitSystem(length=u.cm, mass=u.g, time=u.s)
    particles = diskjet.Particles(position=rng.uniform(-1, 1, (n, 3)) * u.cm,
                                  velocity=rng.normal(size=(n, 3)) * u.cm / u.s, mass=1 * u.g,
                                  charge_to_mass=1e7 * u.C / u.kg, units=units)  # omega_c = 1000 / s in 1 G
    field = diskjet.Lorentz(diskjet.UniformField(B=[0, 0, 1] * u.G), gyration_factor=None)
    sim = diskjet.Simulation(particles, units=units, field=field,
                             timestepping=diskjet.TimeStepping(fixed_step=0.1 * u.s))
    omega_dt = field.max_gyrofrequency(sim) * 0.1
    s = sim.state
    speed0 = np.linalg.norm(s["velocity"], axis=1)
    vz0, x0 = s["velocity"][:, 2].copy(), s["position"].copy()
    reach = []
    for _ in range(steps):
        sim.step()
        reach.append(float(np.linalg.norm((s["position"] - x0)[:, :2], axis=1).max()))
    speed_error = float(np.abs(np.linalg.norm(s["velocity"], axis=1) / speed0 - 1).max())
    growth = max(reach[steps // 2:]) / max(reach[:steps // 2])
    stress_report(omega_c_dt=omega_dt, steps=steps, speed_error=speed_error, displacement_growth=growth)
    assert omega_dt == pytest.approx(100.0)
    assert speed_error < 1e-13
    assert np.array_equal(s["velocity"][:, 2], vz0)
    assert growth < 1.01  # bounded gyration polygon: no secular drift


@pytest.mark.parametrize("size", SIZES)
def test_disk_with_unresolved_gyration_stays_stable(size, stress_report):
    n, t_end = {"short": (1000, "0.5 yr"), "full": (10000, "4 yr")}[size]
    scene = load_scene("accretion_disk", overrides=SEED_DISK + [f"n_particles={n}", "magnetisation=1000",
                                                    f'run.t_end="{t_end}"'])
    sim = scene.build()
    lorentz = sim.field
    lorentz.gyration_factor = None  # the criterion off: steps set by the orbits and the gas only
    sim.mark_initialised(False)
    sim.initialise()
    before = conserved(sim)
    mass0 = float(sim.state["mass"].sum())
    vmax0 = float(np.linalg.norm(sim.state["velocity"], axis=1).max())
    largest = {"omega_dt": 0.0, "speed": 0.0}

    def watch(s):
        largest["omega_dt"] = max(largest["omega_dt"], lorentz.max_gyrofrequency(s) * s.integrator.next_step())
        largest["speed"] = max(largest["speed"], float(np.linalg.norm(s.state["velocity"], axis=1).max()))

    sim.evolve(scene.t_end, callback=watch)
    after = conserved(sim)
    gone = float(sim.central_mass.accreted_mass_code.sum()) + sim.boundary.escaped_mass_code
    mass_error = abs(float(sim.state["mass"].sum()) + gone - mass0) / mass0
    stress_report(steps=sim.steps_taken, max_omega_c_dt=largest["omega_dt"], lz_drift=drift(before, after, "lz"),
                  energy_change=drift(before, after, "energy"), speed_ratio=largest["speed"] / vmax0,
                  mass_error=mass_error)
    assert largest["omega_dt"] > 10.0  # strongly unresolved gyration (measured up to ~150)
    assert drift(before, after, "lz") < 1e-12  # a toroidal field exerts no torque about z
    assert largest["speed"] < 1.5 * vmax0
    assert mass_error < 1e-12
