"""Kepler drifts: every body moved exactly along its two-body orbit about a central mass (code units).

The drift of a Wisdom-Holman splitting (Wisdom & Holman 1991): the flow of
the Hamiltonian of independent Kepler orbits about the central mass, solved in
universal variables (Stiefel & Scheifele 1971; Danby 1988), so that one
formula serves elliptic, near-parabolic, parabolic, hyperbolic and radial
orbits.  With ``r0, v0`` the position and velocity relative to the centre,
``mu = G M``, ``eta0 = r0 . v0``, ``beta = 2 mu / |r0| - |v0|^2`` and the
functions ``G_n(X) = X^n c_n(beta X^2)`` of the Stumpff functions
``c_n(z) = sum_k (-z)^k / (2k + n)!``, the universal anomaly ``X`` of a step
``dt`` solves Kepler's equation::

    dt = |r0| X + eta0 G_2 + zeta0 G_3,     zeta0 = mu - beta |r0|,

whose derivative ``r(X) = |r0| + eta0 G_1 + zeta0 G_2 > 0`` is the new
distance, so the root is unique; it is found by Halley iterations kept inside
a bracket (a bisection where a step would leave it).  Bound orbits first
drop whole periods from ``dt`` (the identity).  Then, with Gauss's f and g
functions::

    r = (1 - mu G_2/|r0|) r0 + (|r0| G_1 + eta0 G_2) v0,
    v = -mu G_1/(|r0| r) r0 + (1 - mu G_2/r) v0.

The increments are formed directly (``f - 1``, ``g``, ``g' - 1``), so a
short step loses no digits to cancellation.

Short steps
-----------
At most substeps most of a disc's particles drift a tiny fraction of their
orbit, and the Taylor guess of ``X`` (to third order in the step) is so close
that the first Halley step meets the tolerance: on a near-circular orbit up to
a tenth of its radian.  The drifts copy the bodies into plain columns of
:data:`BLOCK` rows, and :func:`short_step_increments` follows that path for
all of them with no branch, so that the compiler runs its loop on the vector
units, and :func:`second_iteration_increments` the path of those whose second
Halley step converges (the longer steps of eccentric orbits); the bodies they
do not solve go to :func:`kepler_increments`.  All make the same operations in
the same order: the results are the same to the bit whichever solves a body.
Divisions, which bound the vector loops' speed, are few: one for ``1/r0``, one
for the period's anomaly, one per Halley step and one for ``1/r``.

A central mass that moves
-------------------------
The bodies then drift in democratic heliocentric coordinates (Duncan, Levison
& Lee 1998): heliocentric positions ``Q_b = x_b - x_c`` and barycentric
velocities ``u_b = v_b - V_cm``.  The Hamiltonian splits into the Kepler part,
the "jump" of the central mass and the free drift of the centre of mass, all
three solved exactly.  In the reduced-mass form (Hernandez & Dehnen 2017,
"WHDS") body ``b`` orbits with ``mu_b = G (M_c + m_b)`` in the variable
``w_b = u_b (1 + m_b/M_c)`` and the jump moves it by the momentum of the
*other* bodies, so a lone body is the exact two-body problem:

    jump(dt/2):   Q_b += dt/2 (S - m_b u_b) / M_c,        S = sum_b m_b u_b = M_c (V_cm - v_c)
    Kepler(dt):   (Q_b, w_b) along the orbit of mu_b
    jump(dt/2)    with the new S
    centre:       X_cm += V_cm dt,  x_c = X_cm - sum_b m_b Q_b / M,  v_c = V_cm - S / M_c

The plain form (``reduced = False``) orbits with ``mu = G M_c`` in ``u_b`` and
jumps by ``S / M_c``.  Every sum is made per chunk of rows in a fixed order,
so the result does not depend on the thread count, and the total momentum
``M V_cm`` is kept to round-off.  A fixed (anchored) centre has no jump: each
body orbits it with ``mu = G M_c``.
"""
import math

import numpy as np
from numba import njit, prange

from .softening import NEWTON, softened

#: Halley iterations at most (a few suffice; the bracket guarantees progress)
MAX_ITERATIONS = 64

#: the sums of a drift are made in this many chunks of rows (fixed, so that no result depends on the threads)
CHUNKS = 64

#: below this many rows the passes run in one chunk (starting threads costs more)
SERIAL_BELOW = 2048


#: 1/6 as a constant of the compiled code (a division by 6.0 would stay a division: it is not exact)
_SIXTH = 1.0 / 6.0

#: coefficients 1/(2k + 2)! and 1/(2k + 3)! of the series of c2 and c3 (k = 0 ... 9; the next term is below 1e-19)
_C2 = np.array([1.0 / math.factorial(2 * k + 2) for k in range(10)])
_C3 = np.array([1.0 / math.factorial(2 * k + 3) for k in range(10)])


@njit(inline="always", cache=True)
def stumpff(z):
    """Stumpff functions ``(c0, c1, c2, c3)`` of ``z`` (dimensionless; series below ``|z| < 1``, closed forms above).

    ``c0 = cos(sqrt z)``, ``c1 = sin(sqrt z)/sqrt z``, ``c2 = (1 - c0)/z``,
    ``c3 = (1 - c1)/z`` (hyperbolic functions of ``sqrt(-z)`` for ``z < 0``).
    """
    a = abs(z)
    if a < 1.0:
        # c_n = sum_k (-z)^k / (2k + n)!, and c0 = 1 - z c2, c1 = 1 - z c3; the terms up to a first one below
        # 1e-17 (most steps of a resolved orbit have |z| = (Omega dt)^2 below 0.01)
        top = 4 if a < 0.01 else (6 if a < 0.1 else 8)
        c2 = _C2[top]
        c3 = _C3[top]
        for k in range(top - 1, -1, -1):
            c2 = _C2[k] - z * c2
            c3 = _C3[k] - z * c3
        return 1.0 - z * c2, 1.0 - z * c3, c2, c3
    if z > 0.0:
        s = math.sqrt(z)
        c0 = math.cos(s)
        c1 = math.sin(s) / s
        half = math.sin(0.5 * s)
        return c0, c1, 2.0 * half * half / z, (1.0 - c1) / z
    s = math.sqrt(-z)
    c0 = math.cosh(s)
    c1 = math.sinh(s) / s
    half = math.sinh(0.5 * s)
    return c0, c1, 2.0 * half * half / (-z), (c1 - 1.0) / (-z)


@njit(cache=True)
def kepler_increments(x, y, z, vx, vy, vz, mu, dt):
    """Change of position and velocity ``(dx, dy, dz, dvx, dvy, dvz)`` along the Kepler orbit of ``mu`` over ``dt``.

    Parameters
    ----------
    x, y, z : float
        Position relative to the centre [code length].
    vx, vy, vz : float
        Velocity relative to the centre [code velocity].
    mu : float
        ``G M`` of the orbit [code length^3 / code time^2].
    dt : float
        Step [code time]; negative runs the orbit backwards.

    Returns
    -------
    tuple of float
        The increments of position [code length] and velocity [code velocity].
        A body at the centre, or a centre of no mass, moves in a straight line.
    """
    r0 = math.sqrt(x * x + y * y + z * z)
    if r0 == 0.0 or mu <= 0.0 or dt == 0.0:
        return vx * dt, vy * dt, vz * dt, 0.0, 0.0, 0.0
    inv_r0 = 1.0 / r0
    v2 = vx * vx + vy * vy + vz * vz
    eta0 = x * vx + y * vy + z * vz
    beta = 2.0 * mu * inv_r0 - v2
    zeta0 = mu - beta * r0
    t = dt
    guess = taylor_anomaly(t, inv_r0, eta0, zeta0)
    # a bracket [lo, hi] of X with F(lo) <= 0 <= F(hi); F is increasing (F' = r > 0)
    if beta > 0.0:
        x_period = 2.0 * math.pi / math.sqrt(beta)
        if abs(t) * beta >= mu * x_period:  # a step of a period or more (the period is mu x_period / beta)
            period = mu * x_period / beta
            t = t - period * math.trunc(t / period)  # whole periods are the identity
            guess = t * beta / mu  # the mean motion
        lo, hi = (0.0, x_period) if t >= 0.0 else (-x_period, 0.0)
    else:
        # unbound: X grows like log(t) once the body recedes, so the bracket starts below exp overflow and doubles
        edge = abs(t) / r0
        if beta < 0.0:
            edge = min(edge, 30.0 / math.sqrt(-beta))
        lo, hi = (0.0, edge) if t > 0.0 else (-edge, 0.0)
        for _ in range(1100):
            edge = hi if t > 0.0 else lo
            c0, c1, c2, c3 = stumpff(beta * edge * edge)
            f = r0 * edge + eta0 * edge * edge * c2 + zeta0 * edge * edge * edge * c3 - t
            if (f >= 0.0) == (t > 0.0):
                break
            if t > 0.0:
                lo, hi = hi, 2.0 * hi
            else:
                lo, hi = 2.0 * lo, lo
    X = guess if lo < guess < hi else 0.5 * (lo + hi)
    last = hi - lo  # the step before the previous one (a bisection when Halley does not halve it)
    g1 = 0.0
    g2 = 0.0
    fresh = False  # whether g1, g2 are those of X
    for _ in range(MAX_ITERATIONS):
        X2 = X * X
        c0, c1, c2, c3 = stumpff(beta * X2)
        g0 = c0
        g1 = X * c1
        g2 = X2 * c2
        fresh = True
        f = r0 * X + eta0 * g2 + zeta0 * X2 * X * c3 - t
        if f == 0.0:
            break
        if f < 0.0:
            lo = X
        else:
            hi = X
        fp = r0 + eta0 * g1 + zeta0 * g2
        fpp = eta0 * g0 + zeta0 * g1
        step = halley(f, fp, fpp)
        new = X - step
        if lo <= new <= hi and abs(step) <= 0.5 * last:
            if abs(step) <= 1e-7 * abs(new):
                # Halley converges cubically: the root is within round-off of new, and so are G1, G2 at new from
                # their Taylor series about X (dG1/dX = G0, dG2/dX = G1, dG0/dX = -beta G1)
                g1, g2 = (g1 - step * g0 - 0.5 * step * step * beta * g1, g2 - step * g1 + 0.5 * step * step * g0)
                X = new
                break
        else:
            new = 0.5 * (lo + hi)  # a bisection: the iteration stays inside the bracket and the bracket shrinks
        last = abs(new - X)
        X = new
        fresh = False
        if last <= 2.2e-16 * abs(X):
            break
    if not fresh:
        c0, c1, c2, c3 = stumpff(beta * X * X)
        g1 = X * c1
        g2 = X * X * c2
    return f_and_g_increments(x, y, z, vx, vy, vz, mu, r0, inv_r0, eta0, zeta0, g1, g2)


@njit(inline="always", cache=True)
def taylor_anomaly(t, inv_r0, eta0, zeta0):
    """The universal anomaly ``X`` of a step ``t`` [code time] from its Taylor series to third order in ``t``.

    ``X = t/r0 - eta0 t^2/(2 r0^3) + (eta0^2/(2 r0^5) - zeta0/(6 r0^4)) t^3``,
    the inverse of ``t = r0 X + eta0 X^2/2 + zeta0 X^3/6 + O(X^4)`` (``inv_r0
    = 1/r0`` [1/code length], ``eta0``, ``zeta0`` as in the module's
    docstring): on a near-circular orbit the first Halley step from it meets
    the tolerance for steps up to a tenth of the orbit's radian (the short
    Stumpff series' limit); an eccentric orbit's longer steps take a second.
    """
    a = t * inv_r0
    return a * (1.0 + a * inv_r0 * (-0.5 * eta0 + a * (0.5 * eta0 * eta0 * inv_r0 - _SIXTH * zeta0)))


@njit(inline="always", cache=True)
def halley(f, fp, fpp):
    """Halley's step ``f / (f' - f f''/(2 f'))`` to a root of ``F`` (``F = f, F' = fp, F'' = fpp``; one division)."""
    return f * fp / (fp * fp - 0.5 * f * fpp)


@njit(error_model="numpy", cache=True)
def f_and_g_increments(x, y, z, vx, vy, vz, mu, r0, inv_r0, eta0, zeta0, g1, g2):
    """The increments of position and velocity from Gauss's f and g functions at the universal anomaly's ``G1, G2``.

    ``x .. vz`` the position [code length] and velocity [code velocity]
    relative to the centre, ``mu`` [code length^3 / code time^2], ``r0 =
    |r|``, ``inv_r0 = 1/r0``, ``eta0 = r . v``, ``zeta0 = mu - beta r0`` of
    the start; ``g1``, ``g2`` the functions ``G1, G2`` of the solved ``X``
    (see the module's docstring).
    """
    r = r0 + eta0 * g1 + zeta0 * g2
    inv_r = 1.0 / r
    f_m1 = -mu * g2 * inv_r0
    g = r0 * g1 + eta0 * g2
    fdot = -mu * g1 * inv_r0 * inv_r
    gdot_m1 = -mu * g2 * inv_r
    return (f_m1 * x + g * vx, f_m1 * y + g * vy, f_m1 * z + g * vz,
            fdot * x + gdot_m1 * vx, fdot * y + gdot_m1 * vy, fdot * z + gdot_m1 * vz)


#: rows that :func:`short_step_increments` takes at once: its loop is vectorised over one block's columns.  The
#: work arrays of a drift's 64 chunks (16 rows of BLOCK) then take 512 KiB, below the allocator's threshold for
#: mapping fresh pages (diskjet.allocator.MMAP_THRESHOLD): with 128, each drift mapped and faulted in 1 MiB anew
BLOCK = 64

#: blocks of a chunk that go straight to the full solve after one of which the short paths solved under a quarter
#: (long steps: the same results, without the short path's cost; a chunk's rows are neighbours in the tree order)
SKIP_AFTER_MISS = 8

#: the mark (row 13 of a block) of a column whose first Halley step missed the tolerance inside the bracket
SECOND_TRY = 0.5

# rows of a block's work array: the inputs (position, velocity, mu), the increments and whether each was found; the
# moving centre's drift adds each body's mass and the inverse of its velocity's scale (see _load_heliocentric)
_X, _Y, _Z, _VX, _VY, _VZ, _MU = range(7)
_DX, _DVX, _SOLVED = 7, 10, 13
_MASS, _SCALE = 14, 15
_WORK_ROWS = 16

# the Stumpff series' coefficients of kepler_increments' shortest steps (top = 4), as constants of the compiled code
_C2_0, _C2_1, _C2_2, _C2_3, _C2_4 = (float(c) for c in _C2[:5])
_C3_0, _C3_1, _C3_2, _C3_3, _C3_4 = (float(c) for c in _C3[:5])


@njit(error_model="numpy", cache=True)
def _short_orbit(work, k, dt):
    # column k's orbit as kepler_increments begins it: (its position, velocity and mu, r0, 1/r0, eta0, zeta0, beta,
    # the Taylor guess of X, the X of a period, whether kepler_increments would start its iterations from the guess: a
    # bound orbit, no straight line, no whole periods to drop, the guess inside the bracket [0, X of a period])
    x = work[_X, k]
    y = work[_Y, k]
    z = work[_Z, k]
    vx = work[_VX, k]
    vy = work[_VY, k]
    vz = work[_VZ, k]
    mu = work[_MU, k]
    r0 = math.sqrt(x * x + y * y + z * z)
    inv_r0 = 1.0 / r0
    v2 = vx * vx + vy * vy + vz * vz
    eta0 = x * vx + y * vy + z * vz
    beta = 2.0 * mu * inv_r0 - v2
    zeta0 = mu - beta * r0
    t = dt
    X = taylor_anomaly(t, inv_r0, eta0, zeta0)
    x_period = 2.0 * math.pi / math.sqrt(beta)
    starts = (r0 > 0.0) & (mu > 0.0) & (beta > 0.0) & (abs(t) * beta < mu * x_period) & (0.0 < X) & (X < x_period)
    return (x, y, z, vx, vy, vz, mu), r0, inv_r0, eta0, zeta0, beta, X, x_period, starts


@njit(error_model="numpy", cache=True)
def _halley_step(r0, eta0, zeta0, beta, t, X, lo, hi):
    # one iteration of kepler_increments' loop from X with the bracket [lo, hi], the short Stumpff series (top = 4):
    # (the new X, the Halley step, the bracket after F(X), G0, G1, G2 at X, |beta X^2|, F(X))
    X2 = X * X
    s = beta * X2
    c2 = _C2_3 - s * _C2_4
    c3 = _C3_3 - s * _C3_4
    c2 = _C2_2 - s * c2
    c3 = _C3_2 - s * c3
    c2 = _C2_1 - s * c2
    c3 = _C3_1 - s * c3
    c2 = _C2_0 - s * c2
    c3 = _C3_0 - s * c3
    g0 = 1.0 - s * c2
    g1 = X * (1.0 - s * c3)
    g2 = X2 * c2
    f = r0 * X + eta0 * g2 + zeta0 * X2 * X * c3 - t
    lo = X if f < 0.0 else lo
    hi = hi if f < 0.0 else X
    fp = r0 + eta0 * g1 + zeta0 * g2
    fpp = eta0 * g0 + zeta0 * g1
    step = halley(f, fp, fpp)
    return X - step, step, lo, hi, g0, g1, g2, abs(s), f


@njit(error_model="numpy", cache=True)
def _converged_increments(body, r0, inv_r0, eta0, zeta0, beta, step, g0, g1, g2):
    # kepler_increments' end after its last Halley step: G1, G2 at the new X from their Taylor series, then the
    # increments of the body's position and velocity (body: as _short_orbit returns it) from the f and g functions
    x, y, z, vx, vy, vz, mu = body
    g1, g2 = (g1 - step * g0 - 0.5 * step * step * beta * g1, g2 - step * g1 + 0.5 * step * step * g0)
    return f_and_g_increments(x, y, z, vx, vy, vz, mu, r0, inv_r0, eta0, zeta0, g1, g2)


@njit(error_model="numpy", cache=True)
def _store_increments(work, k, increments, take):
    # rows DX-DVZ of column k: the increments where take, as they were elsewhere
    for row in range(6):
        work[_DX + row, k] = increments[row] if take else work[_DX + row, k]


@njit(error_model="numpy", cache=True)
def short_step_increments(work, dt, count):
    """:func:`kepler_increments` of the columns ``0 .. count-1`` of ``work`` where its first Halley step converges.

    ``work`` (at least 14 rows, BLOCK columns) holds in its rows 0-6 each
    body's position and velocity relative to the centre [code length, code
    velocity] and ``mu`` [code length^3 / code time^2]; ``dt`` > 0 [code
    time].  Rows 7-12 receive the increments of position and velocity, row 13
    1.0 where they were found, :data:`SECOND_TRY` where the Halley step stayed
    inside the bracket but missed the tolerance (the second step of
    :func:`second_iteration_increments` may meet it), 0.0 where the caller
    must solve with kepler_increments.

    This is the path kepler_increments takes for a bound orbit and a step
    shorter than its period, whose Taylor guess of the universal anomaly is
    so close that one Halley step meets the tolerance (a drift of most of a
    disc's particles at most substeps): the same operations in the same
    order, so the same results to the bit, and no branch, so that the loop
    runs on the vector units.  Where a test fails the values computed are
    not used (and may be inf or nan: no error is raised).
    """
    for k in range(count):
        body, r0, inv_r0, eta0, zeta0, beta, X0, x_period, starts = _short_orbit(work, k, dt)
        X1, step, lo, hi, g0, g1, g2, s0, _ = _halley_step(r0, eta0, zeta0, beta, dt, X0, 0.0, x_period)
        # kepler_increments' tests, in its order: the short series of the Stumpff functions, a Halley step that
        # stays in the bracket, at least halves it and meets the tolerance.  F(X) = 0 exactly, where
        # kepler_increments stops at X, gives a step of +0.0 here and the same G1, G2 (X > 0, so G1, G2 > 0 and
        # g - 0.0 is g)
        inside = starts & (s0 < 0.01) & (lo <= X1) & (X1 <= hi) & (abs(step) <= 0.5 * x_period)
        found = inside & (abs(step) <= 1e-7 * abs(X1))
        _store_increments(work, k, _converged_increments(body, r0, inv_r0, eta0, zeta0, beta, step, g0, g1, g2), True)
        work[_SOLVED, k] = 1.0 if found else (SECOND_TRY if inside else 0.0)


@njit(error_model="numpy", cache=True)
def second_iteration_increments(work, dt, count):
    """:func:`short_step_increments` for the columns it left, where kepler_increments' second Halley step converges.

    The same ``work`` rows; a column already solved is left as it is.  This
    is the path of the longer short steps of eccentric orbits (the Taylor
    guess, to third order in the step, then misses by more than the
    tolerance, and Halley's cubic convergence meets it at the second step; on
    a near-circular orbit the first step meets it up to the Stumpff series'
    limit, a tenth of the orbit's radian): the same operations as
    kepler_increments, in the same order, in a loop with no branch.
    """
    for k in range(count):
        body, r0, inv_r0, eta0, zeta0, beta, X0, x_period, starts = _short_orbit(work, k, dt)
        X1, step1, lo, hi, _, _, _, s0, f0 = _halley_step(r0, eta0, zeta0, beta, dt, X0, 0.0, x_period)
        # the first iteration moved X inside the bracket, by at most half of it, and not yet within the tolerance
        # (nor within round-off, where kepler_increments stops without a second one)
        last = abs(X1 - X0)
        first = starts & (s0 < 0.01) & (f0 != 0.0) & (lo <= X1) & (X1 <= hi) & (abs(step1) <= 0.5 * x_period) \
            & (abs(step1) > 1e-7 * abs(X1)) & (last > 2.2e-16 * abs(X1))
        # F(X1) = 0 exactly (common: Halley's cubic convergence) is a second step of +0.0, as in short_step_increments
        X2, step2, lo, hi, g0, g1, g2, s1, _ = _halley_step(r0, eta0, zeta0, beta, dt, X1, lo, hi)
        found = first & (s1 < 0.01) & (lo <= X2) & (X2 <= hi) & (abs(step2) <= 0.5 * last) \
            & (abs(step2) <= 1e-7 * abs(X2))
        take = found & (work[_SOLVED, k] != 1.0)
        _store_increments(work, k, _converged_increments(body, r0, inv_r0, eta0, zeta0, beta, step2, g0, g1, g2),
                          take)
        work[_SOLVED, k] = 1.0 if take else work[_SOLVED, k]


@njit(inline="always", cache=True)
def solve_block(work, dt, count):
    """The short paths of a block: :func:`short_step_increments`, then :func:`second_iteration_increments` where
    columns are left that a second Halley step may solve; returns how many columns they solved."""
    short_step_increments(work, dt, count)
    solved = 0
    retry = 0
    for k in range(count):
        solved += work[_SOLVED, k] == 1.0
        retry += work[_SOLVED, k] == SECOND_TRY
    if retry:
        second_iteration_increments(work, dt, count)
        solved = 0
        for k in range(count):
            solved += work[_SOLVED, k] == 1.0
    return solved


@njit(inline="always", cache=True)
def try_short_paths(work, dt, count, skip):
    """:func:`solve_block` unless the chunk skips it: ``(whether it ran, the chunk's skip count after the block)``.

    ``skip`` counts the blocks still to go straight to the full solve; a block
    whose short paths solved under a quarter of it sets :data:`SKIP_AFTER_MISS`.
    """
    if dt > 0.0 and skip == 0:
        solved = solve_block(work, dt, count)
        return True, (SKIP_AFTER_MISS if 4 * solved < count else 0)
    return False, max(skip - 1, 0)


@njit(error_model="numpy", cache=True)
def _load_heliocentric(work, pos, vel, mass, centre, v_cm, jump, half, m_c, G, reduced, first, count):
    # rows first ... first+count-1 into a block: Q = x - x_c moved by the first jump(dt/2), then the Kepler problem
    # of each body (Q, w, mu_b) in rows X-MU, the inverse of the scale of w = u (1 + m/M_c), u = v - V_cm, in SCALE
    # and the mass in MASS (a vectorised loop)
    inv_m_c = 1.0 / m_c
    jx, jy, jz = jump[0], jump[1], jump[2]
    cx, cy, cz = centre[0], centre[1], centre[2]
    wx, wy, wz = v_cm[0], v_cm[1], v_cm[2]
    for k in range(count):
        i = first + k
        m = mass[i]
        own = m * inv_m_c if reduced else 0.0  # the reduced-mass form leaves the body's own momentum out
        ux = vel[i, 0] - wx
        uy = vel[i, 1] - wy
        uz = vel[i, 2] - wz
        work[_X, k] = (pos[i, 0] - cx) + half * (jx - own * ux)
        work[_Y, k] = (pos[i, 1] - cy) + half * (jy - own * uy)
        work[_Z, k] = (pos[i, 2] - cz) + half * (jz - own * uz)
        scale = 1.0 + own
        work[_VX, k] = ux * scale
        work[_VY, k] = uy * scale
        work[_VZ, k] = uz * scale
        work[_MU, k] = G * m_c * scale
        work[_SCALE, k] = 1.0 / scale
        work[_MASS, k] = m


@njit(error_model="numpy", cache=True)
def _after_kepler_step(work, count):
    # rows DX-DVZ, the increments of Q and w, become the new Q and u (a vectorised loop)
    for k in range(count):
        inv_scale = work[_SCALE, k]
        work[_DX, k] = work[_X, k] + work[_DX, k]
        work[_DX + 1, k] = work[_Y, k] + work[_DX + 1, k]
        work[_DX + 2, k] = work[_Z, k] + work[_DX + 2, k]
        work[_DVX, k] = (work[_VX, k] + work[_DVX, k]) * inv_scale
        work[_DVX + 1, k] = (work[_VY, k] + work[_DVX + 1, k]) * inv_scale
        work[_DVX + 2, k] = (work[_VZ, k] + work[_DVX + 2, k]) * inv_scale


@njit(inline="always", cache=True)
def _load_block(block, pos, vel, centre, frame_velocity, first, count):
    # rows X-VZ of a block: the positions and velocities of rows first ... first+count-1 relative to the centre
    # and to the frame's velocity
    for k in range(count):
        i = first + k
        block[_X, k] = pos[i, 0] - centre[0]
        block[_Y, k] = pos[i, 1] - centre[1]
        block[_Z, k] = pos[i, 2] - centre[2]
        block[_VX, k] = vel[i, 0] - frame_velocity[0]
        block[_VY, k] = vel[i, 1] - frame_velocity[1]
        block[_VZ, k] = vel[i, 2] - frame_velocity[2]


@njit(inline="always", cache=True)
def solve_the_rest(work, dt, short, count):
    """Rows DX-DVZ of the columns of a block that the short paths did not solve, from :func:`kepler_increments`.

    ``short``: whether :func:`solve_block` went through the block (where it
    did not, every column is solved here).
    """
    for k in range(count):
        if not (short and work[_SOLVED, k] == 1.0):
            increments = kepler_increments(work[_X, k], work[_Y, k], work[_Z, k], work[_VX, k], work[_VY, k],
                                           work[_VZ, k], work[_MU, k], dt)
            for row in range(6):
                work[_DX + row, k] = increments[row]


@njit(parallel=True, cache=True)
def drift_about_fixed(pos, vel, centre, mu, dt):
    """Move every row of ``pos, vel`` along its Kepler orbit of ``mu`` about the anchored point ``centre``.

    ``pos`` (N, 3) [code length] and ``vel`` (N, 3) [code velocity] are
    updated in place; ``centre`` (3,) [code length]; ``mu = G M`` [code
    length^3 / code time^2]; ``dt`` [code time].
    """
    n = pos.shape[0]
    n_chunks = 1 if n < SERIAL_BELOW else CHUNKS
    per_chunk = (n + n_chunks - 1) // n_chunks
    work = np.empty((n_chunks, _WORK_ROWS, BLOCK))
    at_rest = np.zeros(3)  # the velocities as they are (v - 0.0 is v to the bit)
    for c in prange(n_chunks):
        block = work[c]
        end = min(n, (c + 1) * per_chunk)
        skip = 0
        for first in range(c * per_chunk, end, BLOCK):
            count = min(BLOCK, end - first)
            _load_block(block, pos, vel, centre, at_rest, first, count)
            block[_MU, :count] = mu
            short, skip = try_short_paths(block, dt, count, skip)
            solve_the_rest(block, dt, short, count)
            for k in range(count):
                i = first + k
                for row in range(3):
                    pos[i, row] += block[_DX + row, k]
                    vel[i, row] += block[_DVX + row, k]


def _chunks(n):
    return 1 if n < SERIAL_BELOW else CHUNKS


@njit(parallel=True, cache=True)
def _mass_sums(pos, vel, mass, partial):
    # partial[c] = (sum m, sum m x (3), sum m v (3)) of the rows of chunk c
    n = pos.shape[0]
    n_chunks = partial.shape[0]
    per_chunk = (n + n_chunks - 1) // n_chunks
    for c in prange(n_chunks):
        for i in range(c * per_chunk, min(n, (c + 1) * per_chunk)):
            m = mass[i]
            partial[c, 0] += m
            for k in range(3):
                partial[c, 1 + k] += m * pos[i, k]
                partial[c, 4 + k] += m * vel[i, k]


@njit(parallel=True, cache=True)
def _kepler_heliocentric(pos, vel, mass, centre, v_cm, jump, m_c, G, dt, reduced, partial):
    # inertial -> (Q, u); jump(dt/2); Kepler(dt); kept as (Q, u) in pos, vel.  partial[c] = (sum m u (3),
    # sum m Q (3), sum m^2 u (3)) after the Kepler step, for the second jump and the centre
    n = pos.shape[0]
    n_chunks = partial.shape[0]
    per_chunk = (n + n_chunks - 1) // n_chunks
    half = 0.5 * dt
    work = np.empty((n_chunks, _WORK_ROWS, BLOCK))
    for c in prange(n_chunks):
        block = work[c]
        end = min(n, (c + 1) * per_chunk)
        skip = 0
        s0 = s1 = s2 = s3 = s4 = s5 = s6 = s7 = s8 = 0.0  # the chunk's sums, in the rows' order
        for first in range(c * per_chunk, end, BLOCK):
            count = min(BLOCK, end - first)
            _load_heliocentric(block, pos, vel, mass, centre, v_cm, jump, half, m_c, G, reduced, first, count)
            short, skip = try_short_paths(block, dt, count, skip)
            solve_the_rest(block, dt, short, count)
            _after_kepler_step(block, count)
            for k in range(count):
                i = first + k
                m = block[_MASS, k]
                qx = block[_DX, k]
                qy = block[_DX + 1, k]
                qz = block[_DX + 2, k]
                ux = block[_DVX, k]
                uy = block[_DVX + 1, k]
                uz = block[_DVX + 2, k]
                pos[i, 0] = qx
                pos[i, 1] = qy
                pos[i, 2] = qz
                vel[i, 0] = ux
                vel[i, 1] = uy
                vel[i, 2] = uz
                s0 += m * ux
                s1 += m * uy
                s2 += m * uz
                s3 += m * qx
                s4 += m * qy
                s5 += m * qz
                s6 += m * m * ux
                s7 += m * m * uy
                s8 += m * m * uz
        partial[c, 0] += s0
        partial[c, 1] += s1
        partial[c, 2] += s2
        partial[c, 3] += s3
        partial[c, 4] += s4
        partial[c, 5] += s5
        partial[c, 6] += s6
        partial[c, 7] += s7
        partial[c, 8] += s8


@njit(parallel=True, cache=True)
def _to_inertial(pos, vel, mass, centre, v_cm, jump, m_c, dt, reduced):
    # the second jump(dt/2), then (Q, u) -> inertial about the new centre
    half = 0.5 * dt
    inv_m_c = 1.0 / m_c
    for i in prange(pos.shape[0]):
        own = mass[i] * inv_m_c if reduced else 0.0
        for k in range(3):
            pos[i, k] += half * (jump[k] - own * vel[i, k]) + centre[k]
            vel[i, k] += v_cm[k]


def drift_about_centre(pos, vel, mass, sink_pos, sink_vel, sink_mass, sink_moving, centre, G, dt, reduced=True):
    """The Kepler drift of every particle and moving sink about the sink ``centre``, and the sinks' own motion.

    Parameters
    ----------
    pos, vel : ndarray (N, 3)
        Particles' positions and velocities [code length, code velocity], updated in place.
    mass : ndarray (N,)
        Particles' masses [code mass].
    sink_pos, sink_vel : ndarray (S, 3)
        Sinks' positions and velocities, updated in place (the fixed ones keep theirs).
    sink_mass : ndarray (S,)
        Sinks' masses [code mass].
    sink_moving : ndarray (S,) bool
        Which sinks move.
    centre : int
        The sink every other body orbits.
    G : float
        Gravitational constant in code units.
    dt : float
        Step [code time].
    reduced : bool
        Reduced-mass (two-body exact) form of the democratic heliocentric drift; False: the plain form.

    Notes
    -----
    Fixed sinks other than the centre do not move.  With a fixed centre every
    other body orbits it with ``mu = G M_c`` and nothing else moves.
    """
    m_c = float(sink_mass[centre])
    bodies = np.flatnonzero(sink_moving & (np.arange(sink_mass.size) != centre))
    body_pos, body_vel, body_mass = sink_pos[bodies], sink_vel[bodies], sink_mass[bodies]
    if not sink_moving[centre]:
        anchor = sink_pos[centre].copy()
        drift_about_fixed(pos, vel, anchor, G * m_c, dt)
        drift_about_fixed(body_pos, body_vel, anchor, G * m_c, dt)
        sink_pos[bodies], sink_vel[bodies] = body_pos, body_vel
        return
    sums = np.zeros((_chunks(pos.shape[0]), 7))
    _mass_sums(pos, vel, mass, sums)
    body_sums = np.zeros((1, 7))
    if bodies.size:  # no parallel region for an empty set (a disk has no other moving sink)
        _mass_sums(body_pos, body_vel, body_mass, body_sums)
    sums = sums.sum(axis=0) + body_sums[0]
    m_total = m_c + sums[0]
    x_cm = (m_c * sink_pos[centre] + sums[1:4]) / m_total
    v_cm = (m_c * sink_vel[centre] + sums[4:7]) / m_total
    jump = v_cm - sink_vel[centre]  # S / M_c
    after = np.zeros((_chunks(pos.shape[0]), 9))
    x_c = sink_pos[centre].copy()
    _kepler_heliocentric(pos, vel, mass, x_c, v_cm, jump, m_c, G, dt, reduced, after)
    body_after = np.zeros((1, 9))
    if bodies.size:
        _kepler_heliocentric(body_pos, body_vel, body_mass, x_c, v_cm, jump, m_c, G, dt, reduced, body_after)
    after = after.sum(axis=0) + body_after[0]
    jump = after[0:3] / m_c
    # sum m Q after the second jump, from the sums after the Kepler step
    moved = 0.5 * dt * (jump * (m_total - m_c) - (after[6:9] / m_c if reduced else 0.0))
    x_c = x_cm + v_cm * dt - (after[3:6] + moved) / m_total
    _to_inertial(pos, vel, mass, x_c, v_cm, jump, m_c, dt, reduced)
    if bodies.size:
        _to_inertial(body_pos, body_vel, body_mass, x_c, v_cm, jump, m_c, dt, reduced)
        sink_pos[bodies], sink_vel[bodies] = body_pos, body_vel
    sink_pos[centre] = x_c
    sink_vel[centre] = v_cm - jump


@njit(parallel=True, cache=True)
def softening_difference(rows, pos, acc, centre, m_c, h_c, mode, G, pull):
    """Add the softened pull of the centre less its point-mass pull to ``acc`` of ``rows``; store it in ``pull``.

    What a softened centre adds to the Kepler drift (zero beyond a kernel's
    support).  ``rows`` (int64) the particles; ``pos`` (N, 3) [code length];
    ``acc`` (N, 3) [code acceleration], added to; ``centre`` (3,) [code
    length], ``m_c`` [code mass] and ``h_c`` [code length] the centre's
    position, mass and softening length in ``mode`` (a kernel id or PLUMMER of
    :mod:`diskjet.core.softening`); ``G`` in code units; ``pull`` (N, 3) [code
    acceleration] receives the same difference, for the centre's reaction.
    """
    for a in prange(rows.size):
        i = rows[a]
        dx = pos[i, 0] - centre[0]
        dy = pos[i, 1] - centre[1]
        dz = pos[i, 2] - centre[2]
        r2 = dx * dx + dy * dy + dz * dz
        f = 0.0
        if r2 > 0.0:
            r = math.sqrt(r2)
            g, _ = softened(mode, r, h_c)
            newton, _ = softened(NEWTON, r, 1.0)
            f = G * m_c * (g - newton)
        pull[i, 0] = -f * dx
        pull[i, 1] = -f * dy
        pull[i, 2] = -f * dz
        acc[i, 0] -= f * dx
        acc[i, 1] -= f * dy
        acc[i, 2] -= f * dz


@njit(cache=True)
def remove_centre_pairs(sink_pos, sink_mass, sink_moving, centre, G, sink_acc):
    """Take the point-mass pull between the centre and each moving sink out of ``sink_acc`` (the drift's part).

    ``sink_pos`` (S, 3) [code length], ``sink_mass`` (S,) [code mass],
    ``sink_moving`` (S,) bool, ``centre`` the index of the centre, ``G`` in
    code units; ``sink_acc`` (S, 3) [code acceleration] is changed in place.
    """
    c = centre
    for b in range(sink_mass.size):
        if b == c or not sink_moving[b]:
            continue
        dx = sink_pos[b, 0] - sink_pos[c, 0]
        dy = sink_pos[b, 1] - sink_pos[c, 1]
        dz = sink_pos[b, 2] - sink_pos[c, 2]
        r2 = dx * dx + dy * dy + dz * dz
        if r2 == 0.0:
            continue
        g = 1.0 / (r2 * math.sqrt(r2))
        sink_acc[b, 0] += G * sink_mass[c] * g * dx
        sink_acc[b, 1] += G * sink_mass[c] * g * dy
        sink_acc[b, 2] += G * sink_mass[c] * g * dz
        if sink_moving[c]:
            sink_acc[c, 0] -= G * sink_mass[b] * g * dx
            sink_acc[c, 1] -= G * sink_mass[b] * g * dy
            sink_acc[c, 2] -= G * sink_mass[b] * g * dz
