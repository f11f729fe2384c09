"""A snapshot in sarracen and in yt: the same particles, units and column density as diskjet's own.

The snapshot is the last of a short run of the accretion-disk scene (1,500
particles, no field, 0.05 yr).  The checks that can fail: every array and unit
carried over, and the column density that sarracen's and yt's SPH renderers
make of the snapshot integrates to the mass diskjet's own renderer sees in the
same frame (1%: the three interpolate the same kernel on pixel grids of
different design; measured 0.05-0.3%).
"""
import sys

import astropy.units as u
import matplotlib
import numpy as np
import pytest

import diskjet
from diskjet.core.render import column_density
from diskjet.io.snapshots import open_snapshots, read_snapshot

from helpers import one_thread  # noqa: F401  (fixture)

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402  (after the backend)

HALF = 4.5  # au: the frame of the face-on images, +-HALF


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("views") / "run"
    scene = diskjet.make_scene("accretion_disk", n_particles=1500, infall_fraction=0, field_strength=0 * u.G,
                               t_end=0.05 * u.yr, run={"n_snapshots": 1, "threads": 1})
    diskjet.run_scene(scene, out, progress=False)
    return out


def diskjet_mass_in_frame(snap):
    pos = snap["position"].to_value(u.AU)
    image, extent = column_density(pos, snap["mass"].to_value(u.solMass), snap["smoothing_length"].to_value(u.AU),
                                   extent=(-HALF, HALF, -HALF, HALF), n_pixels=256)
    return float(image.sum()) * (2 * HALF / 256) ** 2


def test_to_sarracen_carries_the_snapshot_and_its_header(run):
    pytest.importorskip("sarracen", reason='the phantom extra is not installed: pip install -e ".[phantom]"')
    ds = open_snapshots(run / "snapshots.nc")
    sdf = ds.diskjet.to_sarracen()
    snap = read_snapshot(run / "snapshots.nc", -1)
    np.testing.assert_array_equal(sdf["x"].to_numpy(), snap["position"][:, 0].to_value(u.AU))
    np.testing.assert_array_equal(sdf["h"].to_numpy(), snap["smoothing_length"].to_value(u.AU))
    units = diskjet.UnitSystem(length=u.AU, mass=u.solMass)
    np.testing.assert_allclose(sdf["vy"].to_numpy(), snap["velocity"][:, 1].to_value(units.unit("velocity")),
                               rtol=1e-15)
    np.testing.assert_allclose(sdf["rho"].to_numpy(), snap["density"].to_value(units.unit("density")), rtol=1e-15)
    params = sdf.params
    assert params["mass"] == snap["mass"][0].to_value(u.solMass)
    assert params["hfact"] == pytest.approx(1.2, rel=2e-4)  # h_tolerance = 1e-4 of the density iteration
    assert params["udist"] == u.AU.to(u.cm) and params["umass"] == u.solMass.to(u.g)
    assert (params["time"] * units.unit("time")).to_value(u.yr) == pytest.approx(0.05, rel=1e-12)
    # q read off the file's float32 pressures and densities (each rounded by up to 6e-8): to 1e-7 (measured 6e-10)
    assert params["ieos"] == 3 and params["qfacdisc"] == pytest.approx(0.25, abs=1e-7)
    first = ds.diskjet.to_sarracen(snapshot=0)
    assert first.params["time"] == 0.0 and len(first) == 1500


def test_sarracen_renders_the_column_density_diskjet_renders(run):
    pytest.importorskip("sarracen", reason='the phantom extra is not installed: pip install -e ".[phantom]"')
    sdf = diskjet.open_snapshots(run / "snapshots.nc").diskjet.to_sarracen()
    # a figure of its own: without ``ax`` sarracen draws into pyplot's current axes, which an earlier test may
    # have left holding another image
    fig, ax = plt.subplots()
    try:
        sdf.render("rho", xlim=(-HALF, HALF), ylim=(-HALF, HALF), x_pixels=256, y_pixels=256, ax=ax)
        assert len(ax.images) == 1
        image = np.asarray(ax.images[0].get_array())
    finally:
        plt.close(fig)
    sarracen_mass = float(image.sum()) * (2 * HALF / 256) ** 2
    own = diskjet_mass_in_frame(read_snapshot(run / "snapshots.nc", -1))
    print(f"mass in the frame: sarracen {sarracen_mass:.6e}, diskjet {own:.6e} solMass")
    assert sarracen_mass == pytest.approx(own, rel=0.01)
    import sarracen

    sigma = sarracen.disc.surface_density(sdf, r_in=1.5, r_out=2.8, bins=4)
    assert np.all(sigma > 0)


def test_to_yt_loads_sph_particles_with_units(run):
    yt = pytest.importorskip("yt", reason='the yt extra is not installed: pip install -e ".[yt]"')
    snap = read_snapshot(run / "snapshots.nc", -1)
    for source in (run, run / "snapshots.nc", open_snapshots(run / "snapshots.nc")):
        ds = diskjet.to_yt(source)
        assert ds.current_time.to_value("yr") == pytest.approx(0.05, rel=1e-12)
    assert "io" in ds._sph_ptypes  # density and smoothing length make the particles SPH gas to yt
    ad = ds.all_data()
    # (in grams: yt's solar mass is 3e-6 above astropy's)
    assert float(ad["io", "particle_mass"].sum().to_value("g")) == pytest.approx(snap["mass"].sum().to_value(u.g),
                                                                                rel=1e-12)
    np.testing.assert_allclose(ad["io", "density"].to_value("g/cm**3"), snap["density"].to_value(u.g / u.cm ** 3),
                               rtol=1e-15)
    np.testing.assert_allclose(ad["io", "particle_velocity_z"].to_value("km/s"), snap["velocity"][:, 2].to_value(
        u.km / u.s), rtol=1e-14)
    # (in cm: yt's au is 3.4e-10 from the IAU's that astropy uses)
    np.testing.assert_allclose(ad["io", "smoothing_length"].to_value("cm"),
                               snap["smoothing_length"].to_value(u.cm), rtol=1e-14)
    frb = ds.proj(("gas", "density"), "z").to_frb((2 * HALF, "au"), 256)
    sigma = frb["gas", "density"].to_value("g/cm**2")
    yt_mass = float(sigma.sum()) * (2 * HALF / 256 * u.AU.to(u.cm)) ** 2 / u.solMass.to(u.g)
    own = diskjet_mass_in_frame(snap)
    print(f"mass in the frame: yt {yt_mass:.6e}, diskjet {own:.6e} solMass")
    assert yt_mass == pytest.approx(own, rel=0.01)
    assert yt is not None


def test_without_the_extras_the_messages_say_what_to_install(run, monkeypatch):
    monkeypatch.setitem(sys.modules, "yt", None)
    monkeypatch.setitem(sys.modules, "sarracen", None)
    with pytest.raises(ImportError, match=r'pip install "diskjet\[yt\]"'):
        diskjet.to_yt(run)
    with pytest.raises(ImportError, match=r'pip install "diskjet\[phantom\]"'):
        diskjet.open_snapshots(run / "snapshots.nc").diskjet.to_sarracen()


def test_bad_sources_are_named(run, tmp_path):
    with pytest.raises(FileNotFoundError, match="nowhere"):
        diskjet.to_yt(tmp_path / "nowhere")
    with pytest.raises(IndexError, match="snapshot 5 out of range"):
        diskjet.open_snapshots(run / "snapshots.nc").diskjet.to_sarracen(snapshot=5)
