"""Self-gravity of the particles: a Barnes-Hut tree (monopole and quadrupole) or direct summation.

Softened by the SPH kernel with each particle's smoothing length, or by a
fixed length for gravity-only particles; in the code units of the Simulation
with ``G = units.G``.  See :mod:`diskjet.core.softening` and
:mod:`diskjet.core.gravity_tree` for the equations; the sinks are in
:mod:`diskjet.physics.gravity`.
"""
import numpy as np

from ..core import gravity_direct as core_direct
from ..core import gravity_tree as core_tree
from ..core import integrate as core_integrate
from ..core import softening as core_softening
from ..core.kernels import KERNEL_IDS, SUPPORT
from ..core.timebins import active_leaves
from ..core.tree import Tree
from ..parameters import Parameter
from .base import PhysicsPiece, refuse_periodic

__all__ = ["SelfGravity", "GRAVITY_LEAF_SIZE"]

#: leaf size of the tree that self-gravity builds itself (gravity-only runs)
GRAVITY_LEAF_SIZE = 16


class SelfGravity(PhysicsPiece):
    """Mutual gravity of the particles (``Simulation(self_gravity=...)``).

    Parameters
    ----------
    theta : float
        Opening angle of the Barnes-Hut tree (a node of size l is used whole
        when l < theta d; see :mod:`diskjet.core.gravity_tree`).
    method : {"tree", "direct"}
        Barnes-Hut tree (O(N log N)) or direct summation (exact, O(N^2): small N
        and reference runs).
    softening : Quantity [length] or None
        None: soften with each particle's smoothing length and the hydro
        kernel (Price & Monaghan 2007; needs ``hydro``).  A length: a fixed
        softening for every particle, e.g. gravity-only particles (0: point masses).
    softening_kernel : {"plummer", "cubic", "quintic", "wendland_c2", "wendland_c4"}
        Form of a fixed softening: a Plummer sphere of length ``softening``, or
        the kernel with ``h = softening`` (Newtonian beyond its support).
    quadrupole : bool
        Use the quadrupole moments of the tree nodes (else monopoles only).
    grad_h : bool
        With adaptive softening, include the grad-h term that makes the
        softened equations of motion conserve energy (Price & Monaghan 2007).
    force_factor : float
        Gravity-only runs: time step ``C_f sqrt(softening / |a|)``.

    Attributes
    ----------
    interactions : int
        Particle-node plus particle-particle interactions of the last evaluation.

    Examples
    --------
    >>> import numpy as np, astropy.units as u, diskjet
    >>> rng = np.random.default_rng(1)
    >>> units = diskjet.UnitSystem(length=u.pc, mass=u.M_sun)
    >>> stars = diskjet.Particles(position=rng.normal(size=(100, 3)) * u.pc,
    ...                           velocity=np.zeros((100, 3)) * u.km / u.s, mass=1 * u.M_sun, units=units)
    >>> sim = diskjet.Simulation(stars, units=units,
    ...                          self_gravity=diskjet.SelfGravity(method="direct", softening=0.1 * u.pc))
    >>> sim.potential_energy.unit.physical_type == "energy"
    True
    """

    parameters = (
        Parameter("theta", "number", 0.5, minimum=0.0, doc="opening angle of the tree"),
        Parameter("method", "choice", "tree", choices=("tree", "direct"), doc="tree or direct summation"),
        Parameter("softening", "length", None, minimum=0,
                  doc="fixed softening length (None: each particle's smoothing length)"),
        Parameter("softening_kernel", "choice", "plummer", choices=("plummer",) + tuple(KERNEL_IDS),
                  doc="form of a fixed softening"),
        Parameter("quadrupole", "boolean", True, doc="use the quadrupole moments of tree nodes"),
        Parameter("grad_h", "boolean", True, doc="grad-h term of adaptive softening"),
        Parameter("force_factor", "number", 0.25, minimum=0.0, strict=True,
                  doc="C_f in dt = C_f sqrt(softening/|a|) (gravity-only runs)"),
    )

    def bind(self, sim):
        """Choose the softening mode and convert the parameters to code units."""
        refuse_periodic(sim, "SelfGravity")
        self._G = float(sim.units.G)
        self._adaptive = self.softening is None
        self._eps = 0.0
        self._h_fixed = 0.0
        if self._adaptive:
            if sim.hydro is None:
                raise ValueError("SelfGravity(softening=None) softens with each particle's smoothing length, "
                                 "which needs hydro; for gravity-only particles give a softening length, e.g. "
                                 "SelfGravity(softening='0.01 pc'), or 0 for point masses")
            self._mode = sim.hydro.kernel_id
        else:
            length = sim.units.to_code(self.softening, "length", "SelfGravity.softening")
            if length == 0.0:
                self._mode = core_softening.NEWTON
            elif self.softening_kernel == "plummer":
                self._mode = core_softening.PLUMMER
                self._eps = length
            else:
                self._mode = KERNEL_IDS[self.softening_kernel]
                self._h_fixed = length
        self._support = float(SUPPORT[self._mode]) if self._mode >= 0 else 0.0
        self._correct = self._adaptive and self.grad_h
        if self._correct:
            # zeta/Omega of the grad-h term: the density pass sums it from the neighbours it visits
            # anyway; a state array, so that it is reordered, compacted and checkpointed with the particles
            # (block steps use an inactive neighbour's value from its last update, like its h and rho)
            sim.state.declare("zeta_omega")
        # softened by h on the tree: the hydro force pass, which visits every pair inside a kernel
        # support anyway, adds what softening changes of them, and the walk sums every pair as Newtonian
        self._pairs_in_hydro = self._adaptive and self.method == "tree"
        self._pot_pairs = np.zeros(0)
        self._no_array = np.zeros(0)
        self._pot = np.zeros(0)
        self._soft = np.zeros(0)
        self._radius = np.zeros(0)
        self._dt = np.zeros(0)
        self._energy = 0.0
        self.interactions = 0

    def _resize(self, n):
        if self._pot.size != n:
            self._pot = np.zeros(n)
            self._dt = np.empty(n)
            if self._mode >= 0 and not self._adaptive:
                self._soft = np.full(n, self._h_fixed)
                self._radius = np.full(n, self._support * self._h_fixed)
            else:
                self._soft = np.zeros(n)
                self._radius = np.zeros(n)
            self._length = np.full(n, self._eps if self._mode == core_softening.PLUMMER else self._h_fixed)

    #: the tree walk is a neighbour pass (block steps run it on every thread)
    heavy_pass = True

    def pair_terms(self, sim):
        """``(G, zeta/Omega or an empty array, the pairs' potential array)`` for the hydro force pass, or None.

        Only with adaptive softening on the tree (else the walk or the direct
        sum evaluates every softened pair itself).
        """
        if not self._pairs_in_hydro:
            return None
        if self._pot_pairs.size != sim.n:
            self._pot_pairs = np.zeros(sim.n)
        zeta = sim.state["zeta_omega"] if self._correct else self._no_array
        return self._G, zeta, self._pot_pairs

    def accelerate(self, sim, velocity):
        """Add the self-gravity acceleration of every particle; keep the potential energy."""
        n = sim.n
        if n == 0:
            self._energy = 0.0
            return
        self._resize(n)
        s = sim.state
        soft = s["smoothing_length"] if self._adaptive else self._soft
        zeta = self._no_array
        mask = sim.active_mask  # block steps: only the active particles' accelerations change
        if self._correct:
            zeta = s["zeta_omega"]  # from this evaluation's density pass
        if self.method == "direct":
            core_direct.direct_gravity(sim.active, s["position"], s["mass"], soft, self._mode, self._eps,
                                       self._G, zeta, s["acceleration"], self._pot)
            self.interactions = n * (n - 1)
        else:
            keys = sim.sort_keys
            if sim.hydro is not None and sim.tree is not None:
                tree = sim.tree  # built for the current (sorted) positions by the hydro pass
            elif sim.timestepping.block and keys is not None and keys.size == n:
                # block steps: no reordering inside a step (the active set is fixed); the topology of the
                # last sort, with boxes of the current positions
                tree = Tree(s["position"], self._radius, np.zeros(3), leaf_size=GRAVITY_LEAF_SIZE, keys=keys)
            else:
                keys = sim.reorder()
                s = sim.state
                tree = Tree(s["position"], self._radius, np.zeros(3), leaf_size=GRAVITY_LEAF_SIZE, keys=keys)
            moments = core_tree.node_moments(s["position"], s["mass"], tree.start, tree.count, tree.next,
                                             tree.lower, tree.upper, tree.leaves)
            node_box, node_data = core_tree.pack_nodes(tree.lower, tree.upper, *moments, self.theta,
                                                       self.quadrupole)
            groups = core_tree.walk_groups(tree.count, tree.next, core_tree.GROUP_SIZE)
            min_reach = self._support * self._h_fixed
            acc = s["acceleration"]
            if mask is not None:
                # the groups with an active particle, into a scratch array whose active rows are kept
                groups = active_leaves(groups, tree.start, tree.count, mask)
                acc = np.zeros((n, 3))
            # the hydro pass has added the softened part of the pairs inside a support when it ran for
            # these particles (the hydro tree is the one walked)
            pairs = self._pot_pairs if self._pairs_in_hydro and self._pot_pairs.size == n else self._no_array
            self.interactions = core_tree.tree_gravity(
                groups, s["position"], s["mass"], soft, self._mode, self._eps, self._G, zeta, min_reach,
                tree.arrays, node_box, node_data, acc, self._pot, pairs)
            if mask is not None:
                s["acceleration"][sim.active] += acc[sim.active]
        self._energy = core_direct.potential_energy(s["mass"], self._pot)

    def particle_timestep(self, sim, out):
        """Block steps, gravity-only runs: ``C_f sqrt(softening / |a|)`` of each active particle."""
        if sim.hydro is not None or sim.n == 0 or self._mode == core_softening.NEWTON:
            return
        self._resize(sim.n)
        core_integrate.force_timestep(sim.active, self._length, sim.state["acceleration"], self.force_factor, out)

    def timestep(self, sim):
        """Gravity-only runs: ``C_f sqrt(softening / |a|)`` (with hydro the Simulation applies it with h)."""
        if sim.hydro is not None or sim.n == 0 or self._mode == core_softening.NEWTON:
            return np.inf
        self._resize(sim.n)
        self._dt.fill(np.inf)
        core_integrate.force_timestep(sim.active, self._length, sim.state["acceleration"], self.force_factor,
                                      self._dt)
        return float(self._dt.min())

    def potential_energy(self, sim):
        """Self-gravity potential energy at the last force evaluation (code units).

        With adaptive softening it includes the particles' self terms
        ``G/2 sum m_i^2 phi(0, h_i)``, which belong to the conserved energy.
        """
        return self._energy

    @property
    def potential(self):
        """Specific potential of each particle at the last evaluation, code units (in the state's order)."""
        return self._pot

    @property
    def softening_mode(self):
        """Form of the softening: a kernel id of :mod:`diskjet.core.kernels`, PLUMMER or NEWTON (after binding)."""
        return self._mode

    @property
    def plummer_length(self):
        """Plummer softening length [code length] (0 unless ``softening_kernel='plummer'``)."""
        return self._eps

    def needs_morton_order(self, sim):
        """Gravity-only runs on the tree: the walk's tree is built on the particles' Morton order."""
        return self.method == "tree" and sim.hydro is None
