"""Time-step control of a Simulation: the criteria's factors, limits and the choice of integrator."""
import numpy as np

from .parameters import Parameter, Piece


class TimeStepping(Piece):
    """Time-step control.

    Parameters
    ----------
    courant : float
        Courant factor C in ``dt = C h / v_sig``.
    force : float
        Factor C_f in ``dt = C_f sqrt(h / |a|)``.
    max_step : Quantity [time] or None
        Upper limit on the step.
    fixed_step : Quantity [time] or None
        Use this step throughout instead of the criteria (for convergence studies).
    growth : float
        Largest factor by which the step may grow from one step to the next.
    min_step : Quantity [time] or None
        Stop the run (``SimulationError``) if a step falls below this.
    collapse_factor : float
        Stop the run if a step falls by more than this factor in one step.
    block : bool
        Block (hierarchical) time steps: each particle steps in a power-of-two
        bin of its own criteria (see :mod:`diskjet.blocksteps`); False (the
        default) gives every particle the smallest step.
    max_levels : int
        Block steps: number of bins, so the shortest step is ``2**-(max_levels - 1)``
        of the longest (at most 40).
    limiter_levels : int
        Block steps: a particle's bin is at most this many levels above the
        largest bin among its neighbours (Saitoh & Makino 2009; 2 allows a
        step 4 times the shortest neighbouring one).
    integrator : {"auto", "leapfrog", "kepler"}
        "leapfrog": kick-drift-kick with straight-line drifts.
        "kepler": the drift moves every particle (and every other sink)
        exactly along its Kepler orbit about the most massive sink of the
        :class:`~diskjet.CentralMass`, and the kicks carry every other force
        (Wisdom & Holman 1991; :mod:`diskjet.integrators.kepler`); needs a
        CentralMass.  "auto" (the default): "kepler" where the Simulation
        has a CentralMass, "leapfrog" where it has none.  Each works with
        global and with block steps.
    kepler_orbit_fraction : float or None
        With the kepler integrator: the fraction of the orbital period about
        the central sink that a step may take (criterion (6.3) for that sink;
        the other sinks keep the CentralMass's ``orbit_fraction``).  None: the
        CentralMass's ``orbit_fraction``.
    """

    parameters = (
        Parameter("courant", "number", 0.3, minimum=0.0, strict=True, doc="Courant factor C (dt = C h / v_sig)"),
        Parameter("force", "number", 0.25, minimum=0.0, strict=True, doc="force factor C_f (dt = C_f sqrt(h/|a|))"),
        Parameter("max_step", "time", None, minimum=0.0, strict=True, doc="largest allowed step"),
        Parameter("fixed_step", "time", None, minimum=0.0, strict=True, doc="constant step (overrides criteria)"),
        Parameter("growth", "number", 2.0, minimum=1.0, doc="largest growth factor of dt per step"),
        Parameter("min_step", "time", None, minimum=0.0, doc="stop the run if the step falls below this"),
        Parameter("collapse_factor", "number", 1000.0, minimum=1.0,
                  doc="stop the run if the step falls by more than this factor in one step"),
        Parameter("block", "boolean", False,
                  doc="block time steps: each particle in a power-of-two bin of its own step (off: one global step)"),
        Parameter("max_levels", "integer", 12, minimum=1,
                  doc="block steps: number of bins (shortest step = longest / 2**(max_levels - 1)), at most 40"),
        Parameter("limiter_levels", "integer", 2, minimum=1,
                  doc="block steps: largest number of bins between a particle and its neighbours"),
        Parameter("integrator", "choice", "auto", choices=("auto", "leapfrog", "kepler"),
                  doc="leapfrog: straight-line drifts; kepler: drifts along the Kepler orbits about the central sink; "
                      "auto: kepler where there is a central mass, else leapfrog"),
        Parameter("kepler_orbit_fraction", "number", None, minimum=0.0, strict=True,
                  doc="kepler integrator: largest fraction of the orbital period about the central sink per step "
                      "(None: the CentralMass's orbit_fraction)"),
    )

    def __init__(self, **given):
        super().__init__(**given)
        from .core.timebins import MAX_LEVELS

        if self.max_levels > MAX_LEVELS:
            raise ValueError(f"TimeStepping.max_levels must be at most {MAX_LEVELS} (the bins live on a 64-bit "
                             f"integer time line), got {self.max_levels}")
        if self.kepler_orbit_fraction is not None and self.integrator == "leapfrog":
            raise ValueError(f"TimeStepping.kepler_orbit_fraction ({self.kepler_orbit_fraction}) applies to the "
                             f"kepler integrator only, got integrator={self.integrator!r}")
        if self.block and self.fixed_step is not None:
            raise ValueError(f"TimeStepping(block=True) gives each particle its own step and fixed_step "
                             f"({self.fixed_step}) gives all the same one: choose one of them")

    def code(self, units):
        """The settings in code units of ``units``: courant, force, growth, max, fixed, min, collapse (a dict)."""
        to = units.to_code
        return {
            "courant": self.courant,
            "force": self.force,
            "growth": self.growth,
            "max": to(self.max_step, "time", "TimeStepping.max_step") if self.max_step is not None else np.inf,
            "fixed": to(self.fixed_step, "time", "TimeStepping.fixed_step") if self.fixed_step is not None else None,
            "min": to(self.min_step, "time", "TimeStepping.min_step") if self.min_step is not None else 0.0,
            "collapse": self.collapse_factor,
        }
