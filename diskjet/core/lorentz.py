"""Lorentz push: background magnetic fields and the rotation of charged particles' velocities (code units).

The magnetic acceleration ``a_mag = (q/m) v x B = v x omega_c`` (with
``omega_c = (q/m) B``, a code frequency) does no work, so it is applied as a
rotation of the velocity about the local field rather than as a force.  Each
half kick of the leapfrog is Strang split::

    v += a dt_half / 2;   v = R(omega_c, dt_half) v;   v += a dt_half / 2

where ``a`` is every other acceleration (gravity, pressure ...).  The split is
symmetric, so the whole kick-drift-kick step stays second order and
time-reversible, and in a pure magnetic field the speed is kept to round-off
for any step and any number of steps (see :func:`rotate`).

Two rotation angles are offered for ``R``: the exact one, ``|omega_c| dt_half``
(the gyration phase is exact in a uniform field; the drift under a constant
force is low by ``(|omega_c| dt)^2 / 48``; beyond 0.5 rad per half kick the
angle saturates, see :func:`rotate`), and the Boris one,
``2 atan(|omega_c| dt_half / 2)`` (the phase lags, but the drift of a particle
under a constant force across a uniform field is exact for any step).

Fields are described by a list of preset components (``kinds``, one row of
``params`` each, all in code units) evaluated inside the compiled loops; a
field of the user's own (a Numba function of position) is added through
:func:`custom_kernels`, which compiles the same loops around it.  The field
is evaluated by :func:`gyration_vectors` into ``omega = (q/m) B`` per
particle; :func:`rotation_half_kick` reads it, so one evaluation per step
serves both half kicks at the same positions and the gyration step.

A field is written in its own frame: centred on the origin, its axis along
z.  The push evaluates it at ``x - centre`` (``centre`` a float64 array (3,),
the origin or the position of the star the field is anchored in at the
evaluation), and a field carried by a star that moves at ``v_*`` has the
electric field ``E = -v_* x B`` in the lab besides that of its rotation
(:func:`drift_gyration_vectors`, :func:`frame_drift`).  The axis keeps its
direction (z) whatever the centre does.
"""
import math
import textwrap
from typing import NamedTuple

import numpy as np
from numba import njit, prange

from .compensated import norm2

#: preset component ids (their rows of ``params``: :data:`PRESETS`)
UNIFORM = 0
TOROIDAL = 1
VERTICAL = 2
DIPOLE = 3
SPLIT_MONOPOLE = 4
HOURGLASS = 5

#: rotation of a field component (rows of ``rotation``: mode, value, inner radius; see :func:`field_and_drift`)
ROTATION_NONE = 0
ROTATION_RIGID = 1
ROTATION_KEPLER = 2
N_ROTATION = 3

#: vertical profiles of the toroidal component
PROFILE_TANH = 0
PROFILE_SIGN = 1
PROFILE_CONSTANT = 2

#: rotation angles
EXACT = 0
BORIS = 1

#: largest rotation angle per half kick that the exact scheme takes as it is [rad]; beyond it the
#: angle saturates like Boris' (continuously), so an unresolved gyration still drifts the right way
EXACT_LIMIT = 0.5
_LIMIT_SCALE = math.tan(0.5 * EXACT_LIMIT) / EXACT_LIMIT

#: number of parameters in one component row
N_PARAMS = 8


class Preset(NamedTuple):
    """The parameter row of one preset component: what :func:`preset_field` reads, slot by slot."""

    #: the component id's name
    name: str
    #: names of the row's slots, in order (the rest of the row is unused)
    slots: tuple
    #: the component in terms of its slots, for the documentation
    meaning: str


#: the parameter row of each preset component id [code magnetic field, code length]; :func:`preset_row`
#: builds rows from it, and the documentation of :func:`preset_field` is written from it
PRESETS = {
    UNIFORM: Preset("UNIFORM", ("Bx", "By", "Bz"), "the field vector."),
    TOROIDAL: Preset("TOROIDAL", ("B0", "R0", "p", "z0", "profile", "R_in"),
                     "``B_phi = B0 (R/R0)^-p f(z)``; ``f = tanh(z/z0)``, ``sign(z)`` or 1 (``profile`` = "
                     "PROFILE_TANH, PROFILE_SIGN or PROFILE_CONSTANT); for ``R < R_in`` (``R_in > 0``) the "
                     "amplitude falls linearly to 0 on the axis."),
    VERTICAL: Preset("VERTICAL", ("B0", "R0", "p", "R_in"),
                     "``B_z = B0 (R/R0)^-p``, constant inside ``R_in``."),
    DIPOLE: Preset("DIPOLE", ("mu", "r_in"),
                   "``B = mu (3 z r / r^5 - z_hat / r^3)`` (``mu = B_pole R0^3 / 2``), uniform "
                   "``2 mu / r_in^3 z_hat`` inside ``r_in``."),
    SPLIT_MONOPOLE: Preset("SPLIT_MONOPOLE", ("B0", "R0", "r_in", "z0"),
                           "``B = B0 (R0/r)^2 g(z) r_hat``, ``g = sign(z)`` (``z0 = 0``) or ``tanh(z/z0)``; "
                           "inside ``r_in`` the amplitude falls linearly to 0."),
    HOURGLASS: Preset("HOURGLASS", ("B0", "z0", "k", "smooth"),
                      "the poloidal field of the flux function ``psi = B0 R^2 / (2 g(z)^2)``, "
                      "``g = 1 + k tanh(|z|/z0)`` (``smooth = 0``) or ``1 + k tanh(z/z0)^2`` (``smooth = 1``), "
                      "i.e. ``B_z = B0 / g^2`` and ``B_R = B0 R g' / g^3``; its field lines are ``R = R_f g(z)`` "
                      "(see :func:`footpoint_radius`)."),
}
assert all(len(preset.slots) <= N_PARAMS for preset in PRESETS.values())


def preset_row(kind, **slots):
    """The parameter row of one preset component, given slot by slot (code units).

    Parameters
    ----------
    kind : int
        Component id (UNIFORM, TOROIDAL, ...).
    **slots : float
        Every slot of ``PRESETS[kind].slots``, by name [code magnetic field, code length].

    Returns
    -------
    float64 array (N_PARAMS,)
        The row :func:`preset_field` reads (zeros after the last slot).

    Raises
    ------
    ValueError
        If a slot is missing or not one of the component's.

    Examples
    --------
    >>> preset_row(VERTICAL, B0=2.0, R0=1.0, p=0.0, R_in=0.0)[:4]
    array([2., 1., 0., 0.])
    """
    preset = PRESETS[kind]
    if set(slots) != set(preset.slots):
        raise ValueError(f"preset_row({preset.name}) takes the slots {', '.join(preset.slots)}; got "
                         f"{', '.join(slots) or 'none'}")
    row = np.zeros(N_PARAMS)
    for k, name in enumerate(preset.slots):
        row[k] = slots[name]
    return row


def _with_preset_rows(function):
    # the docstring's list of parameter rows, written from PRESETS (the only place they are declared);
    # lines break between words, never inside a ``literal``
    indent = " " * 8
    items = []
    for preset in PRESETS.values():
        text = f"- {preset.name}: ``{', '.join(preset.slots)}``: {preset.meaning}"
        parts = text.split("``")
        protected = "``".join(part.replace(" ", "\0") if k % 2 else part for k, part in enumerate(parts))
        items.append(textwrap.fill(protected, width=110, initial_indent=indent, subsequent_indent=indent + "  ",
                                   break_on_hyphens=False).replace("\0", " "))
    function.__doc__ = function.__doc__.replace(indent + "{preset rows}", "\n".join(items))
    return function


@njit(cache=True)
def _sign(x):
    if x > 0.0:
        return 1.0
    if x < 0.0:
        return -1.0
    return 0.0


@njit(cache=True)
def _inverse_power(x, p):
    # x^-p, without the general power function for the common indices
    if p == 1.0:
        return 1.0 / x
    if p == 0.0:
        return 1.0
    if p == 2.0:
        return 1.0 / (x * x)
    if p == 1.5:
        return 1.0 / (x * math.sqrt(x))
    if p == 0.5:
        return 1.0 / math.sqrt(x)
    return x ** (-p)


@njit(cache=True)
@_with_preset_rows
def preset_field(x, y, z, kinds, params):
    """Sum of the preset field components at one point (code units).

    Parameters
    ----------
    x, y, z : float
        Position [code length].
    kinds : int64 array (n_components,)
        Component ids (UNIFORM, TOROIDAL, VERTICAL, DIPOLE, SPLIT_MONOPOLE, HOURGLASS).
    params : float64 array (n_components, N_PARAMS)
        One row per component (:data:`PRESETS`), [code magnetic field] and [code length]:

        {preset rows}

    Returns
    -------
    (float, float, float)
        ``Bx, By, Bz`` [code magnetic field]; 0 on a singular point (the axis of
        a toroidal field, the centre of a dipole or monopole) when no inner
        radius is set.
    """
    bx = 0.0
    by = 0.0
    bz = 0.0
    for c in range(kinds.size):
        k = kinds[c]
        if k == UNIFORM:
            bx += params[c, 0]
            by += params[c, 1]
            bz += params[c, 2]
        elif k == TOROIDAL:
            b0, r0, p, z0, profile, r_in = (params[c, 0], params[c, 1], params[c, 2], params[c, 3],
                                            params[c, 4], params[c, 5])
            R = math.sqrt(x * x + y * y)
            if R == 0.0:
                continue
            if R >= r_in:
                amp = b0 * _inverse_power(R / r0, p)
            else:
                amp = b0 * _inverse_power(r_in / r0, p) * (R / r_in)
            if profile == PROFILE_TANH:
                amp *= math.tanh(z / z0)
            elif profile == PROFILE_SIGN:
                amp *= _sign(z)
            # B_phi phi_hat with phi_hat = (-y, x, 0) / R
            amp /= R
            bx -= amp * y
            by += amp * x
        elif k == VERTICAL:
            b0, r0, p, r_in = params[c, 0], params[c, 1], params[c, 2], params[c, 3]
            if p == 0.0:
                bz += b0
            else:
                bz += b0 * _inverse_power(max(math.sqrt(x * x + y * y), r_in) / r0, p)
        elif k == DIPOLE:
            mu, r_in = params[c, 0], params[c, 1]
            r2 = x * x + y * y + z * z
            if r2 < r_in * r_in:
                bz += 2.0 * mu / (r_in * r_in * r_in)
            elif r2 > 0.0:
                inv3 = 1.0 / (r2 * math.sqrt(r2))
                radial = 3.0 * mu * z * inv3 / r2
                bx += radial * x
                by += radial * y
                bz += radial * z - mu * inv3
        elif k == SPLIT_MONOPOLE:
            b0, r0, r_in, z0 = params[c, 0], params[c, 1], params[c, 2], params[c, 3]
            r2 = x * x + y * y + z * z
            if r2 == 0.0:
                continue
            r = math.sqrt(r2)
            if r >= r_in:
                amp = b0 * r0 * r0 / r2
            else:
                amp = b0 * (r0 / r_in) ** 2 * (r / r_in)
            if z0 > 0.0:
                amp *= math.tanh(z / z0)
            else:
                amp *= _sign(z)
            amp /= r
            bx += amp * x
            by += amp * y
            bz += amp * z
        elif k == HOURGLASS:
            b0, z0, flare, smooth = params[c, 0], params[c, 1], params[c, 2], params[c, 3]
            t = math.tanh(abs(z) / z0)
            if smooth == 0.0:
                g = 1.0 + flare * t
                slope = flare * (1.0 - t * t) / z0              # g'(|z|)
            else:
                g = 1.0 + flare * t * t
                slope = 2.0 * flare * t * (1.0 - t * t) / z0
            inv_g2 = 1.0 / (g * g)
            # B_R / R = B0 g'(z) / g^3
            radial = b0 * _sign(z) * slope * inv_g2 / g
            bx += radial * x
            by += radial * y
            bz += b0 * inv_g2
    return bx, by, bz


@njit(cache=True)
def footpoint_radius(x, y, z, kind, row):
    """Cylindrical radius where the field line of one component through ``(x, y, z)`` crosses the midplane.

    Defined for HOURGLASS components (``R / g(z)``, the only ones that
    rotate with Keplerian footpoints); -1 for the others.
    """
    if kind == HOURGLASS:
        t = math.tanh(abs(z) / row[1])
        return math.sqrt(x * x + y * y) / (1.0 + row[2] * (t * t if row[3] != 0.0 else t))
    return -1.0


@njit(cache=True)
def field_and_drift(x, y, z, kinds, params, rotation):
    """The field and the drift velocity of its rotating field lines at one point (code units).

    A component that rotates about the z axis at ``Omega_F`` carries the
    electric field of ideal MHD, ``E_c = -(Omega_F z_hat x r) x B_c``; for an
    axisymmetric poloidal component it is static, ``E_c = -Omega_F grad psi``.
    The push then sees ``(q/m)(E + v x B) = (v - u) x omega_c`` with the
    drift ``u = E x B / |B|^2`` (``E`` is perpendicular to ``B``), the same
    for every charge: in the frame moving with ``u`` the force does no work.

    Parameters
    ----------
    kinds, params : arrays
        Preset components (see :func:`preset_field`).
    rotation : float64 array (n_components, N_ROTATION)
        Per component ``mode, value, r_in``: ROTATION_NONE; ROTATION_RIGID
        with ``value = Omega_F`` [code frequency]; ROTATION_KEPLER with
        ``value = G M`` [code length^3 / time^2], the Keplerian rotation
        ``sqrt(G M / R_f^3)`` of the footpoint ``R_f`` of the field line
        (:func:`footpoint_radius`), with ``R_f`` held at ``r_in`` or more.

    Returns
    -------
    (float, float, float, float, float, float)
        ``Bx, By, Bz`` [code magnetic field] and ``ux, uy, uz`` [code velocity].
    """
    bx = by = bz = 0.0
    ex = ey = ez = 0.0
    for c in range(kinds.size):
        # component by component, summed in the order preset_field sums them
        cx, cy, cz = preset_field(x, y, z, kinds[c:c + 1], params[c:c + 1])
        bx += cx
        by += cy
        bz += cz
        mode = rotation[c, 0]
        if mode == ROTATION_NONE:
            continue
        if mode == ROTATION_RIGID:
            spin = rotation[c, 1]
        else:
            foot = max(footpoint_radius(x, y, z, kinds[c], params[c]), rotation[c, 2])
            spin = math.sqrt(rotation[c, 1] / (foot * foot * foot))
        # u_c = spin (-y, x, 0); E_c = -u_c x B_c
        ux = -spin * y
        uy = spin * x
        ex -= uy * cz
        ey += ux * cz
        ez -= ux * cy - uy * cx
    b2 = bx * bx + by * by + bz * bz
    if b2 == 0.0:
        return bx, by, bz, 0.0, 0.0, 0.0
    # u = E x B / B^2
    return (bx, by, bz, (ey * bz - ez * by) / b2, (ez * bx - ex * bz) / b2, (ex * by - ey * bx) / b2)


@njit(cache=True)
def _no_custom(x, y, z, kinds, params, scales):
    return preset_field(x, y, z, kinds, params)


@njit(cache=True)
def rotate(vx, vy, vz, wx, wy, wz, dt, scheme, residual):
    """Velocity after ``dt`` of ``dv/dt = v x w`` (``w = omega_c``, a code frequency).

    ``v`` turns about ``w_hat`` by the angle ``-|w| dt`` (exact) or
    ``-2 atan(|w| dt / 2)`` (Boris), by Rodrigues' formula on the component
    perpendicular to ``w``; the parallel component is kept (bit for bit when
    ``w`` lies along a coordinate axis).

    The exact angle is used up to ``EXACT_LIMIT`` (0.5 rad per call, a gyration
    resolved by 6 steps or more); beyond it the angle saturates continuously
    towards pi like Boris', ``2 atan(k |w| dt)``.  Without this, a gyration that
    the step does not resolve could turn by about pi per half kick, where the
    drift of the split kick-rotate-kick under a steady force vanishes and then
    reverses, and particles would leave their field lines; with it the drift
    stays within 2% of the guiding-centre value for any step.

    The rounding of a rotation changes ``|v|^2`` by about one unit in the last
    place, and in a steady gyration these errors are correlated from step to
    step, so they would add up linearly.  Instead the perpendicular component
    is rescaled so that the exact ``|v'|^2`` equals ``|v|^2 + residual``, and
    what the final rounding leaves over is returned as the new residual, to be
    made up at the next rotation: the speed error stays at round-off level
    however many steps are taken.

    Returns
    -------
    (vx, vy, vz, residual)
        Rotated velocity and the round-off deficit of ``|v|^2`` still to make up.
    """
    w = math.sqrt(wx * wx + wy * wy + wz * wz)
    if w == 0.0:
        return vx, vy, vz, residual
    nx = wx / w
    ny = wy / w
    nz = wz / w
    # dividing by |n|^2 (1 to rounding) keeps the parallel component from drifting
    par = (vx * nx + vy * ny + vz * nz) / (nx * nx + ny * ny + nz * nz)
    px = vx - par * nx
    py = vy - par * ny
    pz = vz - par * nz
    p2 = px * px + py * py + pz * pz
    if p2 == 0.0:
        return vx, vy, vz, residual
    angle = w * dt
    if scheme == BORIS:
        angle = 2.0 * math.atan(0.5 * angle)
    elif angle > EXACT_LIMIT:
        angle = 2.0 * math.atan(_LIMIT_SCALE * angle)
    c = math.cos(angle)
    s = -math.sin(angle)  # v x w turns v the negative way about w_hat
    qx = c * px + s * (ny * pz - nz * py)
    qy = c * py + s * (nz * px - nx * pz)
    qz = c * pz + s * (nx * py - ny * px)
    target_hi, target_lo = norm2(vx, vy, vz)
    target_lo += residual
    ox = par * nx + qx
    oy = par * ny + qy
    oz = par * nz + qz
    hi, lo = norm2(ox, oy, oz)
    d = 0.5 * ((target_hi - hi) + (target_lo - lo)) / p2
    # a residual too large for this perpendicular part (v nearly along B) waits for a later step
    if abs(d) < 1e-8:
        qx += qx * d
        qy += qy * d
        qz += qz * d
        ox = par * nx + qx
        oy = par * ny + qy
        oz = par * nz + qz
        hi, lo = norm2(ox, oy, oz)
    return ox, oy, oz, (target_hi - hi) + (target_lo - lo)


@njit(parallel=True, cache=True)
def rotation_half_kick(active, vel, acc, qm, omega, residual, drift, dt_half, scheme):
    """Half kick of the active particles with the magnetic rotation in its middle.

    Charged particles (``qm != 0``) get ``v += a dt_half/2; rotate about
    omega_c by dt_half; v += a dt_half/2``; neutral ones get the plain kick
    ``v += a dt_half`` (bit for bit the Simulation's own kick).

    In a rotating field, or one carried by a moving star (``drift`` of shape
    (N, 3)), the push is ``(q/m)(E + v x B) = (v - u) x omega_c`` with ``u``
    fixed during the kick (the position is), so ``v - u`` is rotated instead:
    the speed in the frame of the field lines is kept, and the field does the
    work ``(q/m) E . v``.
    The round-off bookkeeping of :func:`rotate` is then not used, since ``u``
    changes from step to step.

    Parameters
    ----------
    active : int64 array
        Indices of the particles to kick.
    vel, acc : float64 arrays (N, 3)
        Velocities (updated) [code velocity] and non-magnetic accelerations
        [code acceleration].
    qm : float64 array (N,)
        Charge-to-mass ratios [code charge-to-mass].
    omega : float64 array (N, 3)
        ``omega_c = (q/m) B`` at the particles' positions [code frequency]
        (from :func:`gyration_vectors`; read only where ``qm != 0``).
    residual : float64 array (N,)
        Round-off deficit of ``|v|^2`` left by each particle's last rotation
        [code velocity^2] (see :func:`rotate`); updated (static fields only).
    drift : float64 array (N, 3) or (0, 3)
        Velocity of the field lines' frame [code velocity]: the drift
        ``u = E x B / |B|^2`` of rotating lines plus the velocity of the star
        that carries them (from :func:`drift_gyration_vectors`; a static field
        on a moving star: :func:`frame_drift`), or empty for a static field at
        rest.
    dt_half : float64 array (1,) or (active.size,)
        Half step [code time]: one for every particle, or one per particle
        of ``active`` (block steps kick particles of several step lengths at once).
    scheme : int
        EXACT or BORIS rotation angle.
    """
    each = dt_half.size == active.size
    rotating = drift.shape[0] > 0
    for a in prange(active.size):
        i = active[a]
        dt_half_i = dt_half[a] if each else dt_half[0]
        h = 0.5 * dt_half_i
        if qm[i] == 0.0:
            for k in range(3):
                vel[i, k] += acc[i, k] * dt_half_i
            continue
        vx = vel[i, 0] + acc[i, 0] * h
        vy = vel[i, 1] + acc[i, 1] * h
        vz = vel[i, 2] + acc[i, 2] * h
        if rotating:
            ux, uy, uz = drift[i, 0], drift[i, 1], drift[i, 2]
            vx, vy, vz, _ = rotate(vx - ux, vy - uy, vz - uz, omega[i, 0], omega[i, 1], omega[i, 2], dt_half_i,
                                   scheme, 0.0)
            vx += ux
            vy += uy
            vz += uz
        else:
            vx, vy, vz, residual[i] = rotate(vx, vy, vz, omega[i, 0], omega[i, 1], omega[i, 2], dt_half_i, scheme,
                                             residual[i])
        vel[i, 0] = vx + acc[i, 0] * h
        vel[i, 1] = vy + acc[i, 1] * h
        vel[i, 2] = vz + acc[i, 2] * h


@njit(inline="always", cache=True)
def _store_gyration(omega, i, q, bx, by, bz):
    # omega[i] = (q/m) B; returns |omega[i]|
    omega[i, 0] = q * bx
    omega[i, 1] = q * by
    omega[i, 2] = q * bz
    return abs(q) * math.sqrt(bx * bx + by * by + bz * bz)


@njit(parallel=True, cache=True)
def gyration_vectors(active, pos, qm, kinds, params, centre, omega):
    """``omega[i] = (q/m)_i B(x_i - centre)`` for the active charged particles [code frequency].

    Parameters
    ----------
    active : int64 array
    pos : float64 array (N, 3)
        Positions [code length].
    qm : float64 array (N,)
        Charge-to-mass ratios [code charge-to-mass]; neutral rows of ``omega`` are left as they are.
    kinds, params : arrays
        Preset field components (see :func:`preset_field`).
    centre : float64 array (3,)
        Centre of the field [code length] (zeros: the origin, where ``x - centre`` is ``x`` to the bit).
    omega : float64 array (N, 3)
        Output.

    Returns
    -------
    float
        The largest ``|omega_c|`` [code frequency] (0 if none is charged).
    """
    largest = 0.0
    for a in prange(active.size):
        i = active[a]
        q = qm[i]
        if q == 0.0:
            continue
        bx, by, bz = preset_field(pos[i, 0] - centre[0], pos[i, 1] - centre[1], pos[i, 2] - centre[2], kinds,
                                  params)
        largest = max(largest, _store_gyration(omega, i, q, bx, by, bz))
    return largest


@njit(parallel=True, cache=True)
def drift_gyration_vectors(active, pos, qm, kinds, params, rotation, centre, centre_velocity, omega, drift):
    """:func:`gyration_vectors` of a rotating field, with the velocity of its field lines' frame in ``drift``.

    ``drift[i]`` (N, 3) [code velocity] is set for the active charged
    particles: the drift ``u = E x B / |B|^2`` of the rotation about the
    centre (:func:`field_and_drift` at ``x - centre``), plus
    ``centre_velocity`` [code velocity], the velocity of the star that
    carries the field.  Its lines then move at ``v_* + Omega_F z_hat x (x -
    centre)``, with the lab-frame electric field ``E = -(v_* + Omega_F z_hat
    x (x - centre)) x B``; ``u + v_*`` differs from that field's ``E x B /
    |B|^2`` by the part of ``v_*`` along ``B``, which the rotation about ``B``
    of :func:`rotation_half_kick` leaves as it is, and without which the push
    of a system moving as a whole is that of the system at rest to round-off.
    With ``centre_velocity`` zero, ``drift`` is ``u`` to the bit.  Returns the
    largest ``|omega_c|``.
    """
    moving = centre_velocity[0] != 0.0 or centre_velocity[1] != 0.0 or centre_velocity[2] != 0.0
    largest = 0.0
    for a in prange(active.size):
        i = active[a]
        q = qm[i]
        if q == 0.0:
            continue
        bx, by, bz, ux, uy, uz = field_and_drift(pos[i, 0] - centre[0], pos[i, 1] - centre[1],
                                                 pos[i, 2] - centre[2], kinds, params, rotation)
        if moving:
            ux += centre_velocity[0]
            uy += centre_velocity[1]
            uz += centre_velocity[2]
        drift[i, 0] = ux
        drift[i, 1] = uy
        drift[i, 2] = uz
        largest = max(largest, _store_gyration(omega, i, q, bx, by, bz))
    return largest


@njit(parallel=True, cache=True)
def frame_drift(active, qm, centre_velocity, drift):
    """``drift[i] = centre_velocity`` for the active charged particles: a static field carried by a moving star.

    The field is static in the star's frame, so in the lab it carries
    ``E = -v_* x B`` and the push rotates ``v - v_*`` about ``B`` (see
    :func:`drift_gyration_vectors` on the part of ``v_*`` along ``B``).

    Parameters
    ----------
    active : int64 array
    qm : float64 array (N,)
        Charge-to-mass ratios; neutral rows are left as they are.
    centre_velocity : float64 array (3,)
        ``v_*`` [code velocity].
    drift : float64 array (N, 3)
        Output [code velocity].
    """
    for a in prange(active.size):
        i = active[a]
        if qm[i] == 0.0:
            continue
        drift[i, 0] = centre_velocity[0]
        drift[i, 1] = centre_velocity[1]
        drift[i, 2] = centre_velocity[2]


@njit(parallel=True, cache=True)
def drift_values(pos, kinds, params, rotation, out):
    """``out[i]`` = drift velocity ``E x B / |B|^2`` of the field lines at ``pos[i]`` [code velocity]."""
    for i in prange(pos.shape[0]):
        _, _, _, ux, uy, uz = field_and_drift(pos[i, 0], pos[i, 1], pos[i, 2], kinds, params, rotation)
        out[i, 0] = ux
        out[i, 1] = uy
        out[i, 2] = uz


@njit(parallel=True, cache=True)
def field_values(pos, kinds, params, out):
    """``out[i] = B(pos[i])`` [code magnetic field] for the preset components."""
    for i in prange(pos.shape[0]):
        bx, by, bz = preset_field(pos[i, 0], pos[i, 1], pos[i, 2], kinds, params)
        out[i, 0] = bx
        out[i, 1] = by
        out[i, 2] = bz


@njit(cache=True)
def any_charged(qm):
    """Whether any charge-to-mass ratio is non-zero (stops at the first one)."""
    for i in range(qm.size):
        if qm[i] != 0.0:
            return True
    return False


class Kernels:
    """The compiled field loops of one field: ``gyration_vectors`` and ``field_values``.

    ``gyration_vectors(active, pos, qm, kinds, params, scales, centre, omega)``
    evaluates the field at ``x - centre`` (see :func:`gyration_vectors`),
    ``field_values(pos, kinds, params, scales, out)`` at ``pos`` in the field's
    own frame; ``scales`` (n_custom, 2) holds, for each user function, the
    factor from code length to its length unit and the factor from its field
    unit to the code field.
    """

    def __init__(self, gyration_vectors, field_values):
        self.gyration_vectors = gyration_vectors
        self.field_values = field_values


def _preset_gyration_vectors(active, pos, qm, kinds, params, scales, centre, omega):
    return gyration_vectors(active, pos, qm, kinds, params, centre, omega)


def _preset_values(pos, kinds, params, scales, out):
    field_values(pos, kinds, params, out)


#: the cached loops of preset-only fields
PRESET_KERNELS = Kernels(_preset_gyration_vectors, _preset_values)

_CUSTOM_CACHE = {}


def _chain(functions):
    """A compiled ``f(x, y, z, kinds, params, scales)``: presets plus each user function, scaled."""
    total = _no_custom
    for j, function in enumerate(functions):
        total = _add_custom(total, function, j)
    return total


def _add_custom(head, function, j):
    @njit
    def total(x, y, z, kinds, params, scales):
        bx, by, bz = head(x, y, z, kinds, params, scales)
        ls = scales[j, 0]
        fs = scales[j, 1]
        cx, cy, cz = function(x * ls, y * ls, z * ls)
        return bx + fs * cx, by + fs * cy, bz + fs * cz

    return total


def custom_kernels(functions):
    """Compile the field loops around a field that includes user Numba functions.

    Parameters
    ----------
    functions : tuple of numba dispatchers
        Each is ``f(x, y, z) -> (Bx, By, Bz)``; compiled once per tuple of
        functions (kept for the session, not cached on disk).

    Returns
    -------
    Kernels
    """
    key = tuple(id(f) for f in functions)
    found = _CUSTOM_CACHE.get(key)
    if found is not None:
        return found[1]
    field_at = _chain(functions)

    @njit(parallel=True)
    def vectors(active, pos, qm, kinds, params, scales, centre, omega):
        largest = 0.0
        for a in prange(active.size):
            i = active[a]
            q = qm[i]
            if q == 0.0:
                continue
            bx, by, bz = field_at(pos[i, 0] - centre[0], pos[i, 1] - centre[1], pos[i, 2] - centre[2], kinds,
                                  params, scales)
            largest = max(largest, _store_gyration(omega, i, q, bx, by, bz))
        return largest

    @njit(parallel=True)
    def values(pos, kinds, params, scales, out):
        for i in prange(pos.shape[0]):
            bx, by, bz = field_at(pos[i, 0], pos[i, 1], pos[i, 2], kinds, params, scales)
            out[i, 0] = bx
            out[i, 1] = by
            out[i, 2] = bz

    kernels = Kernels(vectors, values)
    _CUSTOM_CACHE[key] = (functions, kernels)  # the functions are kept so their ids stay unique
    return kernels


def field_kernels(customs):
    """The compiled field loops of a field and the scales of its user functions.

    Parameters
    ----------
    customs : list of (function, float, float)
        Each user function with the factor from code length to its length
        unit and the factor from its field unit to the code field (empty:
        presets only).

    Returns
    -------
    kernels : Kernels
        :data:`PRESET_KERNELS`, or the loops of :func:`custom_kernels`.
    scales : float64 array (n_custom, 2)
        The factors, one row per function.
    """
    if not customs:
        return PRESET_KERNELS, np.zeros((0, 2))
    kernels = custom_kernels(tuple(f for f, _, _ in customs))
    scales = np.array([[ls, fs] for _, ls, fs in customs], dtype=np.float64)
    return kernels, scales


@njit(parallel=True, cache=True)
def gyration_timestep(active, qm, omega, factor, out):
    """``out[i] = min(out[i], factor / |omega_c,i|)`` for the active charged particles (block time steps).

    ``omega`` holds ``(q/m) B`` at the particles [code frequency] (from :func:`gyration_vectors`).
    """
    for a in prange(active.size):
        i = active[a]
        if qm[i] == 0.0:
            continue
        w = math.sqrt(omega[i, 0] ** 2 + omega[i, 1] ** 2 + omega[i, 2] ** 2)
        if w > 0.0:
            dt = factor / w
            if dt < out[i]:
                out[i] = dt
