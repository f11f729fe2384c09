"""Hydrodynamics: the Hydro piece, and its equations of state, artificial viscosity and conductivity.

Each declares its parameters with physical types and turns them into
code-unit numbers once, through :meth:`code` or :meth:`Hydro.bind`, when a
Simulation is built.
"""
import numpy as np

from ..core import eos as core_eos
from ..core.kernels import DEFAULT_H_FACT, KERNEL_IDS, SUPPORT
from ..parameters import Parameter, Piece
from .base import PhysicsPiece
from .sph import SPHPasses


class Isothermal(Piece):
    """Isothermal gas, ``P = c_s^2 rho``.

    Parameters
    ----------
    sound_speed : Quantity [velocity]
        The isothermal sound speed ``c_s``.
    """

    parameters = (Parameter("sound_speed", "velocity", required=True, minimum=0, strict=True,
                            doc="isothermal sound speed c_s"),)
    evolves_energy = False

    def code(self, units):
        """EOS id and parameter vector in code units."""
        return core_eos.ISOTHERMAL, np.array([units.to_code(self.sound_speed, "velocity", "sound_speed")])


class LocallyIsothermal(Piece):
    """Locally isothermal disk gas, ``c_s(R) = c_s0 (R / R0)^(-q)``, ``P = c_s^2 rho``.

    ``R`` is the cylindrical radius about the z axis through ``centre`` (the origin
    unless a scene puts the central mass elsewhere).

    Parameters
    ----------
    sound_speed : Quantity [velocity]
        ``c_s0``, the sound speed at ``reference_radius``.
    reference_radius : Quantity [length]
        ``R0``.
    power_law_index : float
        ``q`` (0.25 for a disk with ``T ~ R^-1/2``).
    """

    parameters = (
        Parameter("sound_speed", "velocity", required=True, minimum=0, strict=True, doc="sound speed c_s0 at R0"),
        Parameter("reference_radius", "length", required=True, minimum=0, strict=True, doc="reference radius R0"),
        Parameter("power_law_index", "number", 0.25, doc="q in c_s = c_s0 (R/R0)^-q"),
    )
    evolves_energy = False

    def code(self, units):
        """EOS id and parameter vector in code units."""
        return core_eos.LOCALLY_ISOTHERMAL, np.array([
            units.to_code(self.sound_speed, "velocity", "sound_speed"),
            units.to_code(self.reference_radius, "length", "reference_radius"),
            self.power_law_index, 0.0, 0.0])


class Adiabatic(Piece):
    """Ideal gas, ``P = (gamma - 1) rho u``; the internal energy is evolved.

    Parameters
    ----------
    gamma : float
        Adiabatic index (5/3 for a monatomic gas).
    """

    parameters = (Parameter("gamma", "number", 5.0 / 3.0, minimum=1.0, strict=True, doc="adiabatic index"),)
    evolves_energy = True

    def code(self, units):
        """EOS id and parameter vector in code units."""
        return core_eos.ADIABATIC, np.array([self.gamma])


class Polytropic(Piece):
    """Barotropic gas, ``P = K rho^gamma`` with ``K = P0 / rho0^gamma``.

    Parameters
    ----------
    gamma : float
        Polytropic index.
    reference_density, reference_pressure : Quantity [density], [pressure]
        A point ``(rho0, P0)`` on the polytrope.
    """

    parameters = (
        Parameter("gamma", "number", 5.0 / 3.0, minimum=0.0, strict=True, doc="polytropic exponent"),
        Parameter("reference_density", "density", required=True, minimum=0, strict=True, doc="rho0"),
        Parameter("reference_pressure", "pressure", required=True, minimum=0, strict=True, doc="P0 at rho0"),
    )
    evolves_energy = False

    def code(self, units):
        """EOS id and parameter vector in code units."""
        rho0 = units.to_code(self.reference_density, "density", "reference_density")
        p0 = units.to_code(self.reference_pressure, "pressure", "reference_pressure")
        return core_eos.POLYTROPIC, np.array([p0 / rho0 ** self.gamma, self.gamma])


class ArtificialViscosity(Piece):
    """Shock-capturing viscosity in signal-velocity form (Monaghan 1997).

    ``v_sig = c_i + c_j - beta v_ij.r_hat`` and ``Pi_ij = -alpha v_sig v_ij.r_hat / (2 rho_bar)``
    for approaching pairs.  With ``switch="morris_monaghan"`` each particle
    carries its own alpha in ``[alpha_min, alpha]`` (Morris & Monaghan 1997),
    rising in compressions and decaying over ``h / (decay c_s)``.

    Parameters
    ----------
    alpha : float
        Viscosity parameter (the maximum when a switch is on).
    beta : float
        Coefficient of the velocity term in the signal velocity.
    switch : {"morris_monaghan", "shakura_sunyaev", None}
        Time-dependent alpha.  ``"shakura_sunyaev"`` turns the viscosity into a
        disk shear viscosity ``nu = alpha_ss c_s H`` (Shakura & Sunyaev 1973):
        at every force evaluation each particle gets
        ``alpha_i = 10 alpha_ss H_i / h_i`` with ``H_i = c_s,i / Omega_K,i`` about
        the central mass (Lodato & Price 2010, cubic spline, all pairs), so
        ``nu`` does not depend on the resolution.  Needs a ``CentralMass``;
        implies ``all_pairs``.
    alpha_min : float
        Floor of the switch.
    decay : float
        Decay rate in units of ``c_s / h``.
    alpha_ss : float
        Shakura-Sunyaev alpha of the ``"shakura_sunyaev"`` switch.
    all_pairs : bool
        Apply the viscosity to receding pairs as well (``v_sig = c_i + c_j`` there).
        With a constant alpha this is the SPH form of a Shakura-Sunyaev shear
        viscosity, ``alpha_SS ~ alpha h / (10 H)`` for the cubic spline (Lodato &
        Price 2010); it remains dissipative pair by pair.
    """

    parameters = (
        Parameter("alpha", "number", 1.0, minimum=0.0, doc="viscosity alpha (maximum with a switch)"),
        Parameter("beta", "number", 2.0, minimum=0.0, doc="beta in v_sig = c_i + c_j - beta v_ij.r_hat"),
        Parameter("switch", "choice", "morris_monaghan", choices=("morris_monaghan", "shakura_sunyaev", None),
                  doc="time-dependent alpha switch, or None for constant alpha"),
        Parameter("alpha_min", "number", 0.1, minimum=0.0, doc="floor of the switch"),
        Parameter("decay", "number", 0.1, minimum=0.0, strict=True, doc="decay rate of alpha in units of c_s/h"),
        Parameter("alpha_ss", "number", 0.0, minimum=0.0,
                  doc="Shakura-Sunyaev alpha of the shakura_sunyaev switch (nu = alpha_ss c_s H)"),
        Parameter("all_pairs", "boolean", False,
                  doc="act on receding pairs too: a shear viscosity for disks (Lodato & Price 2010)"),
    )


class ArtificialConductivity(Piece):
    """Artificial thermal conductivity (Price 2008) for adiabatic runs.

    ``du_i/dt += sum_j m_j alpha_u v_sig,u (u_i - u_j) F_bar_ij / rho_bar_ij``,
    ``v_sig,u = sqrt(|P_i - P_j| / rho_bar_ij)``; it smooths the thermal energy
    across contact discontinuities and conserves total energy in pairs.

    Parameters
    ----------
    alpha_u : float
        Conductivity parameter.
    """

    parameters = (Parameter("alpha_u", "number", 1.0, minimum=0.0, doc="conductivity parameter alpha_u"),)


class Hydro(PhysicsPiece):
    """Gas dynamics: an equation of state, optional viscosity and conductivity, and the kernel.

    The first piece of a Simulation: its force evaluation builds the neighbour
    tree, sums densities (iterating h), evaluates the EOS and adds the pressure,
    viscous and conductive forces (:class:`diskjet.physics.sph.SPHPasses`).

    Parameters
    ----------
    eos : Isothermal, LocallyIsothermal, Adiabatic or Polytropic
        The equation of state.
    viscosity : ArtificialViscosity or None
        Shock capturing (None: no viscosity pass).
    conductivity : ArtificialConductivity or None
        Only used with an adiabatic EOS.
    kernel : {"cubic", "quintic", "wendland_c2", "wendland_c4"}
        Smoothing kernel.
    h_fact : float or None
        ``h = h_fact (m / rho)^(1/3)``; None picks the kernel's default (1.2 for
        the cubic spline, about 58 neighbours).
    h_tolerance : float
        Relative tolerance of the smoothing-length iteration.

    Examples
    --------
    >>> import astropy.units as u, diskjet
    >>> hydro = diskjet.Hydro(eos=diskjet.Adiabatic(gamma=1.4),
    ...                       viscosity=diskjet.ArtificialViscosity(alpha=1.0),
    ...                       conductivity=diskjet.ArtificialConductivity())
    >>> hydro.kernel
    'cubic'
    """

    parameters = (
        Parameter("eos", "vector", required=True, doc="equation of state piece"),
        Parameter("viscosity", "vector", None, doc="ArtificialViscosity or None"),
        Parameter("conductivity", "vector", None, doc="ArtificialConductivity or None (adiabatic runs)"),
        Parameter("kernel", "choice", "cubic", choices=tuple(KERNEL_IDS), doc="smoothing kernel"),
        Parameter("h_fact", "number", None, minimum=0.0, strict=True, doc="h = h_fact (m/rho)^(1/3)"),
        Parameter("h_tolerance", "number", 1e-4, minimum=0.0, strict=True,
                  doc="relative tolerance of the smoothing-length iteration"),
    )

    def __init__(self, **given):
        super().__init__(**given)
        if not isinstance(self.eos, (Isothermal, LocallyIsothermal, Adiabatic, Polytropic)):
            raise TypeError(f"Hydro.eos must be an equation-of-state piece (diskjet.Isothermal, "
                            f"LocallyIsothermal, Adiabatic or Polytropic), got {self.eos!r}")
        if self.viscosity is not None and not isinstance(self.viscosity, ArtificialViscosity):
            raise TypeError(f"Hydro.viscosity must be diskjet.ArtificialViscosity or None, got {self.viscosity!r}")
        if self.conductivity is not None and not isinstance(self.conductivity, ArtificialConductivity):
            raise TypeError(f"Hydro.conductivity must be diskjet.ArtificialConductivity or None, "
                            f"got {self.conductivity!r}")
        if self.conductivity is not None and not self.eos.evolves_energy:
            raise ValueError("Hydro.conductivity acts on the internal energy and needs an adiabatic EOS; "
                             f"the EOS is {type(self.eos).__name__}")
        if self.h_fact is None:
            self.h_fact = float(DEFAULT_H_FACT[KERNEL_IDS[self.kernel]])
        #: the passes bound to a Simulation (:class:`diskjet.physics.sph.SPHPasses`; None before binding)
        self.passes = None

    #: its other hooks are timed as "forces"
    profile_name = "forces"

    #: the density and force passes time themselves (tree, density, forces)
    times_itself = True

    @property
    def bound(self):
        """Whether a Simulation has bound this piece (a Simulation given a bound Hydro works on a copy)."""
        return self.passes is not None

    def bind(self, sim):
        """Declare the hydro arrays of the state and convert the EOS and viscosity to code units."""
        self.passes = SPHPasses(self, sim)

    def resized(self, sim):
        """Work arrays follow the number of particles."""
        self.passes.resized(sim)

    def accelerate(self, sim, velocity):
        """Density, EOS and hydro forces of the particles ``sim.evaluation`` covers."""
        if sim.n > 0:  # every particle may have been accreted or escaped
            self.passes.evaluate(sim, sim.evaluation)

    def timestep(self, sim):
        """The shortest Courant and force step of the particles [code time]."""
        return self.passes.timestep(sim)

    def particle_timestep(self, sim, out):
        """Block steps: each active particle's Courant and force step, written into ``out`` [code time]."""
        self.passes.particle_timestep(sim, out)

    @property
    def kernel_id(self):
        """Integer id of the kernel used by the compiled passes."""
        return KERNEL_IDS[self.kernel]

    @property
    def support(self):
        """Kernel support radius in units of h (dimensionless)."""
        return float(SUPPORT[self.kernel_id])

    @property
    def evolves_energy(self):
        """Whether the internal energy is integrated (adiabatic EOS)."""
        return self.eos.evolves_energy

    def to_dict(self):
        """Nested description for files."""
        out = {"eos": type(self.eos).__name__, **{f"eos.{k}": v for k, v in self.eos.to_dict().items()}}
        for name in ("viscosity", "conductivity"):
            piece = getattr(self, name)
            out[name] = type(piece).__name__ if piece is not None else "none"
            if piece is not None:
                out.update({f"{name}.{k}": v for k, v in piece.to_dict().items()})
        out.update(kernel=self.kernel, h_fact=self.h_fact, h_tolerance=self.h_tolerance)
        return out
