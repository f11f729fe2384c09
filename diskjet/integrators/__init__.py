"""Time integrators: each a small class behind one Simulation, chosen by :class:`diskjet.TimeStepping`.

- :class:`GlobalLeapfrog` (``TimeStepping(block=False)``, the default): the
  kick-drift-kick leapfrog with one step for every particle;
- :class:`BlockSteps` (``TimeStepping(block=True)``): each particle in a
  power-of-two bin of its own step, synchronised at the end of every cycle;
- :class:`KeplerLeapfrog` and :class:`KeplerBlockSteps`
  (``TimeStepping(integrator="kepler")``, global or block steps): the same
  with the drift along each body's Kepler orbit about the central sink.

All follow the protocol of :class:`diskjet.integrators.base.Integrator` and
drive the Simulation through its public state only.  :data:`INTEGRATORS` maps
each name to its class; :func:`make_integrator` picks one for a Simulation.
"""
from .base import Integrator
from .block import BlockSteps
from .kepler import KeplerBlockSteps, KeplerLeapfrog
from .leapfrog import GlobalLeapfrog

#: name -> integrator class
INTEGRATORS = {cls.name: cls for cls in (GlobalLeapfrog, BlockSteps, KeplerLeapfrog, KeplerBlockSteps)}

__all__ = ["Integrator", "GlobalLeapfrog", "BlockSteps", "KeplerLeapfrog", "KeplerBlockSteps", "INTEGRATORS",
           "make_integrator"]


def make_integrator(sim):
    """The integrator that ``sim.timestepping`` asks for (``integrator`` and ``block``), created for ``sim``."""
    ts = sim.timestepping
    if ts.integrator == "kepler":
        name = KeplerBlockSteps.name if ts.block else KeplerLeapfrog.name
    else:
        name = BlockSteps.name if ts.block else GlobalLeapfrog.name
    return INTEGRATORS[name](sim)
