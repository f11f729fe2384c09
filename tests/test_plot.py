"""The run's figures from a small synthetic snapshot file (a disk and two jets): the files plot_run writes, the
movies' frames and their common colour scale, the inclination refused before anything is drawn."""
import astropy.units as u
import numpy as np
import pytest

from diskjet.cli import main
from diskjet.io.snapshots import SCALAR, VECTOR, SnapshotWriter
from diskjet.plot import MARGIN, plot_run, view_frame

from helpers import one_thread  # noqa: F401  (fixture)

VARIABLES = {
    "id": dict(kind=SCALAR, units="1", long_name="particle id", dtype="i8"),
    "position": dict(kind=VECTOR, units="AU", long_name="particle position"),
    "velocity": dict(kind=VECTOR, units="km / s", long_name="particle velocity"),
    "mass": dict(kind=SCALAR, units="solMass", long_name="particle mass"),
    "smoothing_length": dict(kind=SCALAR, units="AU", long_name="smoothing length"),
}
N_DISK, N_JET = 400, 100
#: the particles' masses grow from snapshot to snapshot at fixed positions: on one colour scale the frames brighten
MASS_GROWTH = (1.0, 2.0, 4.0)


def disk_and_jets():
    """A Keplerian-looking disk (1-4 au) and two jets along the axis (1-20 au), positions in au, velocities km/s."""
    rng = np.random.default_rng(11)
    radius = np.sqrt(rng.uniform(1.0, 16.0, N_DISK))
    phi = rng.uniform(0, 2 * np.pi, N_DISK)
    disk = np.column_stack([radius * np.cos(phi), radius * np.sin(phi), 0.08 * radius * rng.normal(size=N_DISK)])
    disk_v = 30.0 / np.sqrt(radius)[:, None] * np.column_stack([-np.sin(phi), np.cos(phi), np.zeros(N_DISK)])
    height = rng.uniform(1.0, 20.0, N_JET)
    jet = np.column_stack([0.3 * rng.normal(size=(N_JET, 2)), height])
    jet = np.concatenate([jet, jet * np.array([1, 1, -1])])
    jet_v = np.zeros_like(jet)
    jet_v[:, 2] = 40.0 * np.sign(jet[:, 2])
    position = np.concatenate([disk, jet])
    h = np.concatenate([np.full(N_DISK, 0.4), np.full(2 * N_JET, 0.8)])
    return position, np.concatenate([disk_v, jet_v]), h


@pytest.fixture
def run_dir(tmp_path):
    position, velocity, h = disk_and_jets()
    n = position.shape[0]
    with SnapshotWriter(tmp_path / "snapshots.nc", n, VARIABLES, "yr", {"title": "synthetic disk and jets"}) as w:
        for k, growth in enumerate(MASS_GROWTH):
            w.write(0.5 * k, np.arange(n), {"id": np.arange(n), "position": position, "velocity": velocity,
                                            "mass": np.full(n, 1e-6 * growth), "smoothing_length": h})
    return tmp_path


def test_plot_run_writes_the_views_and_the_movies(run_dir):
    from PIL import Image

    written = plot_run(run_dir, animate=True, n_pixels=48, inclination=45 * u.deg)
    names = ["column_density.png", "inclined.png", "edge_on.gif", "inclined.gif"]
    assert [path.name for path in written] == names  # no diagnostics.nc: no time series
    for name in names[:2]:
        with Image.open(run_dir / name) as image:
            assert image.size[0] > 400 and image.size[1] > 300
    for name in names[2:]:
        with Image.open(run_dir / name) as gif:
            assert gif.n_frames == len(MASS_GROWTH)  # one frame per snapshot
            brightness = []
            for k in range(gif.n_frames):
                gif.seek(k)
                brightness.append(float(np.asarray(gif.convert("L"), dtype=float).mean()))
        # one colour scale: the same gas at 1, 2, 4 times the mass brightens from frame to frame (on a scale of
        # each frame's own the maps would be the same and only the title would differ)
        assert brightness[0] < brightness[1] < brightness[2], (name, brightness)


def test_an_inclination_that_is_not_an_angle_is_refused_before_anything_is_written(run_dir):
    with pytest.raises(ValueError, match=r"inclination must be an angle Quantity .* got <Quantity 60. AU>"):
        plot_run(run_dir, inclination=60 * u.AU)
    with pytest.raises(ValueError, match="inclination must be between 0 and 180 deg .* got 200.0 deg"):
        plot_run(run_dir, inclination=200 * u.deg)
    assert sorted(p.name for p in run_dir.iterdir()) == ["snapshots.nc"]
    assert main(["plot", str(run_dir), "--inclination", "-10"]) == 2  # a message, no traceback


def test_the_side_views_hold_the_disk_and_the_jets():
    position, _, _ = disk_and_jets()
    u_min, u_max, v_min, v_max = view_frame(position, np.pi / 2)
    # edge-on: the frame holds 98% of the particles along z (the jets reach 20 au) and reaches at most the margin
    # beyond the farthest; the disk (4 au) sets no width, half the height does
    assert np.mean(np.abs(position[:, 2]) <= v_max) >= 0.98 and v_max <= MARGIN * 20.0 and v_min == -v_max
    assert u_max == pytest.approx(v_max / 2) and u_min == -u_max
    face_on = view_frame(position, 0.0)
    assert np.mean(np.all(np.abs(position[:, :2]) <= face_on[1], axis=1)) >= 0.98
    assert face_on[1] <= MARGIN * 4.0 and face_on[3] == face_on[1]  # a square about the disk
