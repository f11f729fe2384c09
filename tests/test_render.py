"""Column-density maps: the deposit keeps the mass and reproduces the projected kernel."""
import numpy as np

from diskjet.core.render import PROJECTED_CUBIC, column_density


def test_mass_is_kept_exactly():
    rng = np.random.default_rng(3)
    pos = rng.normal(size=(2000, 3)) * 0.2
    mass = rng.random(2000)
    h = 0.02 + 0.1 * rng.random(2000)
    inside = np.all(np.abs(pos[:, :2]) + 2 * h[:, None] < 1.0, axis=1)
    image, extent = column_density(pos[inside], mass[inside], h[inside], axes=(0, 1), extent=(-1, 1, -1, 1),
                                   n_pixels=128)
    pixel = (extent[1] - extent[0]) / 128
    # every particle's footprint lies in the image: the map holds all its mass (round-off only)
    np.testing.assert_allclose(image.sum() * pixel ** 2, mass[inside].sum(), rtol=1e-12)


def test_particles_smaller_than_a_pixel_are_not_lost():
    pos = np.array([[0.013, -0.21, 0.5]])
    image, extent = column_density(pos, np.array([2.0]), np.array([1e-6]), extent=(-1, 1, -1, 1), n_pixels=16)
    assert np.count_nonzero(image) == 1
    np.testing.assert_allclose(image.sum() * (2 / 16) ** 2, 2.0)


def test_single_particle_profile_is_the_projected_kernel():
    # a well-resolved particle: the map follows F(q) of the M4 spline, normalised to the mass
    image, extent = column_density(np.zeros((1, 3)), np.array([1.0]), np.array([0.5]), extent=(-1, 1, -1, 1),
                                   n_pixels=201)
    q_table = np.linspace(0, 2, PROJECTED_CUBIC.size)
    norm = np.trapezoid(2 * np.pi * q_table * PROJECTED_CUBIC, q_table) * 0.5 ** 2  # integral over the plane
    centre = image[100, 100]
    np.testing.assert_allclose(centre, PROJECTED_CUBIC[0] / norm, rtol=2e-3)
    # along the x axis, at q = 1
    pixel = 2 / 201
    k = 100 + int(round(0.5 / pixel))
    x = -1 + (k + 0.5) * pixel
    expected = np.interp(x / 0.5, q_table, PROJECTED_CUBIC) / norm
    np.testing.assert_allclose(image[100, k], expected, rtol=1e-2)
