"""Checks that stop a run with a :class:`~diskjet.SimulationError` before bad values spread.

Every integrator calls :func:`check_finite` after its forces and kicks, and
:func:`check_step` on the step it chose; both cost a few vectorised
reductions per step (block steps: over the particles a substep updated).
"""
import numpy as np

from .core import guards as core_guards
from .errors import SimulationError

#: arrays whose values must stay finite
CHECKED = ("position", "velocity", "acceleration", "internal_energy", "density")


def check_finite(sim, rows=None):
    """Raise SimulationError if a checked array holds a non-finite value (``rows``: only those particles).

    Also stops an adiabatic run whose internal energy went negative.
    """
    s = sim.state
    for name in CHECKED:
        values = s.get(name)
        if values is None:
            continue
        if rows is not None:
            if core_guards.rows_finite(values.reshape(values.shape[0], -1), rows):
                continue
            values = values[rows]
        elif np.isfinite(values).all():
            continue
        bad = ~np.isfinite(values.reshape(values.shape[0], -1)).all(axis=1)
        where = np.nonzero(bad)[0] if rows is None else rows[bad]
        ids = s["ids"][where]
        k = where[0]
        detail = ", ".join(f"{key}={s[key][k]}" for key in ("position", "velocity", "density", "smoothing_length",
                                                          "internal_energy") if key in s)
        cause = ("a negative or zero internal energy or density (too large a step for a strong shock or "
                 "rarefaction)" if name in ("internal_energy", "density") else
                 "an acceleration that diverged (particles on top of each other, or too large a step)")
        raise SimulationError(f"non-finite {name} for {ids.size} particle(s) at t = {sim.time:.6g} "
                              f"(step {sim.steps_taken}); ids {ids[:10].tolist()}; first: {detail} (code units). "
                              f"Likely cause: {cause}.", ids=ids, cause="non-finite")
    energy = s.get("internal_energy")
    if sim.evolves_energy and sim.n and energy.min() < 0.0:
        # P = (gamma - 1) rho u < 0: the run would go on with imaginary sound speeds
        bad = energy < 0.0
        ids = s["ids"][bad]
        k = int(np.argmin(energy))
        raise SimulationError(f"negative internal energy for {ids.size} particle(s) at t = {sim.time:.6g} "
                              f"(step {sim.steps_taken}); ids {ids[:10].tolist()}; lowest: id {s['ids'][k]} at "
                              f"{s['position'][k]} with u = {energy[k]:.4g}, du/dt = {s['du_dt'][k]:.4g}, "
                              f"rho = {s['density'][k]:.4g}, h = {s['smoothing_length'][k]:.4g} (code units). "
                              f"Likely cause: a step too long for the cooling rate of the particle (a fixed step, "
                              f"or a Courant factor above 0.3, at a strong shock or rarefaction).",
                              ids=ids, cause="negative-energy")


def limiting_particle(sim, row):
    """The text naming particle ``row`` and its h, signal speed and acceleration (hydro runs; else "")."""
    s = sim.state
    if sim.hydro is None:
        return ""
    return (f"; the limiting particle is id {s['ids'][row]} at {s['position'][row]} with h = "
            f"{s['smoothing_length'][row]:.4g}, v_sig = {s['vsig_max'][row]:.4g}, |a| = "
            f"{np.linalg.norm(s['acceleration'][row]):.4g} (code units)")


def collapse_error(sim, message, where, ids):
    """The SimulationError of a collapsed time step (``message``: which step fell how far; ``where``: who)."""
    return SimulationError(f"{message} at t = {sim.time:.6g} (step {sim.steps_taken}){where}. Likely cause: a "
                           f"particle pair that came very close, a density spike or an unresolved shock.", ids=ids,
                           cause="timestep-collapse")


def check_step(sim, dt, previous, limiting_row=None):
    """Raise SimulationError if the next step ``dt`` collapsed from ``previous`` (code time).

    Collapsed: below ``TimeStepping.min_step``, a fall by more than
    ``collapse_factor`` in one step, or too small to move the time forward.
    ``limiting_row``: the particle whose criterion set the step, named in the message.
    """
    ts = sim.timestep_code
    if ts["fixed"] is not None:
        return
    collapsed = dt < ts["min"] or dt * ts["collapse"] < previous or sim.time_code + dt == sim.time_code
    if not collapsed:
        return
    ids = np.empty(0, dtype=np.int64)
    where = ""
    if limiting_row is not None:
        ids = sim.state["ids"][[limiting_row]]
        where = limiting_particle(sim, limiting_row)
    raise collapse_error(sim, f"the time step collapsed from {previous:.4g} to {dt:.4g} code times", where, ids)
