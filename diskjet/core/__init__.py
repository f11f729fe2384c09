"""The numerical core: Numba passes on plain float64 arrays in code units.

Nothing here knows about astropy units or files.  The physics pieces
(:mod:`diskjet.physics`) convert every physical input once into code units
and call these passes; each pass loops over particles in compiled code, so
nothing runs at Python level per particle inside the step loop.
"""
