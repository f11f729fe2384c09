"""Particle lattices for test problems (code units).

The close-packed (face-centred cubic) lattice is the default for SPH test
problems: its neighbour shells are nearly isotropic, so when a flow stretches
it along one axis (a rarefaction in a shock tube) the pressure gradient stays
accurate.  A simple cubic lattice stretched by a factor 2 leaves a single
neighbour layer inside the kernel along the stretched axis and biases the
pressure force; in the Sod test that raised the star pressure by 30%
(0.39 instead of 0.303), against 10% with the fcc lattice at the same N.
"""
import numpy as np

#: fcc cell edge in units of the mean interparticle spacing (4 particles per cell)
FCC_CELL = 4.0 ** (1.0 / 3.0)

_FCC_BASIS = np.array([[0.0, 0.0, 0.0], [0.5, 0.5, 0.0], [0.5, 0.0, 0.5], [0.0, 0.5, 0.5]]) + 0.25


def cubic_lattice(lower, upper, spacing):
    """Points of a simple cubic lattice filling ``[lower, upper)``, offset by half a spacing.

    The number of layers along each axis is ``round(extent / spacing)``; the
    spacing along each axis is then adjusted so that the layers tile the box
    exactly (a periodic box has no seam).  Returns ``(points, counts)``.
    """
    lower = np.asarray(lower, dtype=float)
    upper = np.asarray(upper, dtype=float)
    counts = np.maximum(np.rint((upper - lower) / spacing).astype(int), 1)
    axes = [lower[k] + (np.arange(counts[k]) + 0.5) * (upper[k] - lower[k]) / counts[k] for k in range(3)]
    grid = np.meshgrid(*axes, indexing="ij")
    return np.stack(grid, axis=-1).reshape(-1, 3), counts


def close_packed_lattice(lower, upper, cells):
    """Face-centred cubic lattice with ``cells`` (3 ints) unit cells across ``[lower, upper)``.

    Each cell holds 4 points; the cell may be slightly non-cubic so that the
    box is tiled exactly.  Returns ``(points, cell_volume / 4)``: the volume per point.
    """
    lower = np.asarray(lower, dtype=float)
    upper = np.asarray(upper, dtype=float)
    cells = np.maximum(np.asarray(cells, dtype=int), 1)
    edge = (upper - lower) / cells
    index = np.stack(np.meshgrid(*[np.arange(c) for c in cells], indexing="ij"), axis=-1).reshape(-1, 1, 3)
    points = ((index + _FCC_BASIS[None]) * edge + lower).reshape(-1, 3)
    return points, float(np.prod(edge)) / 4.0


def cells_for(extent, spacing):
    """Number of fcc cells across ``extent`` for a mean interparticle ``spacing`` (at least 1)."""
    return max(1, int(round(extent / (spacing * FCC_CELL))))
