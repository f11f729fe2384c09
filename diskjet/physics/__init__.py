"""The pieces a :class:`diskjet.Simulation` is built from, with physical (astropy) parameters.

:mod:`~diskjet.physics.hydro` (equations of state, artificial viscosity and
conductivity), :mod:`~diskjet.physics.boundary` (periodic box, open
boundary), :mod:`~diskjet.physics.gravity` (central mass and sinks, tree
self-gravity) and :mod:`~diskjet.physics.fields` (background magnetic fields
and the Lorentz force on charged particles).  Each piece checks its
Quantities once, converts them to code units and hands float64 arrays to
:mod:`diskjet.core`.
"""
