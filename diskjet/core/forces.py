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

The pass also returns the largest signal velocity seen by each particle, for the
Courant time step.  The acceleration is *added* to ``acc``, so other
force passes (gravity, ...) can share the array.  Code units throughout.
"""
import numpy as np
from numba import njit, prange

from .density import LEAF_CHUNK
from .kernels import kernel_dwdr
from .tree import gather_leaf


@njit(parallel=True, cache=True)
def hydro_force_pass(leaves, active, pos, vel, mass, h, radius, rho, omega, pressure, sound_speed, u, alpha,
                     kernel, viscosity_on, alpha_constant, beta, conductivity_alpha, energy_on, all_pairs,
                     start, count, nxt, lower, upper, rmax, period,
                     acc, du_dt, vsig_max):
    """Overwrite ``acc``, ``du_dt`` (if ``energy_on``) and ``vsig_max`` of the particles in ``leaves``.

    ``active`` is a boolean array (N,) that picks the particles of those
    leaves to update (block time steps), or an empty array for all of them.

    With ``all_pairs`` the viscosity acts on receding pairs too (a shear
    viscosity for disks, Lodato & Price 2010); it stays dissipative.
    ``radius`` is each particle's support radius ``support * h`` (the tree's
    ``rmax`` is built from it).  ``alpha`` holds per-particle viscosity parameters when a switch is used
    (``alpha.size == pos.shape[0]``); otherwise ``alpha_constant`` applies to all.
    """
    n_leaves = leaves.size
    n_chunks = (n_leaves + LEAF_CHUNK - 1) // LEAF_CHUNK
    per_particle_alpha = alpha.size == pos.shape[0]
    some = active.size == pos.shape[0]
    for chunk in prange(n_chunks):
        cap = 512
        cand_idx = np.empty(cap, dtype=np.int64)
        cand_dx = np.empty((3, cap))
        for li in range(chunk * LEAF_CHUNK, min((chunk + 1) * LEAF_CHUNK, n_leaves)):
            leaf = leaves[li]
            n_cand = gather_leaf(leaf, rmax[leaf], True, pos, radius, start, count, nxt, lower, upper, rmax, period,
                                 cand_idx, cand_dx)
            if n_cand > cap:
                cap = 2 * n_cand
                cand_idx = np.empty(cap, dtype=np.int64)
                cand_dx = np.empty((3, cap))
                n_cand = gather_leaf(leaf, rmax[leaf], True, pos, radius, start, count, nxt, lower, upper, rmax, period,
                                     cand_idx, cand_dx)
            cx = 0.5 * (lower[leaf, 0] + upper[leaf, 0])
            cy = 0.5 * (lower[leaf, 1] + upper[leaf, 1])
            cz = 0.5 * (lower[leaf, 2] + upper[leaf, 2])
            for i in range(start[leaf], start[leaf] + count[leaf]):
                if some and not active[i]:
                    continue
                h_i = h[i]
                radius_i = radius[i]
                xi = pos[i, 0] - cx
                yi = pos[i, 1] - cy
                zi = pos[i, 2] - cz
                rho_i = rho[i]
                p_term_i = pressure[i] / (omega[i] * rho_i * rho_i)
                c_i = sound_speed[i]
                alpha_i = alpha[i] if per_particle_alpha else alpha_constant
                ax = 0.0
                ay = 0.0
                az = 0.0
                du = 0.0
                vsig_i = c_i
                for k in range(n_cand):
                    j = cand_idx[k]
                    dx = xi - cand_dx[0, k]
                    dy = yi - cand_dx[1, k]
                    dz = zi - cand_dx[2, k]
                    r2 = dx * dx + dy * dy + dz * dz
                    reach = max(radius_i, radius[j])
                    if r2 >= reach * reach or j == i or r2 == 0.0:
                        continue
                    r = np.sqrt(r2)
                    inv_r = 1.0 / r
                    ex = dx * inv_r
                    ey = dy * inv_r
                    ez = dz * inv_r
                    f_i = kernel_dwdr(kernel, r, h_i)
                    f_j = kernel_dwdr(kernel, r, h[j])
                    m_j = mass[j]
                    rho_j = rho[j]
                    p_term_j = pressure[j] / (omega[j] * rho_j * rho_j)
                    w = ((vel[i, 0] - vel[j, 0]) * ex + (vel[i, 1] - vel[j, 1]) * ey
                         + (vel[i, 2] - vel[j, 2]) * ez)
                    fp = -m_j * (p_term_i * f_i + p_term_j * f_j)
                    if energy_on:
                        du += p_term_i * m_j * w * f_i
                    c_j = sound_speed[j]
                    f_bar = 0.5 * (f_i + f_j)
                    rho_bar = 0.5 * (rho_i + rho_j)
                    vsig = c_i + c_j - beta * min(w, 0.0)
                    if vsig > vsig_i:
                        vsig_i = vsig
                    if viscosity_on and (w < 0.0 or all_pairs):
                        alpha_ij = 0.5 * (alpha_i + (alpha[j] if per_particle_alpha else alpha_constant))
                        visc = -0.5 * alpha_ij * vsig * w / rho_bar
                        fp -= m_j * visc * f_bar
                        if energy_on:
                            du += 0.5 * m_j * visc * w * f_bar
                    if energy_on and conductivity_alpha > 0.0:
                        vsig_u = np.sqrt(abs(pressure[i] - pressure[j]) / rho_bar)
                        du += m_j * conductivity_alpha * vsig_u * (u[i] - u[j]) / rho_bar * f_bar
                    ax += fp * ex
                    ay += fp * ey
                    az += fp * ez
                acc[i, 0] += ax
                acc[i, 1] += ay
                acc[i, 2] += az
                if energy_on:
                    du_dt[i] = du
                vsig_max[i] = vsig_i
