"""Time integrators: each a small class behind one Simulation, chosen by :class:`diskjet.TimeStepping`.

- :class:`GlobalLeapfrog` (``TimeStepping(block=False)``, with no CentralMass): the
  kick-drift-kick leapfrog with one step for every particle;
- :class:`BlockSteps` (``TimeStepping(block=True)``): each particle in a
  power-of-two bin of its own step, synchronised at the end of every cycle;
- :class:`KeplerLeapfrog` and :class:`KeplerBlockSteps`
  (``TimeStepping(integrator="kepler")``, and the default ``"auto"`` where
  the Simulation has a CentralMass; global or block steps): the same with
  the drift along each body's Kepler orbit about the central sink.

All follow the protocol of :class:`diskjet.integrators.base.Integrator` and
drive the Simulation through its public state only.  :data:`INTEGRATORS` maps
each name to its class; :func:`make_integrator` picks one for a Simulation.
"""
from .base import Integrator
from .block import BlockSteps
from .kepler import KeplerBlockSteps, KeplerLeapfrog, has_central_mass
from .leapfrog import GlobalLeapfrog

#: name -> integrator class
INTEGRATORS = {cls.name: cls for cls in (GlobalLeapfrog, BlockSteps, KeplerLeapfrog, KeplerBlockSteps)}

__all__ = ["Integrator", "GlobalLeapfrog", "BlockSteps", "KeplerLeapfrog", "KeplerBlockSteps", "INTEGRATORS",
           "make_integrator", "integrator_kind"]


def integrator_kind(timestepping, central_mass_present):
    """"kepler" or "leapfrog": what ``timestepping.integrator`` means for a Simulation with or without a CentralMass.

    "auto" is the Kepler drift about a central mass and the leapfrog without
    one; an explicit choice is kept (the Kepler drift then refuses a
    Simulation with no CentralMass when it is created).
    """
    if timestepping.integrator != "auto":
        return timestepping.integrator
    if central_mass_present:
        return "kepler"
    if timestepping.kepler_orbit_fraction is not None:
        raise ValueError(f"TimeStepping.kepler_orbit_fraction ({timestepping.kepler_orbit_fraction}) applies to the "
                         f"kepler integrator, which needs a CentralMass; this Simulation has none")
    return "leapfrog"


def make_integrator(sim):
    """The integrator that ``sim.timestepping`` asks for (``integrator`` and ``block``), created for ``sim``."""
    ts = sim.timestepping
    if integrator_kind(ts, has_central_mass(sim)) == "kepler":
        name = KeplerBlockSteps.name if ts.block else KeplerLeapfrog.name
    else:
        name = BlockSteps.name if ts.block else GlobalLeapfrog.name
    return INTEGRATORS[name](sim)
