"""Time integrators: each a small class behind one Simulation, chosen by :class:`diskjet.TimeStepping`.

- :class:`GlobalLeapfrog` (``TimeStepping(block=False)``, the default): the
  kick-drift-kick leapfrog with one step for every particle;
- :class:`BlockSteps` (``TimeStepping(block=True)``): each particle in a
  power-of-two bin of its own step, synchronised at the end of every cycle.

Both follow the protocol of :class:`diskjet.integrators.base.Integrator` and
drive the Simulation through its public state only.  :data:`INTEGRATORS` maps
each name to its class; :func:`make_integrator` picks one for a Simulation.
"""
from .base import Integrator
from .block import BlockSteps
from .leapfrog import GlobalLeapfrog

#: name -> integrator class
INTEGRATORS = {GlobalLeapfrog.name: GlobalLeapfrog, BlockSteps.name: BlockSteps}

__all__ = ["Integrator", "GlobalLeapfrog", "BlockSteps", "INTEGRATORS", "make_integrator"]


def make_integrator(sim):
    """The integrator that ``sim.timestepping`` asks for, created for ``sim``."""
    name = BlockSteps.name if sim.timestepping.block else GlobalLeapfrog.name
    return INTEGRATORS[name](sim)
