"""The SPH passes of one Simulation: tree, density, equation of state, viscosity switch and hydro forces.

:class:`SPHPasses` is what a :class:`diskjet.Hydro` piece binds to a
Simulation: it declares the hydro arrays of the state (:mod:`diskjet.state`),
converts the EOS and viscosity once to code units, and runs the compiled
passes of :mod:`diskjet.core` for the particles a force evaluation covers.
Other pieces add to the pair pass through :meth:`PhysicsPiece.pair_terms`
(self-gravity's softened pairs); zeta/Omega of the softening's grad-h term is
summed in the density pass when the state holds ``zeta_omega``.
"""
import math
import time as wallclock

import numpy as np

from ..core import density as core_density
from ..core import eos as core_eos
from ..core import forces as core_forces
from ..core import guards as core_guards
from ..core import integrate as core_integrate
from ..core import timebins as core_timebins
from ..core.kernels import neighbour_number
from ..core.tree import Tree
from ..errors import SimulationError

#: state arrays of every hydro run (:data:`diskjet.state.REGISTRY`)
HYDRO_ARRAYS = ("density", "omega", "div_v", "pressure", "sound_speed", "support_radius", "n_neighbours", "status",
                "vsig_max", "velocity_predicted")
#: and of adiabatic runs
ENERGY_ARRAYS = ("du_dt", "internal_energy_predicted")

#: iterations of the smoothing-length solve before a particle is reported
H_ITERATIONS = 50


class SPHPasses:
    """The hydro passes of one Simulation (made by :meth:`diskjet.Hydro.bind`).

    Parameters
    ----------
    hydro : Hydro
        The piece's parameters.
    sim : Simulation
        The simulation whose state the passes read and write.

    Attributes
    ----------
    eos_kind : int
        EOS id of :mod:`diskjet.core.eos`.
    eos_params : ndarray
        The EOS's code-unit parameters.
    hydro_constants : tuple
        ``(kernel id, viscosity on, alpha, beta, conductivity alpha_u, energy on, all pairs)``
        of :func:`diskjet.core.forces.hydro_force_pass` (code units).
    no_energy : ndarray
        Stand-in (one zero) for the energy arrays of runs that do not evolve it.
    timesteps : ndarray (N,)
        Each particle's last Courant and force step [code time].
    """

    def __init__(self, hydro, sim):
        self.hydro = hydro
        s = sim.state
        n = sim.n
        self.eos_kind, self.eos_params = hydro.eos.code(sim.units)
        self.energy_on = hydro.evolves_energy
        if self.energy_on and "internal_energy" not in s:
            raise ValueError("an adiabatic EOS evolves the internal energy: give Particles(internal_energy=...)")
        if self.energy_on and np.any(s["internal_energy"] < 0):
            bad = np.nonzero(s["internal_energy"] < 0)[0][:10]
            raise ValueError(f"internal_energy must be non-negative; particle(s) {bad.tolist()} are negative")
        needed = neighbour_number(hydro.kernel_id, hydro.h_fact)
        if n < needed:
            # with fewer particles than neighbours no smoothing length satisfies rho = m (h_fact / h)^3
            raise ValueError(f"Hydro with the {hydro.kernel} kernel and h_fact = {hydro.h_fact:.4g} needs at least "
                             f"{math.ceil(needed)} particles (its neighbour number), got {n}")
        for name in HYDRO_ARRAYS + (ENERGY_ARRAYS if self.energy_on else ()):
            s.declare(name)
        visc = hydro.viscosity
        self.viscosity_on = visc is not None
        if visc is not None and visc.switch is not None:
            s.declare("alpha", visc.alpha_min)
        self.disk_viscosity = visc is not None and visc.switch == "shakura_sunyaev"
        if self.disk_viscosity and sim.central_mass is None:
            raise ValueError("ArtificialViscosity(switch='shakura_sunyaev') measures H = c_s / Omega_K about the "
                             "central mass: give the Simulation a central_mass=CentralMass(...)")
        self.alpha_constant = visc.alpha if visc is not None else 0.0
        self.beta = visc.beta if visc is not None else 0.0
        self.all_pairs = bool(visc is not None and (visc.all_pairs or self.disk_viscosity))
        self.conductivity_alpha = hydro.conductivity.alpha_u if hydro.conductivity is not None else 0.0
        self.hydro_constants = (hydro.kernel_id, self.viscosity_on, self.alpha_constant, self.beta,
                                self.conductivity_alpha, self.energy_on, self.all_pairs)
        self.no_alpha = np.zeros(1)
        self.no_energy = np.zeros(1)
        self.no_zeta = np.zeros(0)  # no self-gravity grad-h term: the density pass skips it
        self.all_particles = np.zeros(0, dtype=np.bool_)  # the passes' "every particle" mask
        self.timesteps = np.empty(0)  # global steps' per-particle steps, made by the first timestep()

    def resized(self, sim):
        """Work arrays follow the number of particles."""
        self.timesteps = np.empty(0)

    # ------------------------------------------------------------ the passes
    def build_tree(self, sim):
        """Morton sort, support radii and a new tree at the current positions (first h estimate if none)."""
        s = sim.state
        hydro = self.hydro
        clock = wallclock.perf_counter()
        keys = sim.reorder()
        support = hydro.support
        first = "smoothing_length" not in s
        if first:
            s.declare("smoothing_length")
        core_integrate.support_radius(s["smoothing_length"], support, s["support_radius"])
        tree = Tree(s["position"], s["support_radius"], sim.period, keys=keys)
        if first:
            core_density.estimate_smoothing_length(s["mass"], hydro.h_fact, tree.start, tree.count, tree.next,
                                                   tree.lower, tree.upper, s["smoothing_length"])
            core_integrate.support_radius(s["smoothing_length"], support, s["support_radius"])
            tree.refit(s["position"], s["support_radius"])
        sim.profile.lap("tree", clock)
        return tree

    def evaluate(self, sim, request):
        """Density, EOS, viscosity switch and hydro forces of the particles ``request`` covers.

        Without ``request.leaves`` the tree is built first and every particle
        is evaluated.  Block steps: the tree is ready; the passes update the
        particles of ``request.leaves`` in ``request.mask``, and the EOS runs on
        ``request.eos_targets`` (the particles that active ones read, with
        their predicted density).
        """
        if request.leaves is None:
            tree = self.build_tree(sim)
            leaves, mask, eos_targets = tree.leaves, self.all_particles, sim.active
        else:
            tree = sim.tree
            mask = self.all_particles if request.mask is None else request.mask
            leaves, eos_targets = request.leaves, request.eos_targets
        self.passes(sim, tree, leaves, mask, sim.active, eos_targets, request)

    def passes(self, sim, tree, leaves, mask, active, eos_targets, request):
        """The density and force passes of the particles ``active`` (in ``leaves``; ``mask``: empty for all)."""
        s = sim.state
        hydro = self.hydro
        support = hydro.support
        threads = request.threads
        velocity, internal_energy = request.velocity, request.internal_energy
        clock = wallclock.perf_counter()
        if threads is not None:
            threads.heavy()
        h_solve = (hydro.kernel_id, support, hydro.h_fact, hydro.h_tolerance, H_ITERATIONS)
        core_density.density_pass(leaves, mask, s["position"], velocity, s["mass"], s["smoothing_length"], h_solve,
                                  tree.arrays, s["density"], s["omega"], s["div_v"], s["n_neighbours"], s["status"],
                                  s.get("zeta_omega", self.no_zeta))
        if threads is not None:
            threads.light()
        if core_guards.any_nonzero(s["status"], active):
            self._unconverged(sim, active)
        clock = sim.profile.lap("density", clock)
        if request.leaf_flags is None:
            core_integrate.support_radius(s["smoothing_length"], support, s["support_radius"])
        else:  # only the active particles' h changed
            core_integrate.support_radius_rows(active, s["smoothing_length"], support, s["support_radius"])
        tree.update_radii(s["support_radius"], request.leaf_flags)  # the positions have not moved since the fit
        sim.tree = tree
        if sim.periodic:
            self.check_minimum_image(sim)
        clock = sim.profile.lap("tree", clock)
        core_eos.eos_pass(eos_targets, self.eos_kind, self.eos_params, s["position"], s["density"],
                          internal_energy, s["pressure"], s["sound_speed"])
        self._viscosity_switch(sim, active, request)
        alpha = s.get("alpha", self.no_alpha)
        du_dt = s.get("du_dt", self.no_energy)
        grav_G, zeta, grav_pot = 0.0, self.no_zeta, self.no_zeta
        for piece in sim.pieces:
            terms = piece.pair_terms(sim)
            if terms is not None:
                grav_G, zeta, grav_pot = terms
        if threads is not None:
            threads.heavy()
        gas = (s["density"], s["omega"], s["pressure"], s["sound_speed"], internal_energy, alpha)
        core_forces.hydro_force_pass(leaves, mask, s["position"], velocity, s["mass"], s["smoothing_length"],
                                     s["support_radius"], gas, self.hydro_constants, tree.arrays,
                                     (s["acceleration"], du_dt, s["vsig_max"]), (grav_G, zeta, grav_pot))
        if threads is not None:
            threads.light()
        sim.profile.lap("forces", clock)

    def _viscosity_switch(self, sim, active, request):
        s = sim.state
        visc = self.hydro.viscosity
        if self.disk_viscosity:
            central = sim.central_mass
            masses = central.mass_code
            total = float(masses.sum())
            centre = (masses[:, None] * central.position_code).sum(axis=0) / total
            core_integrate.shakura_sunyaev_alpha(active, s["alpha"], s["position"], s["smoothing_length"],
                                                 s["sound_speed"], centre, sim.units.G * total, visc.alpha_ss)
        elif "alpha" in s and request.step_tick is not None:  # block steps: each particle over its own step
            core_timebins.viscosity_switch(active, s["alpha"], s["div_v"], s["smoothing_length"], s["sound_speed"],
                                           visc.alpha_min, visc.alpha, visc.decay, s["tick_start"], s["tick_end"],
                                           request.step_tick)
        elif "alpha" in s and request.dt > 0.0:
            core_integrate.viscosity_switch(active, s["alpha"], s["div_v"], s["smoothing_length"],
                                            s["sound_speed"], visc.alpha_min, visc.alpha, visc.decay, request.dt)

    def _unconverged(self, sim, active):
        s = sim.state
        bad = active[s["status"][active] != 0]
        k = bad[0]
        raise SimulationError(f"smoothing length did not converge for {bad.size} particle(s) at t = "
                              f"{sim.time:.6g} (step {sim.steps_taken}); ids {s['ids'][bad][:10].tolist()}; "
                              f"first: position={s['position'][k]}, h={s['smoothing_length'][k]:.4g}, "
                              f"rho={s['density'][k]:.4g}, {s['n_neighbours'][k]} neighbours (code units). "
                              f"Likely cause: a particle far from all others (h runs away), a density jump "
                              f"that no h resolves, or Hydro.h_tolerance ({self.hydro.h_tolerance:.3g}) "
                              f"below round-off.", ids=s["ids"][bad], cause="smoothing-length")

    def check_minimum_image(self, sim):
        """Raise SimulationError unless each pair has a single periodic image inside the kernel support."""
        # every support radius below half the period; a leaf that is wide across a short axis lists both
        # images of a candidate (diskjet.core.tree.gather_leaf), and a particle's pairs take the one in reach
        s = sim.state
        reach = float(s["support_radius"].max())
        period = sim.period
        for k in np.nonzero(period > 0)[0]:
            if reach >= 0.5 * period[k]:
                worst = s["ids"][np.argmax(s["support_radius"])]
                raise SimulationError(
                    f"the kernel support ({reach:.4g} code lengths, particle id {worst}) is too large for the "
                    f"periodic box: axis {'xyz'[k]} has period {period[k]:.4g}, and the support must stay below "
                    f"half of it; use a larger box or more particles",
                    ids=[worst], cause="minimum-image")

    # ------------------------------------------------------------ time steps
    def particle_timestep(self, sim, out):
        """Courant ``C h / v_sig`` and force ``C_f sqrt(h / |a|)`` steps of the active particles into ``out``."""
        s = sim.state
        ts = sim.timestep_code
        core_integrate.hydro_timestep(sim.active, s["smoothing_length"], s["vsig_max"], ts["courant"], out)
        core_integrate.force_timestep(sim.active, s["smoothing_length"], s["acceleration"], ts["force"], out)

    def timestep(self, sim):
        """The shortest of the active particles' Courant and force steps [code time] (inf with no particle)."""
        if self.timesteps.size != sim.n:
            self.timesteps = np.empty(sim.n)
        self.particle_timestep(sim, self.timesteps)
        return float(self.timesteps.min()) if sim.n else np.inf

    def limiting_row(self, sim):
        """Row of the particle with the shortest step of the last :meth:`timestep` (None with no particle, or none computed)."""
        return int(np.argmin(self.timesteps)) if sim.n and self.timesteps.size == sim.n else None
