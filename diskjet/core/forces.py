"""Hydrodynamic accelerations and energy rates (conservative grad-h SPH; Price 2012).

For every active particle ``i`` and each neighbour ``j`` with
``|r_ij| < max(R_i, R_j)`` (``R = support * h``):

Pressure (momentum and energy, exactly conservative in pairs)::

    dv_i/dt = - sum_j m_j [ P_i/(Omega_i rho_i^2) F_ij(h_i) + P_j/(Omega_j rho_j^2) F_ij(h_j) ] r_hat_ij
    du_i/dt =   P_i/(Omega_i rho_i^2) sum_j m_j (v_ij . r_hat_ij) F_ij(h_i)

with ``F_ij(h) = dW/dr (r_ij, h)`` (<= 0), ``r_ij = r_i - r_j``, ``v_ij = v_i - v_j``.

Artificial viscosity, signal-velocity form (Monaghan 1997), for approaching pairs
(``w_ij = v_ij . r_hat_ij < 0``)::

    v_sig = c_i + c_j - beta w_ij
    Pi_ij = - 1/2 alpha_ij v_sig w_ij / rho_bar_ij                (> 0)
    dv_i/dt -= sum_j m_j Pi_ij F_bar_ij r_hat_ij
    du_i/dt += 1/2 sum_j m_j Pi_ij w_ij F_bar_ij                 (heating, >= 0)

with ``alpha_ij = (alpha_i + alpha_j)/2``, ``rho_bar`` and ``F_bar`` pair averages.

Artificial conductivity (Price 2008), all pairs, adiabatic runs only::

    du_i/dt += sum_j m_j alpha_u v_sig,u (u_i - u_j) / rho_bar_ij F_bar_ij,  v_sig,u = sqrt(|P_i - P_j| / rho_bar_ij)

Self-gravity softened by h (tree walk, Price & Monaghan 2007), when ``grav_G > 0``:
the pairs visited here are the pairs inside a kernel support, so this pass adds
what softening changes of each (the walk sums every pair as Newtonian)::

    dv_i/dt -= G sum_j m_j [ (g_ij - 1/r^3) + (zeta_i/Omega_i F_ij(h_i) + zeta_j/Omega_j F_ij(h_j)) / (2 r) ] r_ij
    phi_i   += G sum_j m_j (phi_ij + 1/r)

with ``g_ij``, ``phi_ij`` the softened pair of :mod:`diskjet.core.softening`.

The pass also returns the largest signal velocity seen by each particle, for the
Courant time step.  The acceleration is *added* to ``acc``, so other
force passes (gravity, ...) can share the array.  Code units throughout.
"""
import numpy as np
from numba import njit, prange

from .density import LEAF_CANDIDATES, LEAF_CHUNK
from .kernels import shape
from .softening import pair_softening_minus_newton
from .ranges import run_ranges
from .tree import active_box, candidate_buffers, gather_leaf_grown, node_centre

# columns of the per-leaf candidate table of hydro_force_pass (one row of 80 bytes per candidate: a pair
# reads one or two cache lines; the support radii, scanned by every particle, are kept apart)
_INV_H, _INV_H4, _P_TERM, _MASS, _RHO, _SOUND, _ALPHA, _VX, _VY, _VZ = range(10)
CANDIDATE_FIELDS = 10


@njit(inline="always", cache=True)
def _leaf_buffers(cap):
    # per-candidate work arrays of hydro_force_pass: the table, the pairs of one particle, squared distances
    # and reaches, and the candidates' support radii and zeta/Omega
    return (np.empty((cap, CANDIDATE_FIELDS)), np.empty(cap, dtype=np.int64), np.empty(cap), np.empty(cap),
            np.empty(cap), np.empty(cap))


@njit(nogil=True, error_model="numpy", cache=True)
def force_leaves(first, last, leaves, active, pos, vel, mass, h, radius, gas, hydro_constants, tree, out, self_gravity):
    """:func:`hydro_force_pass` for the leaves ``leaves[first:last]`` (one thread's chunk; the arguments are its own).

    Compiled on its own and called by address from the pass's parallel loop
    (:mod:`diskjet.core.ranges`).
    """
    rho, omega, pressure, sound_speed, u, alpha = gas
    kernel, viscosity_on, alpha_constant, beta, conductivity_alpha, energy_on, all_pairs = hydro_constants
    start, count, nxt, lower, upper, rmax, period = tree
    acc, du_dt, vsig_max = out
    grav_G, zeta_omega, grav_pot = self_gravity
    per_particle_alpha = alpha.size == pos.shape[0]
    some = active.size == pos.shape[0]
    gravity = grav_G > 0.0
    grad_h = gravity and zeta_omega.size == pos.shape[0]
    cap = LEAF_CANDIDATES
    cand_idx, cand_dx = candidate_buffers(cap)
    cand, pairs, d2, reach2, cand_radius, cand_zeta = _leaf_buffers(cap)
    box = np.empty((2, 3))
    for li in range(first, last):
        leaf = leaves[li]
        # the candidates of the particles updated (a block step's few in a leaf need far fewer than the leaf)
        reach = active_box(leaf, active, pos, radius, start, count, lower, upper, rmax, box)
        n_cand, cand_idx, cand_dx = gather_leaf_grown(leaf, reach, True, pos, radius, start, count, nxt,
                                                      lower, upper, rmax, period, cand_idx, cand_dx, box)
        if cand_idx.size > cap:
            cap = cand_idx.size
            cand, pairs, d2, reach2, cand_radius, cand_zeta = _leaf_buffers(cap)
        # what every particle of the leaf needs of a candidate, computed once per leaf and stored
        # contiguously: the divisions leave the pair loop and its reads run along memory
        for k in range(n_cand):
            j = cand_idx[k]
            inv_h = 1.0 / h[j]
            rho_j = rho[j]
            cand_radius[k] = radius[j]
            cand[k, _INV_H] = inv_h
            cand[k, _INV_H4] = (inv_h * inv_h) * (inv_h * inv_h)
            cand[k, _P_TERM] = pressure[j] / (omega[j] * rho_j * rho_j)
            cand[k, _MASS] = mass[j]
            cand[k, _RHO] = rho_j
            cand[k, _SOUND] = sound_speed[j]
            cand[k, _ALPHA] = alpha[j] if per_particle_alpha else alpha_constant
            cand[k, _VX] = vel[j, 0]
            cand[k, _VY] = vel[j, 1]
            cand[k, _VZ] = vel[j, 2]
            if grad_h:
                cand_zeta[k] = zeta_omega[j]
        cx, cy, cz = node_centre(lower, upper, leaf)
        for i in range(start[leaf], start[leaf] + count[leaf]):
            if some and not active[i]:
                continue
            radius_i = radius[i]
            inv_h_i = 1.0 / h[i]
            inv_h4_i = (inv_h_i * inv_h_i) * (inv_h_i * inv_h_i)
            xi = pos[i, 0] - cx
            yi = pos[i, 1] - cy
            zi = pos[i, 2] - cz
            vxi = vel[i, 0]
            vyi = vel[i, 1]
            vzi = vel[i, 2]
            rho_i = rho[i]
            p_i = pressure[i]
            u_i = u[i] if energy_on else 0.0  # u is empty without an energy equation
            p_term_i = p_i / (omega[i] * rho_i * rho_i)
            c_i = sound_speed[i]
            alpha_i = alpha[i] if per_particle_alpha else alpha_constant
            # the pairs first, without branches (about one candidate in five is a neighbour, so a
            # test in the force loop would be mispredicted often); r = 0 drops i itself
            for k in range(n_cand):  # vectorised by the compiler
                dx = xi - cand_dx[0, k]
                dy = yi - cand_dx[1, k]
                dz = zi - cand_dx[2, k]
                reach = max(radius_i, cand_radius[k])
                r2 = dx * dx + dy * dy + dz * dz
                d2[k] = r2 if r2 > 0.0 else np.inf
                reach2[k] = reach * reach
            n_pairs = 0
            for k in range(n_cand):
                pairs[n_pairs] = k
                n_pairs += d2[k] < reach2[k]
            ax = 0.0
            ay = 0.0
            az = 0.0
            du = 0.0
            phi_pairs = 0.0
            zo_i = zeta_omega[i] if grad_h else 0.0
            vsig_i = c_i
            for n in range(n_pairs):
                k = pairs[n]
                dx = xi - cand_dx[0, k]
                dy = yi - cand_dx[1, k]
                dz = zi - cand_dx[2, k]
                r = np.sqrt(dx * dx + dy * dy + dz * dz)
                inv_r = 1.0 / r
                ex = dx * inv_r
                ey = dy * inv_r
                ez = dz * inv_r
                f_i = shape(kernel, r * inv_h_i)[1] * inv_h4_i
                f_j = shape(kernel, r * cand[k, _INV_H])[1] * cand[k, _INV_H4]
                m_j = cand[k, _MASS]
                w = (vxi - cand[k, _VX]) * ex + (vyi - cand[k, _VY]) * ey + (vzi - cand[k, _VZ]) * ez
                fp = -m_j * (p_term_i * f_i + cand[k, _P_TERM] * f_j)
                if energy_on:
                    du += p_term_i * m_j * w * f_i
                f_bar = 0.5 * (f_i + f_j)
                rho_bar = 0.5 * (rho_i + cand[k, _RHO])
                vsig = c_i + cand[k, _SOUND] - beta * min(w, 0.0)
                vsig_i = max(vsig_i, vsig)
                if viscosity_on and (w < 0.0 or all_pairs):
                    alpha_ij = 0.5 * (alpha_i + cand[k, _ALPHA])
                    visc = -0.5 * alpha_ij * vsig * w / rho_bar
                    fp -= m_j * visc * f_bar
                    if energy_on:
                        du += 0.5 * m_j * visc * w * f_bar
                if energy_on and conductivity_alpha > 0.0:
                    j = cand_idx[k]
                    vsig_u = np.sqrt(abs(p_i - pressure[j]) / rho_bar)
                    du += m_j * conductivity_alpha * vsig_u * (u_i - u[j]) / rho_bar * f_bar
                if gravity:
                    dg, dp = pair_softening_minus_newton(kernel, r, inv_r, inv_h_i, cand[k, _INV_H])
                    if grad_h:
                        dg += 0.5 * (zo_i * f_i + cand_zeta[k] * f_j) * inv_r
                    fp -= grav_G * m_j * dg * r
                    phi_pairs += m_j * dp
                ax += fp * ex
                ay += fp * ey
                az += fp * ez
            acc[i, 0] += ax
            acc[i, 1] += ay
            acc[i, 2] += az
            if gravity:
                grav_pot[i] = grav_G * phi_pairs
            if energy_on:
                du_dt[i] = du
            vsig_max[i] = vsig_i


def hydro_force_pass(leaves, active, pos, vel, mass, h, radius, gas, hydro_constants, tree, out, self_gravity):
    """Add to the acceleration; overwrite ``du_dt`` (if energy is on) and ``vsig_max`` of the particles in ``leaves``.

    Parameters
    ----------
    leaves : int64 array
        The leaves whose particles are updated.
    active : bool array (N,) or (0,)
        Picks the particles of those leaves to update (block time steps); empty: all of them.
    pos, vel, mass, h : arrays (N, 3), (N, 3), (N,), (N,)
        Positions [length], velocities [length/time], masses [mass], smoothing lengths [length].
    radius : array (N,)
        Each particle's support radius ``support * h`` [length] (the tree's ``rmax`` is built from it).
    gas : tuple
        ``(density, omega, pressure, sound_speed, u, alpha)``, arrays (N,):
        density [mass/length^3], grad-h term Omega, pressure
        [mass/(length time^2)], sound speed [length/time], specific internal
        energy [length^2/time^2] (read with an energy equation only) and
        per-particle viscosity parameters (read when ``alpha.size == N``, a
        viscosity switch; otherwise the constant ``alpha`` of ``hydro`` applies to all).
    hydro_constants : tuple
        ``(kernel, viscosity_on, alpha, beta, conductivity_alpha, energy_on, all_pairs)``:
        kernel id (:mod:`diskjet.core.kernels`), whether artificial viscosity
        acts, its constant alpha and beta, the artificial conductivity's
        alpha_u (0: none), whether an energy equation is evolved, and whether
        the viscosity acts on receding pairs too (a shear viscosity for disks,
        Lodato & Price 2010; it stays dissipative).
    tree : tuple
        :attr:`diskjet.core.tree.Tree.arrays`.
    out : tuple
        ``(acc, du_dt, vsig_max)``: acceleration (N, 3) [length/time^2],
        *added* to; energy rate (N,) [length^2/time^3], overwritten with
        ``energy_on``; largest signal velocity (N,) [length/time], overwritten.
    self_gravity : tuple
        ``(G, zeta_omega, potential)``: with ``G > 0`` (code units) the
        softened part of self-gravity is added too (see the module docstring;
        the hydro kernel softens it); ``zeta_omega`` (size N, or 0 without the
        grad-h term) [length^3/mass] and ``potential`` (size N), whose entries
        of the updated particles are overwritten with the pairs' potential
        [length^2/time^2].
    """
    args = (leaves, active, pos, vel, mass, h, radius, gas, hydro_constants, tree, out, self_gravity)
    run_ranges(_force_chunks, force_leaves, args)


@njit(parallel=True, cache=True)
def _force_chunks(leaf_range, leaves, active, pos, vel, mass, h, radius, gas, hydro_constants, tree, out,
                  self_gravity):
    n_chunks = (leaves.size + LEAF_CHUNK - 1) // LEAF_CHUNK
    for chunk in prange(n_chunks):
        first = np.int64(chunk) * LEAF_CHUNK
        leaf_range(first, min(first + LEAF_CHUNK, leaves.size), leaves, active, pos, vel, mass, h, radius, gas,
                   hydro_constants, tree, out, self_gravity)
