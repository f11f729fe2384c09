"""Small builders shared by the tests (code units are cgs-like: cm, g, s)."""
import astropy.units as u
import numba
import numpy as np
import pytest

import diskjet
from diskjet.physics.base import PhysicsPiece

CGS = diskjet.UnitSystem(length=u.cm, mass=u.g, time=u.s)


def gas(position, velocity=None, mass=1.0, internal_energy=None, units=CGS):
    """Particles from plain code-unit arrays."""
    position = np.asarray(position, dtype=float)
    velocity = np.zeros_like(position) if velocity is None else np.asarray(velocity, dtype=float)
    energy = None if internal_energy is None else np.broadcast_to(internal_energy, (len(position),)) * units.unit(
        "specific_energy")
    return diskjet.Particles(position=position * units.unit("length"), velocity=velocity * units.unit("velocity"),
                             mass=np.broadcast_to(mass, (len(position),)) * units.unit("mass"),
                             internal_energy=energy, units=units)


def periodic_box(size=1.0, units=CGS):
    return diskjet.PeriodicBox(lower=[0.0, 0.0, 0.0] * units.unit("length"),
                               upper=[size, size, size] * units.unit("length"))


@pytest.fixture(autouse=True)
def one_thread():
    """Runs of a few particles on one thread: more threads only wait for each other (badly on a busy machine).

    Imported by a test module, it applies to every test there.
    """
    threads = numba.get_num_threads()
    numba.set_num_threads(1)
    yield
    numba.set_num_threads(threads)


class Pull(PhysicsPiece):
    """Test-only forces: a point mass ``-G M x / |x|^3`` at the origin and/or a constant acceleration (code units).

    A fixed potential (no sink that moves), so orbital invariants are exact.
    """

    def __init__(self, gm=0.0, force=(0.0, 0.0, 0.0)):
        super().__init__()
        self.gm = gm
        self.force = np.asarray(force, float)

    def accelerate(self, sim, velocity):
        x = sim.state["position"]
        a = sim.state["acceleration"]
        if self.gm:
            r = np.sqrt(np.sum(x * x, axis=1))
            a -= self.gm * x / r[:, None] ** 3
        if np.any(self.force):
            a += self.force


def load_closed(path, **options):
    """``xarray.open_dataset(path, **options)`` read into memory and closed.

    A dataset left open keeps the file open in the process; netCDF4 can then
    crash on a later mix of xarray and plain netCDF4 opens of that file
    (docs/performance.md, "the figures' reads without xarray").
    """
    import xarray as xr

    with xr.open_dataset(path, **options) as ds:
        return ds.load()


def crash_at_snapshot(monkeypatch, n):
    """Make the ``n``-th snapshot write of ``diskjet run`` raise KeyboardInterrupt (after that output's
    checkpoint, before its snapshot); returns a function that puts the writer back."""
    import diskjet.run as run_module

    original = run_module.write_snapshot
    calls = {"n": 0}

    def crash(*args):
        calls["n"] += 1
        if calls["n"] == n:
            raise KeyboardInterrupt
        return original(*args)

    monkeypatch.setattr(run_module, "write_snapshot", crash)
    return lambda: monkeypatch.setattr(run_module, "write_snapshot", original)
