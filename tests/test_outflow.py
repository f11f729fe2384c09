"""The outflow measurements of diskjet.outflow against cases worked by hand."""
import numpy as np
import pytest

from diskjet.outflow import slab_outflow_rate, slab_particles, steadiness, window_rate


def test_slab_flux_of_a_uniform_stream_is_its_mass_rate():
    # a column of particles along z, one per 0.01 of height, each of mass 2, rising (z > 0) and sinking (z < 0) at
    # speed 3: the flux through |z| = 5 is (mass per height) x speed = 200 x 3 = 600 on each side
    z = np.arange(-9.995, 10.0, 0.01)
    position = np.column_stack([np.zeros_like(z), np.zeros_like(z), z])
    velocity = np.column_stack([np.zeros_like(z), np.zeros_like(z), 3.0 * np.sign(z)])
    mass = np.full(z.size, 2.0)
    north, south = slab_outflow_rate(position, velocity, mass, 5.0, 2.0)
    # the slabs hold 200 particles each, which sum to the exact flux
    assert slab_particles(position, velocity, mass, 5.0, 2.0) == (200, 200)
    assert north == pytest.approx(600.0, rel=1e-12) and south == pytest.approx(600.0, rel=1e-12)
    # infalling gas does not count, nor do absent particles (NaN rows, as snapshot files hold them)
    velocity[z < 0, 2] *= -1
    mass[np.abs(z - 5.0) < 0.5] = np.nan
    north, south = slab_outflow_rate(position, velocity, mass, 5.0, 2.0)
    assert south == 0 and north == pytest.approx(300.0, rel=1e-12)
    # a centre moves the planes with it
    north, _ = slab_outflow_rate(position, velocity, np.full(z.size, 2.0), 4.0, 2.0, centre=[0.0, 0.0, 1.0])
    assert north == pytest.approx(600.0, rel=1e-12)


def test_window_rate_of_a_linear_counter_is_its_slope():
    times = np.linspace(0.0, 10.0, 41)
    rate = window_rate(times, 3.0 * times + 1.0, 2.0)
    assert np.all(np.isnan(rate[times < 2.0])) and np.allclose(rate[times >= 2.0], 3.0, rtol=1e-12)


def test_steadiness_of_a_sampled_rate():
    times = np.arange(0.0, 20.0, 0.5)
    rates = np.where(times < 10, 5.0, 1.0 + 0.2 * np.sin(times))
    steady = steadiness(times, rates, 10.0)
    assert steady.samples == 20 and steady.mean == pytest.approx(np.mean(1.0 + 0.2 * np.sin(times[20:])))
    assert steady.within(0.30) and not steady.within(0.1)
    assert not steadiness(times, rates, 0.0).within(0.30)
    with pytest.raises(ValueError, match="no sample"):
        steadiness(times, rates, 30.0)
