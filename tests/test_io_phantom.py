"""Phantom dumps: a real disc read as sarracen reads it, diskjet snapshots written back exactly, bad input refused.

The dump is ``tests/data/phantom/disc_ic_1e4`` (see its README): the initial
disc of Phantom's own disc set-up, 10,000 gas particles from 1 to 150 au around
a 1 solar-mass sink, locally isothermal (ieos = 3).
"""
import math
import sys
import warnings
from pathlib import Path

import astropy.constants as const
import astropy.units as u
import numpy as np
import pytest

sarracen = pytest.importorskip("sarracen", reason='the phantom extra is not installed: pip install -e ".[phantom]"')

import diskjet  # noqa: E402
from diskjet.io.phantom import PHANTOM_G, PhantomDataDropped, read_phantom, write_phantom  # noqa: E402
from diskjet.io.snapshots import read_snapshot  # noqa: E402

from helpers import one_thread  # noqa: E402,F401  (fixture)

DATA = Path(__file__).parent / "data" / "phantom"
DUMP = DATA / "disc_ic_1e4"
RADIUS_EDGES = np.linspace(1.0, 150.0, 31)  # 30 bins over the disc [au = udist]


def discparams():
    """The derived disc quantities Phantom reported beside the dump (disc.discparams)."""
    values = {}
    for line in (DATA / "disc.discparams").read_text().splitlines():
        if "=" in line and not line.lstrip().startswith("#"):
            name, rest = line.split("=", 1)
            values[name.strip()] = rest.split("!")[0].strip()
    return values


def sarracen_frames(path=DUMP):
    gas, sinks = sarracen.read_phantom(str(path))
    return gas, sinks


# ------------------------------------------------------------------ reading
def test_the_dump_is_read_as_sarracen_reads_it():
    dump = read_phantom(DUMP)
    gas, sinks = sarracen_frames()
    code = dump.particles.to_units(dump.units)
    # code-unit arrays bit for bit (h was real*4 in the dump: widened exactly)
    for k, name in enumerate("xyz"):
        np.testing.assert_array_equal(code["position"][:, k], gas[name].to_numpy())
        np.testing.assert_array_equal(code["velocity"][:, k], gas[f"v{name}"].to_numpy())
    np.testing.assert_array_equal(code["smoothing_length"], gas["h"].to_numpy().astype(np.float64))
    np.testing.assert_array_equal(dump.particles.ids, gas["iorig"].to_numpy() - 1)
    # total mass, angular momentum and Sigma(R) as sarracen computes them from its own data frame
    m_sarracen = gas.params["mass"] * len(gas)
    assert dump.particles.mass.sum().to_value(u.g) == pytest.approx(m_sarracen * gas.params["umass"], rel=1e-14)
    lz_sarracen = sarracen.disc.angular_momentum(gas, r_in=0.0, r_out=1e3, bins=1, unit_vector=False)[2][0]
    r, v, m = (dump.particles.position, dump.particles.velocity, dump.particles.mass)
    lz = np.sum(m * (r[:, 0] * v[:, 1] - r[:, 1] * v[:, 0]))
    assert lz.to_value(dump.units.unit("angular_momentum")) == pytest.approx(lz_sarracen, rel=1e-13)
    sigma_sarracen = sarracen.disc.surface_density(gas, r_in=1.0, r_out=150.0, bins=30)
    radius = np.hypot(r[:, 0], r[:, 1]).to_value(dump.units.unit("length"))
    annulus, _ = np.histogram(radius, RADIUS_EDGES, weights=m.to_value(dump.units.unit("mass")))
    sigma = annulus / (np.pi * np.diff(RADIUS_EDGES ** 2))
    # sarracen multiplies counts by the mass, the histogram adds ~300 masses per bin: 1e-12 is that round-off
    np.testing.assert_allclose(sigma, sigma_sarracen, rtol=1e-12)
    # and with Phantom's own report of the disc (3 significant figures there)
    reported = discparams()
    assert m.sum().to_value(u.solMass) == pytest.approx(float(reported["M_disc"]), rel=2e-3)  # umass != solMass
    assert lz.to_value(u.g * u.cm ** 2 / u.s) == pytest.approx(3.70e52, rel=5e-3)


def test_sink_eos_units_and_header():
    dump = read_phantom(DUMP)
    assert dump.particles.n == 10000 and len(dump.sinks) == 1 and dump.dropped == ()
    star = dump.sinks[0]
    assert star.mass.to_value(u.g) == pytest.approx(1.9891e33, rel=1e-15)
    assert star.accretion_radius.to_value(u.cm) == pytest.approx(1.496e13, rel=1e-15)
    assert star.softening_length is None  # hsoft = 0: a point mass
    # c_s = cs0 r^-q with cs0^2 = polyk = 2/3 RK2; Phantom's report gives cs0 = 0.0281170662595 (code units)
    eos = dump.eos
    assert isinstance(eos, diskjet.LocallyIsothermal)
    cs0 = eos.sound_speed.to_value(dump.units.unit("velocity"))
    assert cs0 == pytest.approx(float(discparams()["cs0"]), rel=1e-11)
    assert eos.power_law_index == 0.25 and eos.reference_radius.to_value(u.cm) == pytest.approx(1.496e13)
    # the dump's utime is G = 1 with Phantom's G: read as diskjet's G = 1 system of udist and umass
    assert dump.units.G == 1.0
    utime = dump.header["utime"]
    assert utime == pytest.approx(math.sqrt(1.496e13 ** 3 / (PHANTOM_G * 1.9891e33)), rel=1e-12)
    ratio = dump.units.time.to_value(u.s) / utime
    assert ratio == pytest.approx(math.sqrt(PHANTOM_G / const.G.cgs.value), rel=1e-12)  # 1 - 1.7e-4
    assert dump.h_fact == 1.2 and dump.time == 0 * u.s
    assert dump.central_mass is not dump.central_mass  # a new piece for each Simulation


def test_gas_with_charges_in_other_units():
    dump = read_phantom(DUMP)
    units = diskjet.UnitSystem(length=u.AU, mass=u.solMass)
    gas = dump.gas(charge_to_mass=1e-9 * u.C / u.kg, units=units)
    assert gas.units is units and np.all(gas.charge_to_mass == 1e-9 * u.C / u.kg)
    np.testing.assert_allclose(gas.position.to_value(u.cm), dump.particles.position.to_value(u.cm), rtol=1e-15)


# ------------------------------------------------------------------ writing
def disc_simulation(dump):
    return diskjet.Simulation(dump.gas(), units=dump.units, hydro=diskjet.Hydro(eos=dump.eos, h_fact=dump.h_fact),
                              central_mass=dump.central_mass)


def test_a_simulation_is_written_bit_for_bit(tmp_path):
    dump = read_phantom(DUMP)
    sim = disc_simulation(dump)
    path = write_phantom(tmp_path / "disc_00000", sim)
    gas, sinks = sarracen_frames(path)
    state = sim.state
    for k, name in enumerate("xyz"):
        np.testing.assert_array_equal(gas[name].to_numpy(), state["position"][:, k])
        np.testing.assert_array_equal(gas[f"v{name}"].to_numpy(), state["velocity"][:, k])
        np.testing.assert_array_equal(sinks[name].to_numpy(), sim.central_mass.sinks.position.value[:, k])
        np.testing.assert_array_equal(sinks[f"v{name}"].to_numpy(), sim.central_mass.sinks.velocity.value[:, k])
    np.testing.assert_array_equal(gas["h"].to_numpy(), state["smoothing_length"])
    assert gas.params["mass"] == state["mass"][0] and np.all(state["mass"] == state["mass"][0])
    np.testing.assert_array_equal(gas["iorig"].to_numpy(), state["ids"] + 1)
    np.testing.assert_array_equal(sinks["m"].to_numpy(), sim.central_mass.sinks.mass.value)
    np.testing.assert_array_equal(sinks["h"].to_numpy(), sim.central_mass.sinks.accretion_radius.value)
    # the units and EOS header Phantom wrote come back: same udist, umass, utime (Phantom's G), RK2
    for key in ("udist", "umass", "utime", "ieos", "qfacdisc", "hfact"):
        assert gas.params[key] == dump.header[key], key
    # Phantom's physcon has pi = 3.1415926536: 1.6e-12 in sqrt(4 pi umass / udist) / utime
    assert gas.params["umagfd"] == pytest.approx(dump.header["umagfd"], rel=5e-12)
    assert gas.params["RK2"] == pytest.approx(dump.header["RK2"], rel=1e-15)
    assert gas.params["nptmass"] == 1 and gas.params["file_identifier"].startswith("FT:Phantom:diskjet")
    # and diskjet reads its own dump back to the same state
    again = read_phantom(path)
    code = again.particles.to_units(again.units)
    for name in ("position", "velocity", "mass", "smoothing_length", "ids"):
        np.testing.assert_array_equal(code[name], state[name])
    assert again.units == sim.units and again.units.G == 1.0
    assert again.eos.sound_speed.to_value(u.km / u.s) == pytest.approx(dump.eos.sound_speed.to_value(u.km / u.s),
                                                                      rel=1e-15)


def test_a_snapshot_file_is_written_exactly(tmp_path):
    scene = diskjet.make_scene("accretion_disk", n_particles=600, infall_fraction=0, field_strength=0 * u.G,
                               t_end=0.02 * u.yr, run={"n_snapshots": 1})
    result = diskjet.run_scene(scene, tmp_path / "run", progress=False)
    snap = read_snapshot(result.snapshots, -1)
    star = diskjet.Sink(mass=1 * u.solMass, accretion_radius=0.3 * u.AU)
    path = write_phantom(tmp_path / "disc_00001", tmp_path / "run", sinks=[star])
    gas, sinks = sarracen_frames(path)
    # au and solar masses are the dump's udist and umass: positions, h and masses bit for bit
    for k, name in enumerate("xyz"):
        np.testing.assert_array_equal(gas[name].to_numpy(), snap["position"][:, k].to_value(u.AU))
    np.testing.assert_array_equal(gas["h"].to_numpy(), snap["smoothing_length"].to_value(u.AU))
    assert gas.params["mass"] == snap["mass"][0].to_value(u.solMass)
    assert gas.params["udist"] == u.AU.to(u.cm) and gas.params["umass"] == u.solMass.to(u.g)
    assert sinks["m"][0] == 1.0 and sinks["h"][0] == 0.3
    # velocities (km/s in the file) go through two unit conversions (km/s -> code -> km/s): a few ulp (measured
    # 7.7e-16 at most, 3.5 ulp)
    again = read_phantom(path)
    np.testing.assert_allclose(again.particles.velocity.to_value(u.km / u.s), snap["velocity"].to_value(u.km / u.s),
                               rtol=1e-15, atol=0)
    np.testing.assert_array_equal(again.particles.ids, snap["id"])
    # the EOS is read off the snapshot: the scene's c_s = h0 v_K(R0) (R/R0)^-q, q = 0.25, from the file's float32
    # pressures, densities and positions (each rounded by up to 6e-8): the fit holds to 1e-7 (measured 1.5e-9)
    eos = again.eos
    assert isinstance(eos, diskjet.LocallyIsothermal) and eos.power_law_index == pytest.approx(0.25, abs=1e-7)
    v_k = np.sqrt(const.G * 1 * u.solMass / u.AU)
    assert eos.sound_speed.to_value(u.km / u.s) == pytest.approx((0.08 * v_k).to_value(u.km / u.s), rel=1e-7)
    assert again.time.to_value(u.yr) == pytest.approx(0.02, rel=1e-12)


def test_a_snapshot_without_sinks_warns(tmp_path):
    scene = diskjet.make_scene("accretion_disk", n_particles=300, infall_fraction=0, field_strength=0 * u.G,
                               t_end=0.01 * u.yr, run={"n_snapshots": 1})
    diskjet.run_scene(scene, tmp_path / "run", progress=False)
    with pytest.warns(UserWarning, match="holds no sinks"):
        path = write_phantom(tmp_path / "gas_only", tmp_path / "run" / "snapshots.nc", snapshot=0)
    frames = sarracen.read_phantom(str(path))
    assert not isinstance(frames, list) and len(frames) == 300


# ------------------------------------------------------------------ bad input
def test_a_file_that_is_not_a_dump_is_named(tmp_path):
    for content in (b"scene = 'accretion_disk'\n" * 20, b"", bytes(range(256)) * 4):
        path = tmp_path / "not_a_dump"
        path.write_bytes(content)
        with pytest.raises(ValueError, match="not_a_dump.*is not a Phantom dump"):
            read_phantom(path)
    with pytest.raises(FileNotFoundError, match="missing_dump"):
        read_phantom(tmp_path / "missing_dump")


def modified_dump(tmp_path, name, change):
    gas, sinks = sarracen_frames()
    change(gas, sinks)
    path = tmp_path / name
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # sarracen's notes on missing header keys
        sarracen.write_phantom(str(path), gas, sinks)
    return path


def test_mhd_and_dust_are_dropped_with_a_warning_that_names_them(tmp_path):
    def add_mhd(gas, sinks):
        for name in ("Bx", "By", "Bz", "psi"):
            gas[name] = np.float32(1e-3)

    path = modified_dump(tmp_path, "mhd", add_mhd)
    with pytest.warns(PhantomDataDropped, match="gas arrays Bx, By, Bz, psi"):
        dump = read_phantom(path)
    assert dump.particles.n == 10000 and "gas arrays Bx, By, Bz, psi" in dump.dropped

    def add_dust(gas, sinks):
        itype = np.ones(len(gas), dtype=np.int8)
        itype[:500] = 7
        gas["itype"] = itype
        gas["dustfrac"] = np.float64(0.01)
        gas.params["massoftype_7"] = np.float64(1e-7)

    path = modified_dump(tmp_path, "dusty", add_dust)
    with pytest.warns(PhantomDataDropped, match=r"500 dust particles \(itype 7\).*gas arrays dustfrac"):
        dump = read_phantom(path)
    assert dump.particles.n == 9500
    assert dump.particles.mass.sum().to_value(u.g) == pytest.approx(9500 * dump.header["massoftype"] * 1.9891e33)

    def spin_the_star(gas, sinks):
        sinks["spinz"] = 1e-3

    with pytest.warns(PhantomDataDropped, match="sink spinz"):
        read_phantom(modified_dump(tmp_path, "spin", spin_the_star))


def test_the_recomputed_arrays_are_dropped_silently():
    with warnings.catch_warnings():
        warnings.simplefilter("error", PhantomDataDropped)
        read_phantom(DUMP)  # alpha, divv and dt are Phantom's own bookkeeping


def test_a_dump_without_units_is_refused(tmp_path):
    def no_units(gas, sinks):
        for key in ("udist", "umass", "utime", "umagfd"):
            del gas.params[key]

    path = modified_dump(tmp_path, "no_units", no_units)
    with pytest.raises(ValueError, match="no_units.*has no units: its header lacks udist, umass, utime"):
        read_phantom(path)

    def unit_ones(gas, sinks):
        gas.params.update(udist=np.float64(1.0), umass=np.float64(1.0), utime=np.float64(1.0))

    with pytest.raises(ValueError, match="udist = umass = utime = 1"):
        read_phantom(modified_dump(tmp_path, "ones", unit_ones))
    # units given by hand read it
    dump = read_phantom(path, units=diskjet.UnitSystem(length=u.AU, mass=u.solMass))
    assert dump.particles.position.unit == dump.units.unit("length") and dump.units.length == 1 * u.AU


def test_an_unknown_equation_of_state_is_refused(tmp_path):
    def barotropic(gas, sinks):
        gas.params["ieos"] = np.int32(8)

    with pytest.raises(ValueError, match="ieos = 8 is not an equation of state diskjet has"):
        read_phantom(modified_dump(tmp_path, "ieos8", barotropic))


def test_without_sarracen_the_message_says_what_to_install(monkeypatch, tmp_path):
    monkeypatch.setitem(sys.modules, "sarracen", None)  # import sarracen now raises ImportError
    with pytest.raises(ImportError, match=r'pip install "diskjet\[phantom\]"'):
        read_phantom(DUMP)
    sim = disc_simulation_without_reading()
    with pytest.raises(ImportError, match=r'pip install "diskjet\[phantom\]"'):
        write_phantom(tmp_path / "dump", sim)
    assert list(tmp_path.iterdir()) == []


def disc_simulation_without_reading():
    units = diskjet.UnitSystem(length=u.AU, mass=u.solMass)
    rng = np.random.default_rng(3)
    pos = rng.normal(size=(100, 3)) * u.AU
    gas = diskjet.Particles(position=pos, velocity=np.zeros((100, 3)) * u.km / u.s, mass=1e-6 * u.solMass,
                            units=units)
    return diskjet.Simulation(gas, units=units, hydro=diskjet.Hydro(eos=diskjet.Isothermal(sound_speed=1 * u.km / u.s)))


def test_nothing_is_written_when_writing_fails(tmp_path, monkeypatch):
    sim = disc_simulation_without_reading()
    sim.state["mass"][0] *= 2.0
    with pytest.raises(ValueError, match="all gas particles one mass"):
        write_phantom(tmp_path / "unequal", sim)
    assert list(tmp_path.iterdir()) == []
    sim.state["mass"][:] = 1e-6  # (the failed write initialised the Simulation, which sorts the particles)

    def torn(filename, sdf, sinks=None):
        Path(filename).write_bytes(b"half a dump")
        raise OSError("disk full")

    monkeypatch.setattr(sarracen, "write_phantom", torn)
    with pytest.raises(OSError, match="disk full"):
        write_phantom(tmp_path / "torn", sim)
    assert list(tmp_path.iterdir()) == []
    monkeypatch.undo()
    existing = tmp_path / "existing"
    existing.write_bytes(b"precious")
    with pytest.raises(FileExistsError, match="existing"):
        write_phantom(existing, sim)
    assert existing.read_bytes() == b"precious"
    write_phantom(existing, sim, overwrite=True)
    assert len(sarracen.read_phantom(str(existing))) == 100 and sorted(p.name for p in tmp_path.iterdir()) == \
        ["existing"]
