"""Particle lattices for test problems (code units).

Close-packed lattices are the default for SPH test problems: their neighbour
shells are nearly isotropic.  When a flow stretches a lattice along one axis
(the rarefaction of a shock tube) the orientation matters, because the
planes of particles normal to that axis move apart while their spacing within
the plane stays.  The kernel then samples fewer planes, and the SPH pressure
gradient of a linear pressure field is no longer exact:

- simple cubic, stretched by 2: one neighbour layer inside the kernel along the
  stretched axis; the Sod star pressure came out 30% high (0.39 for 0.303);
- face-centred cubic with a cube axis along the stretch (:func:`close_packed_lattice`):
  planes ``a / 2 = 0.71 d`` apart (``d`` the nearest-neighbour distance); stretched
  by 2.35 (Sod's rarefaction, density 1 to 0.426) the gradient is 7% short with
  the cubic and the quintic kernel alike, and the Sod star pressure 8% high at
  every resolution;
- hexagonal close packing with rows along the stretch (:func:`hexagonal_close_packed`):
  planes ``d / 2`` apart; stretched by 2.35 the gradient is within 0.1% with the
  quintic kernel and about 1% with the cubic (docs/performance/shocks.md).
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


def hexagonal_close_packed(lower, upper, counts):
    """Hexagonal close-packed lattice with rows along x filling ``[lower, upper)``; ``counts`` = (per row, rows, layers).

    Points sit in rows along x at the nearest-neighbour spacing ``d``; the rows
    of a layer lie ``sqrt(3)/2 d`` apart in y, every other one shifted by
    ``d/2`` along x (a triangular layer); layers lie ``sqrt(2/3) d`` apart in z,
    every other one shifted by ``(d/2, d/(2 sqrt 3))`` (ABAB stacking).  The
    box is ideal for ``(upper - lower) / counts = (d, sqrt(3)/2 d, sqrt(2/3) d)``;
    otherwise the lattice is stretched to tile it exactly.  Rows and layers must
    be even so that the box can be periodic in y and z; along x the first and
    last planes lie ``d/4`` inside the box.  Returns ``(points, volume per point)``.
    """
    lower = np.asarray(lower, dtype=float)
    upper = np.asarray(upper, dtype=float)
    counts = np.asarray(counts, dtype=int)
    if counts.shape != (3,) or np.any(counts < 1) or counts[1] % 2 or counts[2] % 2:
        raise ValueError(f"hexagonal_close_packed needs (points per row >= 1, even rows, even layers), got "
                         f"{counts.tolist()}")
    per_row, rows, layers = counts
    step = (upper - lower) / counts
    i, j, k = np.meshgrid(np.arange(per_row), np.arange(rows), np.arange(layers), indexing="ij")
    shift = (k % 2).ravel()
    x = (i.ravel() + 0.25 + 0.5 * (j.ravel() % 2) + 0.5 * shift) % per_row
    y = j.ravel() + 0.25 + shift / 3.0
    z = k.ravel() + 0.5
    points = lower + np.stack([x, y, z], axis=1) * step
    return points, float(np.prod(step))


def cells_for(extent, spacing):
    """Number of fcc cells across ``extent`` for a mean interparticle ``spacing`` (at least 1)."""
    return max(1, int(round(extent / (spacing * FCC_CELL))))
