"""Column-density maps: the deposit keeps the mass and reproduces the projected kernel; inclined views."""
import math

import numpy as np
import pytest

from diskjet.core.render import PROJECTED_CUBIC, column_density, column_density_inclined, view_rotation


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


def test_quantities_deposited_together_are_each_deposited_as_alone():
    """Mass and momenta share each particle's footprint: one deposit of the stack equals one per quantity.

    Particles straddle the edges (their footprints are normalised over pixels
    outside the map too), and some are smaller than a pixel; round-off only.
    """
    rng = np.random.default_rng(8)
    n = 3000
    pos = rng.normal(size=(n, 3)) * 0.5
    mass = rng.random(n)
    h = np.where(rng.random(n) < 0.1, 1e-5, 0.02 + 0.2 * rng.random(n))
    stack = np.stack([mass, mass * rng.normal(size=n), mass * rng.normal(size=n)])
    frame = dict(extent=(-1, 1, -0.5, 0.5), n_pixels=64)
    together, extent = column_density_inclined(pos, stack, h, 0.7, **frame)
    assert together.shape == (3, 32, 64)
    for quantity, image in zip(stack, together):
        alone, extent_alone = column_density_inclined(pos, quantity, h, 0.7, **frame)
        assert extent_alone == extent
        np.testing.assert_allclose(image, alone, rtol=1e-13, atol=1e-13 * np.abs(alone).max())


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


def _blob(n=1500, seed=5):
    rng = np.random.default_rng(seed)
    pos = rng.normal(size=(n, 3)) * np.array([0.3, 0.2, 0.1]) + np.array([0.05, -0.02, 0.03])
    return pos, rng.random(n), 0.02 + 0.06 * rng.random(n)


@pytest.mark.parametrize("degrees", [0.0, 37.0, 60.0, 90.0, 150.0])
def test_inclined_view_keeps_the_mass_in_the_frame(degrees):
    pos, mass, h = _blob()
    centre = np.array([0.05, -0.02, 0.03])
    turned = (pos - centre) @ view_rotation(math.radians(degrees)).T
    # particles whose whole footprint lies in the frame of the turned view
    inside = np.all(np.abs(turned[:, :2]) + 2 * h[:, None] < 1.0, axis=1)
    assert 0.5 * pos.shape[0] < inside.sum() < pos.shape[0]
    image, extent = column_density_inclined(pos[inside], mass[inside], h[inside], math.radians(degrees),
                                            centre=centre, extent=(-1, 1, -1, 1), n_pixels=96)
    pixel = (extent[1] - extent[0]) / 96
    # the deposit normalises each footprint: the sum is the mass to round-off
    np.testing.assert_allclose(image.sum() * pixel ** 2, mass[inside].sum(), rtol=1e-12)


def test_zero_inclination_is_the_face_on_view_and_ninety_the_edge_on_view():
    pos, mass, h = _blob()
    frame = dict(extent=(-0.8, 0.8, -0.8, 0.8), n_pixels=80)
    face_on, _ = column_density(pos, mass, h, axes=(0, 1), **frame)
    edge_on, _ = column_density(pos, mass, h, axes=(0, 2), **frame)
    at_0, _ = column_density_inclined(pos, mass, h, 0.0, **frame)
    at_90, _ = column_density_inclined(pos, mass, h, math.pi / 2, **frame)
    # 0: the rotation is the identity; pi/2: cos(pi/2) = 6e-17 moves positions by round-off only
    np.testing.assert_allclose(at_0, face_on, rtol=1e-13, atol=1e-13 * face_on.max())
    np.testing.assert_allclose(at_90, edge_on, rtol=1e-10, atol=1e-12 * edge_on.max())
    assert not np.allclose(face_on, edge_on, atol=1e-3 * face_on.max())  # the two views do differ


def test_inclined_ring_is_an_ellipse_and_the_axis_rises_by_sin_i():
    # a thin ring of radius 1 seen at i: x spread <u^2> = 1/2, v spread <v^2> = cos^2 i / 2; the spherical
    # kernel and the pixels add the same variance to both, so the difference is sin^2 i / 2
    phi = np.linspace(0, 2 * np.pi, 720, endpoint=False)
    ring = np.column_stack([np.cos(phi), np.sin(phi), np.zeros_like(phi)])
    mass, h = np.ones(phi.size), np.full(phi.size, 0.02)
    inclination = math.radians(60)
    image, extent = column_density_inclined(ring, mass, h, inclination, extent=(-1.3, 1.3, -1.3, 1.3),
                                            n_pixels=260)
    pixel = 2.6 / 260
    centres = -1.3 + (np.arange(260) + 0.5) * pixel
    weight = image / image.sum()
    u2 = float((weight * centres[None, :] ** 2).sum())
    v2 = float((weight * centres[:, None] ** 2).sum())
    # 1e-5: the pixel grid's sampling of the ring (pixel / radius = 0.01; measured 5e-8)
    assert u2 - v2 == pytest.approx(math.sin(inclination) ** 2 / 2, abs=1e-5)
    # a clump on the axis at height z appears at v = z sin i and u = 0
    clump, extent = column_density_inclined(np.array([[0.0, 0.0, 1.0]]), np.ones(1), np.array([0.1]), inclination,
                                            extent=(-1.3, 1.3, -1.3, 1.3), n_pixels=260)
    weight = clump / clump.sum()
    # 1e-6: the pixels' sampling of the footprint (measured 8e-9)
    assert float((weight * centres[:, None]).sum()) == pytest.approx(math.sin(inclination), abs=1e-6)
    assert float((weight * centres[None, :]).sum()) == pytest.approx(0.0, abs=1e-6)
