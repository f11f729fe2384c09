"""Compiled checks of the values a step computed, over the particles it computed them for.

Block steps check the few particles of a substep: numpy's fancy indexing and
reductions would cost more than the checks (a few microseconds per call).
"""
import numpy as np
from numba import njit


@njit(cache=True)
def rows_finite(values, rows):
    """True when every entry in the rows ``rows`` of the 2D array ``values`` is finite."""
    for a in range(rows.size):
        i = rows[a]
        for k in range(values.shape[1]):
            if not np.isfinite(values[i, k]):
                return False
    return True


@njit(cache=True)
def any_nonzero(values, rows):
    """True when ``values[rows]`` holds a non-zero entry (a status flag)."""
    for a in range(rows.size):
        if values[rows[a]] != 0:
            return True
    return False


@njit(cache=True)
def collapsed_step(rows, dt_desired, tick_start, tick_end, tick, min_step, collapse, time):
    """Position in ``rows`` of a particle whose desired step collapsed, or -1.

    A step collapsed when it is below ``min_step`` or more than ``collapse``
    times shorter than the step just taken (``(tick_end - tick_start) tick``);
    the first such particle is returned.  Otherwise, when the shortest desired
    step no longer advances ``time`` in floating point, that particle is
    returned (the first of the shortest).  Code time throughout.
    """
    shortest = 0
    for a in range(rows.size):
        i = rows[a]
        dt = dt_desired[i]
        if dt < min_step or dt * collapse < (tick_end[i] - tick_start[i]) * tick:
            return a
        if dt < dt_desired[rows[shortest]]:
            shortest = a
    if rows.size and time + dt_desired[rows[shortest]] == time:
        return shortest
    return -1
