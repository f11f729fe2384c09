"""Integration around a dominant mass: kick-drift-kick with a Kepler drift (``TimeStepping(integrator="kepler")``).

The splitting of Wisdom & Holman (1991): the Hamiltonian is the sum of the
Kepler orbits of every body about the central sink (the most massive sink of
the :class:`~diskjet.CentralMass`) and of everything else.  Each step is::

    v += a dt/2                      (every force but the centre's point-mass pull)
    Kepler drift by dt               (every particle and every other moving sink about the centre,
                                      the centre's own motion: diskjet.core.kepler)
    (accretion, escape ...; tree, density, forces at the new positions)
    v += a_new dt/2

The drift is exact for any step and any orbit (universal variables), so the
orbit about the centre has no integration error of its own: with no other
force a body stays on its orbit to round-off whatever the step, and the
error of the step is that of the perturbation (SPH, the magnetic push, the
other sinks, self-gravity, the centre's reflex).  With a moving centre the
drift is in democratic heliocentric coordinates (reduced-mass form), which
keeps the total momentum to round-off and makes a lone body about the
centre the exact two-body problem.  The magnetic push stays the rotation of
the kick (:class:`~diskjet.Lorentz`).

:class:`KeplerLeapfrog` is the global-step form, :class:`KeplerBlockSteps` the
block-step form (``TimeStepping(block=True)``): every particle is Kepler
drifted at every substep, as every particle is drifted there, and each is
kicked with its own step.  A woken particle (the limiter) is moved by the
change of its opening kick times the time since its step began, the first
term of the orbit's response (exact for a straight-line drift).
"""
import time as wallclock

from ..core import kepler as core_kepler
from ..physics.gravity import CentralMass
from .block import BlockSteps
from .leapfrog import GlobalLeapfrog

__all__ = ["KeplerLeapfrog", "KeplerBlockSteps", "REDUCED_MASS", "has_central_mass"]

#: the reduced-mass form of the democratic heliocentric drift (two-body exact); False: the plain form
REDUCED_MASS = True


def has_central_mass(sim):
    """Whether ``sim`` has one :class:`~diskjet.CentralMass` whose most massive sink has a positive mass to orbit."""
    found = [piece for piece in sim.pieces if isinstance(piece, CentralMass)]
    return len(found) == 1 and found[0].mass_code.size > 0 and float(found[0].mass_code.max()) > 0.0


def central_mass_of(sim):
    """The one :class:`~diskjet.CentralMass` piece of ``sim`` (an error naming the setting otherwise)."""
    found = [piece for piece in sim.pieces if isinstance(piece, CentralMass)]
    if len(found) != 1:
        raise ValueError(f"TimeStepping(integrator='kepler') drifts the particles about the most massive sink of "
                         f"a CentralMass; this simulation has {len(found)} CentralMass pieces (expected 1): add "
                         f"central_mass=CentralMass(...) or use integrator='leapfrog'")
    return found[0]


class _KeplerDrift:
    """The Kepler drift that replaces the straight-line drift of the integrator it is mixed into."""

    def __init__(self, sim):
        super().__init__(sim)
        self.central = central_mass_of(sim)
        self.centre = self.central.split_centre(sim.timestepping.kepler_orbit_fraction)
        if not self.central.mass_code[self.centre] > 0.0:
            raise ValueError(f"TimeStepping(integrator='kepler') needs a sink of positive mass to orbit; the most "
                             f"massive sink has {self.central.sinks.mass[self.centre]}")
        self._G = float(sim.units.G)

    def drift(self, dt):
        """Every particle and moving sink along its Kepler orbit about the centre by ``dt`` [code time]."""
        sim = self.sim
        s = sim.state
        central = self.central
        clock = wallclock.perf_counter()
        core_kepler.drift_about_centre(s["position"], s["velocity"], s["mass"], central.position_code,
                                       central.velocity_code, central.mass_code, central.moving, self.centre,
                                       self._G, dt, REDUCED_MASS)
        for piece in sim.pieces:
            piece.drift(sim, dt)  # the pieces' own work (the CentralMass moves nothing under the split)
        return clock


class KeplerLeapfrog(_KeplerDrift, GlobalLeapfrog):
    """Kick-drift-kick with one step for every particle and a Kepler drift about the central sink."""

    name = "kepler"


class KeplerBlockSteps(_KeplerDrift, BlockSteps):
    """Block time steps with a Kepler drift about the central sink at every substep."""

    name = "kepler_block"
