"""Background magnetic fields, charged particles and the Lorentz push.

The field is prescribed (pseudo-MHD): it acts on charged particles through
``a = (q/m) v x B`` and is not evolved.  Field objects carry astropy
Quantities and compose with ``+``::

    >>> import astropy.units as u, diskjet
    >>> field = (diskjet.ToroidalField(B0=1 * u.mG, reference_radius=1 * u.AU, scale_height=0.05 * u.AU)
    ...          + diskjet.VerticalField(B0=0.1 * u.mG))
    >>> field.evaluate([1.0, 0.0, 1.0] * u.AU).round(6)
    <Quantity [0.    , 0.001 , 0.0001] G>

Any field object can be passed as ``Simulation(field=...)``: it then pushes
the charged particles with the default settings of :class:`Lorentz`, which
can be given explicitly to change them (``field=Lorentz(field, gyration_factor=0.05)``).

Every field is written centred on the origin with its symmetry axis along z.
Cylindrical radius ``R = sqrt(x^2 + y^2)``, spherical radius ``r = |x|``,
azimuthal unit vector ``phi_hat = (-y, x, 0)/R``, measured from the field's
centre.  ``Lorentz(field, centre="central_mass")`` carries the field with the
central sink wherever it moves (its axis stays along z), with the electric
field ``E = -(v_* + Omega_F z_hat x (r - r_*)) x B`` of lines frozen to a star
moving at ``v_*``; the default, ``centre="origin"``, keeps it at the origin.

The field geometries are in :mod:`~diskjet.physics.fields.geometries` (rotating
field lines in :mod:`~diskjet.physics.fields.rotating`), the push in
:mod:`~diskjet.physics.fields.push` and the charges in
:mod:`~diskjet.physics.fields.charges`; this package gives all their names.
"""
from .charges import charge_to_mass_by_region, charge_to_mass_for_magnetisation
from .geometries import (CustomField, DipoleField, FieldSum, HelicalField, HourglassField, MagneticField,
                         SplitMonopoleField, ToroidalField, UniformField, VerticalField)
from .push import DEFAULT_GYRATION_FACTOR, FieldPiece, Lorentz
from .rotating import RotatingField

__all__ = [
    "MagneticField", "UniformField", "ToroidalField", "VerticalField", "DipoleField", "SplitMonopoleField",
    "HelicalField", "HourglassField", "RotatingField", "FieldSum", "CustomField", "FieldPiece", "Lorentz",
    "charge_to_mass_for_magnetisation", "charge_to_mass_by_region", "DEFAULT_GYRATION_FACTOR",
]
