"""Beta cooling of an adiabatic disk (Gammie 2001): the internal energy relaxes on a fixed number of orbits.

Each gas particle loses internal energy at the rate

.. math:: \\frac{du}{dt} = -\\frac{(u - u_\\mathrm{eq})\\,\\Omega}{\\beta},
          \\qquad \\Omega = \\sqrt{G M / R^3},

with ``M`` the total mass of the sinks, ``R`` the cylindrical radius about
their centre of mass, and ``u_eq = c_s(R)^2 / (gamma - 1)`` the specific
energy of a target temperature profile ``c_s(R) = c_s0 (R / R0)^-q`` (0 by
default: Gammie's pure cooling).  Without other heating
``u(t) = u_eq + (u0 - u_eq) exp(-Omega t / beta)``.
"""
import numpy as np

from ..parameters import Parameter
from .base import PhysicsPiece


class BetaCooling(PhysicsPiece):
    """Cooling on ``beta`` dynamical times: ``du/dt += -(u - u_eq) Omega / beta`` (Gammie 2001).

    Needs a :class:`~diskjet.Hydro` with an :class:`~diskjet.Adiabatic` EOS and a
    :class:`~diskjet.CentralMass`.  A locally isothermal (or isothermal, or
    polytropic) EOS prescribes the temperature: such a gas carries no internal
    energy to cool, so the Simulation refuses the piece.

    Parameters
    ----------
    beta : float
        Cooling time in units of the dynamical time, ``t_cool = beta / Omega``.
    sound_speed : Quantity [velocity]
        ``c_s0``, the isothermal sound speed of the equilibrium profile at
        ``reference_radius`` (0: the gas cools towards ``u = 0``).
    reference_radius : Quantity [length]
        ``R0`` of the equilibrium profile.
    power_law_index : float
        ``q`` in ``c_s = c_s0 (R / R0)^-q``.
    cooling_fraction : float
        Largest step as a fraction of the cooling time ``beta / Omega`` of every
        particle.  The sinks' orbit criterion already gives ``Omega dt <= 0.13``,
        so this binds only for ``beta`` below about ``0.13 / cooling_fraction``.

    Examples
    --------
    >>> import astropy.units as u
    >>> from diskjet.physics.cooling import BetaCooling
    >>> BetaCooling(beta=10, sound_speed=1.5 * u.km / u.s, reference_radius=1 * u.AU).beta
    10.0
    """

    parameters = (
        Parameter("beta", "number", required=True, minimum=0.0, strict=True,
                  doc="cooling time in dynamical times, t_cool = beta / Omega"),
        Parameter("sound_speed", "velocity", "0 km/s", minimum=0,
                  doc="c_s0 of the equilibrium profile at R0 (0: cool towards u = 0)"),
        Parameter("reference_radius", "length", "1 AU", minimum=0, strict=True,
                  doc="R0 of the equilibrium profile"),
        Parameter("power_law_index", "number", 0.25, doc="q in c_s = c_s0 (R/R0)^-q of the equilibrium profile"),
        Parameter("cooling_fraction", "number", 0.1, minimum=0.0, strict=True,
                  doc="largest step as a fraction of the cooling time beta / Omega"),
    )

    profile_name = "cooling"

    def bind(self, sim):
        """Check the EOS and the central mass; convert the equilibrium profile to code units."""
        hydro = sim.hydro
        if hydro is None or not hydro.evolves_energy:
            eos = "no Hydro" if hydro is None else type(hydro.eos).__name__
            raise ValueError(f"BetaCooling needs Hydro.eos = Adiabatic(...), got {eos}: a (locally) isothermal or "
                             "polytropic EOS prescribes the temperature, so the gas has no internal energy to cool")
        if sim.central_mass is None:
            raise ValueError("BetaCooling measures Omega = sqrt(G M / R^3) about the central mass: give the "
                             "Simulation central_mass=CentralMass(...), got None")
        units = sim.units
        self._G = float(units.G)
        c0 = units.to_code(self.sound_speed, "velocity", "BetaCooling.sound_speed")
        self._r0 = units.to_code(self.reference_radius, "length", "BetaCooling.reference_radius")
        self._u0 = c0 ** 2 / (hydro.eos.gamma - 1.0)  # u_eq at R0

    def _radius_and_omega(self, sim, rows):
        """Cylindrical radius about the sinks' centre of mass and Omega of the particles ``rows`` (code units)."""
        central = sim.central_mass
        masses = central.mass_code
        total = float(masses.sum())
        centre = (masses[:, None] * central.position_code).sum(axis=0) / total
        offset = sim.state["position"][rows, :2] - centre[:2]
        radius = np.hypot(offset[:, 0], offset[:, 1])
        # on the axis itself R is 0: the softening length (or a round-off floor) keeps Omega finite
        radius = np.maximum(radius, max(float(central.softening_code.max()), 1e-12 * self._r0))
        return radius, np.sqrt(self._G * total / radius ** 3)

    def equilibrium_energy(self, radius):
        """``u_eq = c_s(R)^2 / (gamma - 1)`` at cylindrical radii ``radius`` [code length -> code specific energy]."""
        return self._u0 * (radius / self._r0) ** (-2.0 * self.power_law_index)

    def accelerate(self, sim, velocity):
        """Add the cooling rate to ``du_dt`` of the active particles, at the evaluation's internal energy."""
        rows = sim.active
        if rows.size == 0:
            return
        radius, omega = self._radius_and_omega(sim, rows)
        u = sim.evaluation.internal_energy[rows]  # the predicted energy, as the hydro rate uses
        sim.state["du_dt"][rows] -= (u - self.equilibrium_energy(radius)) * omega / self.beta

    def _cooling_steps(self, sim, rows):
        return self.cooling_fraction * self.beta / self._radius_and_omega(sim, rows)[1]

    def timestep(self, sim):
        """``cooling_fraction`` of the shortest cooling time ``beta / Omega`` [code time] (inf with no gas)."""
        if sim.n == 0:
            return np.inf
        return float(self._cooling_steps(sim, np.arange(sim.n)).min())

    def particle_timestep(self, sim, out):
        """Block steps: lower ``out`` of each active particle to ``cooling_fraction`` of its cooling time."""
        rows = sim.active
        if rows.size:
            out[rows] = np.minimum(out[rows], self._cooling_steps(sim, rows))
