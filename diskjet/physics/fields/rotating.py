"""Preset fields whose lines rotate about their z axis, with the electric field of ideal MHD that this carries.

The axis is the field's own: through the origin, or through the central sink
with ``Lorentz(centre="central_mass")``, when the lines also move with the
sink (:class:`~diskjet.physics.fields.push.Lorentz`).
"""
import numpy as np

from ...core import lorentz as core_lorentz
from ...parameters import Parameter
from .geometries import CustomField, FieldSum, HourglassField, MagneticField, UniformField

__all__ = ["RotatingField"]


class RotatingField(MagneticField):
    """A preset field whose field lines rotate rigidly about its z axis at ``Omega_F``.

    The rotation adds the electric field of ideal MHD,
    ``E = -(Omega_F z_hat x r) x B``, static for an axisymmetric field; a
    charged particle then feels ``q (v - Omega_F z_hat x r) x B`` (for its
    motion across the field) and gains or loses energy, while ``E - Omega_F
    L_z`` (the Jacobi constant, per unit mass) is conserved.  A toroidal
    part carries no electric field.  A stellar magnetosphere is
    ``RotatingField(DipoleField(...), angular_velocity=...)``.

    Parameters
    ----------
    field : MagneticField
        An axisymmetric preset field (a UniformField only along z; no CustomField).
    angular_velocity : Quantity [frequency]
        ``Omega_F`` (positive: counter-clockwise seen from +z).

    Examples
    --------
    >>> import astropy.units as u, diskjet
    >>> field = diskjet.RotatingField(diskjet.VerticalField(B0=1 * u.mG), angular_velocity=1 / u.yr)
    >>> field.drift_velocity([1, 0, 0] * u.AU, unit=u.AU / u.yr)[1]    # the field line at 1 au moves at 1 au/yr
    <Quantity 1. AU / yr>
    """

    parameters = (Parameter("angular_velocity", "frequency", required=True, doc="Omega_F of the field lines"),)

    def __init__(self, field, **given):
        if not isinstance(field, MagneticField):
            raise TypeError(f"RotatingField.field must be a magnetic field, got {field!r}")
        super().__init__(**given)
        terms = field.terms if isinstance(field, FieldSum) else (field,)
        for term in terms:
            if isinstance(term, CustomField):
                raise TypeError("RotatingField.field cannot include a CustomField (its axisymmetry is not known)")
            if isinstance(term, UniformField) and np.any(term.B[:2].value != 0):
                raise ValueError(f"RotatingField.field: a UniformField rotates only if it lies along z, got "
                                 f"B = {term.B}")
            if isinstance(term, RotatingField) or (isinstance(term, HourglassField)
                                                   and (term.angular_velocity is not None
                                                        or term.keplerian_mass is not None)):
                raise ValueError(f"RotatingField.field rotates already: {term!r}")
        self.field = field

    def _components(self, units):
        kinds, params, _ = self.field.code(units)  # no user functions: refused above
        return list(zip(kinds, params))

    def _rotations(self, units):
        spin = units.to_code(self.angular_velocity, "frequency", "RotatingField.angular_velocity")
        rows = []
        for kind, _ in self._components(units):
            row = np.zeros(core_lorentz.N_ROTATION)
            if kind != core_lorentz.TOROIDAL:
                row[:2] = core_lorentz.ROTATION_RIGID, spin
            rows.append(row)
        return rows

    @property
    def reference_strength(self):
        """The wrapped field's reference strength, Quantity [magnetic field]."""
        return self.field.reference_strength

    def __repr__(self):
        return f"RotatingField({self.field!r}, angular_velocity={self.angular_velocity!r})"

    def to_dict(self):
        """The rotation and the wrapped field (``{"type": ..., parameters ...}``)."""
        out = super().to_dict()
        out["field"] = self.field.typed_dict()
        return out
