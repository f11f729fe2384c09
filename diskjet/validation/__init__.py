"""Independent references the code is tested against.

:mod:`~diskjet.validation.riemann` (exact Riemann solver for shock tubes),
:mod:`~diskjet.validation.sedov` (Sedov-Taylor similarity solution),
:mod:`~diskjet.validation.viscous_ring` (Lynden-Bell & Pringle spreading
ring) and :mod:`~diskjet.validation.rebound` (the same gravitating system
integrated with REBOUND).
"""
