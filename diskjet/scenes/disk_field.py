"""The magnetic field and the charges of the accretion-disk scene, for its two field models.

``field_model = "hourglass"`` (the default): a poloidal hourglass field
anchored in the disk, each line turning at the Keplerian rate of its
footpoint (:class:`~diskjet.HourglassField`), and charges only in the ionised
inner disk (``ionised_radius``), strong enough that the gas is tied to its
lines (``magnetisation`` 100).  The lines lean out of the disk and turn
vertical at ``(1 + poloidal_flare)`` times their footpoint radius: gas lifted
over the lines' barrier is flung out along them, gains energy from the
lines' electric field, and rises as a narrow jet faster than the orbit at
the inner edge.  An optional toroidal part (``toroidal_field_strength``) can
be added.

``field_model = "toroidal"``: the seed proposal's model, a toroidal field
``B_phi = B0 (R0/R) tanh(z / z0)`` alone with every particle charged (``magnetisation`` 2);
sub-Keplerian gas drifts out of the plane on both sides, a bound fountain.
``poloidal_field_strength`` adds an hourglass field to it (the model of
``examples/collimated_jet.toml``).

In both models the field is centred on the star and carried with it
(``field_centre = "central_mass"``): the star is a sink that moves, by the
momentum of the gas it accretes and by the gas's pull, or with the whole
system (``star_velocity``), and the field, anchored in its disk, follows; its
axis stays along z.  ``field_centre = "origin"`` holds the field at the origin
instead (:class:`~diskjet.Lorentz`, ``centre``).

Several parameters have defaults that depend on the model (declared as None);
:func:`model_values` fills them in, and refuses the settings that cannot work.
"""
import astropy.units as u
import numpy as np

from ..parameters import Parameter
from ..physics.fields import HourglassField, ToroidalField, charge_to_mass_for_magnetisation
from ..physics.ionisation import Ionisation

__all__ = ["FIELD_MODELS", "MODEL_DEFAULTS", "PARAMETERS", "model_values", "disk_field", "charge_rule", "ChargeRule",
           "inflow_ionisation"]

#: the field models of the scene
FIELD_MODELS = ("hourglass", "toroidal")

#: the defaults that depend on the field model (values of the parameters declared with default None)
MODEL_DEFAULTS = {
    "hourglass": {"field_strength": "0.5 mG", "magnetisation": 100.0, "gyration_factor": 3.0},
    "toroidal": {"field_strength": "-1 mG", "magnetisation": 2.0, "gyration_factor": 0.3},
}

#: the scene's field parameters
PARAMETERS = (
    Parameter("field_model", "choice", "hourglass", choices=FIELD_MODELS,
              doc="hourglass: a rotating hourglass field anchored in the disk and an ionised inner disk, a "
                  "magnetocentrifugal jet; toroidal: the seed proposal's toroidal field alone, all gas charged, a "
                  "fountain"),
    Parameter("field_strength", "magnetic_field", None,
              doc="the field at R0: B_z in the midplane of the hourglass field, or B0 of the toroidal field above "
                  "the plane (default 0.5 mG and -1 mG; 0 G: no field)"),
    Parameter("field_scale_height", "length", "0.1 AU", minimum=0, strict=True,
              doc="z0 of tanh(z/z0) of a toroidal field"),
    Parameter("toroidal_field_strength", "magnetic_field", "0 G",
              doc="hourglass model: B0 at R0 above the plane of a toroidal part B0 (R0/R) tanh(z/z0) added to it "
                  "(0 G: none)"),
    Parameter("poloidal_field_strength", "magnetic_field", "0 G",
              doc="toroidal model: B_z in the midplane of a rotating hourglass field added to it (0 G: none)"),
    Parameter("poloidal_scale_height", "length", "1 AU", minimum=0, strict=True,
              doc="z0 of the hourglass field: its lines lean out most at 0.66 z0 and are vertical far above"),
    Parameter("poloidal_flare", "number", 1.5, minimum=0.0,
              doc="k: hourglass field lines end at (1 + k) times their footpoint radius"),
    Parameter("poloidal_profile", "choice", "smooth", choices=("sheet", "smooth"),
              doc="hourglass lines cross the disk vertically (smooth) or leave it inclined (sheet)"),
    Parameter("magnetisation", "number", None,
              doc="omega_c / Omega_K at R0 in field_strength (its sign is the sign of q; 0: neutral; default 100 "
                  "for the hourglass model, 2 for the toroidal model)"),
    Parameter("ionised_radius", "length", None, minimum=0,
              doc="only gas within this cylindrical radius of the star at t = 0 is charged, an ionised inner disk "
                  "(default 1.6 inner_radius for the hourglass model, all gas for the toroidal model; 0 AU: all "
                  "gas); the hourglass model's lines are anchored in it, so it must lie in the disk, beyond "
                  "inner_radius and accretion_radius and at most outer_radius"),
    Parameter("field_centre", "choice", "central_mass", choices=("central_mass", "origin"),
              doc="central_mass: the field is centred on the star and moves with it (the electric field of its "
                  "motion included); origin: the field stays at the origin, whatever the star does (its axis is "
                  "along z either way)"),
    Parameter("ionised_inflow", "number", 0.0, minimum=0.0,
              doc="fraction (by particle id, 0 .. 1) of the neutral gas entering ionised_radius after t = 0 that is "
                  "charged there (0: only the gas within it at t = 0 is charged)"),
    Parameter("gyration_factor", "number", None, minimum=0, strict=True,
              doc="C_g of the gyration step dt <= C_g / |omega_c| of the charged gas (default 3 for the hourglass "
                  "model, whose strongly tied gas follows its lines without resolving the gyration; 0.3 for the "
                  "toroidal model, whose drift is then off by C_g^2 / 48 = 0.2%)"),
)

#: the hourglass model's ionised region, in units of the disk's inner radius
IONISED_RADIUS = 1.6


def model_values(values):
    """The scene's validated values with the model-dependent defaults filled in (a new dict).

    Parameters
    ----------
    values : dict
        Validated scene parameters (Quantities for physical kinds).

    Returns
    -------
    dict
        ``values`` with ``field_strength``, ``magnetisation``, ``gyration_factor``
        and ``ionised_radius`` set where they were None.

    Raises
    ------
    ValueError
        If the hourglass model is given a ``poloidal_field_strength`` (its
        hourglass strength is ``field_strength``), the toroidal model a
        ``toroidal_field_strength``, or the ionised region lies inside the
        disk's inner edge or the star's accretion radius (no gas would be
        charged, or only gas the star accretes at once), or, in the hourglass
        model, reaches beyond the disk's outer edge (field lines anchored
        outside the disk, in the infall ring and empty space; ``0 AU``, every
        particle charged, is a setting of its own; with ``initial_conditions``
        the disk is the dump's, and :func:`disk_field` checks that some of its
        gas lies within the ionised radius).
    """
    model = values["field_model"]
    out = dict(values)
    for name, default in MODEL_DEFAULTS[model].items():
        if out[name] is None:
            out[name] = u.Quantity(default) if isinstance(default, str) else default
    if out["ionised_radius"] is None:
        out["ionised_radius"] = IONISED_RADIUS * values["inner_radius"] if model == "hourglass" else 0 * u.AU
    ionised = out["ionised_radius"]
    if ionised.value != 0 and not ionised > values["inner_radius"]:
        raise ValueError(f"accretion_disk.ionised_radius ({ionised}) must lie beyond inner_radius "
                         f"({values['inner_radius']}), or be 0 AU for all gas: inside the disk's inner edge no gas "
                         f"would be charged")
    if ionised.value != 0 and not ionised > values["accretion_radius"]:
        raise ValueError(f"accretion_disk.ionised_radius ({ionised}) must lie beyond accretion_radius "
                         f"({values['accretion_radius']}), or be 0 AU for all gas: the charged gas would be inside "
                         f"the star's accretion radius, and the field's lines anchored in gas the star accretes")
    # a disk whose inner edge is not inside its outer edge is refused for that, by name, when it is built
    if (model == "hourglass" and ionised.value != 0 and ionised > values["outer_radius"]
            and values["inner_radius"] < values["outer_radius"] and values.get("initial_conditions") is None):
        given = "" if values["ionised_radius"] is not None else f": the default, {IONISED_RADIUS} inner_radius"
        raise ValueError(f"accretion_disk.ionised_radius ({ionised}{given}) is beyond outer_radius "
                         f"({values['outer_radius']}): the hourglass field's lines would be anchored outside the "
                         f"disk, in the infall ring and empty space; give an ionised_radius between inner_radius "
                         f"({values['inner_radius']}) and outer_radius, or 0 AU to charge every particle")
    if model == "hourglass" and values["poloidal_field_strength"].value != 0:
        raise ValueError(f"accretion_disk.poloidal_field_strength ({values['poloidal_field_strength']}) adds an "
                         f"hourglass field to field_model = \"toroidal\"; with field_model = \"hourglass\" the "
                         f"hourglass field's strength is field_strength")
    if model == "toroidal" and values["toroidal_field_strength"].value != 0:
        raise ValueError(f"accretion_disk.toroidal_field_strength ({values['toroidal_field_strength']}) adds a "
                         f"toroidal part to field_model = \"hourglass\"; with field_model = \"toroidal\" the "
                         f"toroidal field's strength is field_strength")
    return out


def disk_field(values, units, position, centre=None):
    """The field, the per-particle charges and the gyration factor of the scene.

    Parameters
    ----------
    values : dict
        The scene's parameters with the model defaults filled in (:func:`model_values`).
    units : diskjet.UnitSystem
        Code units.
    position : float64 array (N, 3)
        The particles at t = 0 [code length] (the ionised region is chosen from them).
    centre : float64 array (3,), optional
        The field's centre at t = 0 [code length], from which the ionised
        region's cylindrical radius is measured (the star's position; default
        the origin).

    Raises
    ------
    ValueError
        If no particle lies within a non-zero ``ionised_radius`` (a disk
        read from a Phantom dump, whose hole is wider).

    Returns
    -------
    field : MagneticField or None
        None when the field or the charge is zero.
    charge_to_mass : Quantity [C/kg], shape (N,), or None
    gyration_factor : float
    """
    field, charges = _field_and_charges(values, units)
    if charges is None:
        return None, None, values["gyration_factor"]
    charge = charges(position, centre)
    if charges.ionised_radius > 0 and not np.any(charge != 0.0):
        raise ValueError(f"accretion_disk.ionised_radius ({values['ionised_radius']}): no gas lies within it "
                         f"at t = 0, so none would be charged; give a larger ionised_radius, or 0 AU for all gas")
    return field, charge * (u.C / u.kg), values["gyration_factor"]


def charge_rule(values, units):
    """The scene's charges as a function of position, for gas placed later (a mass supply).

    Parameters
    ----------
    values, units
        As for :func:`disk_field`.

    Returns
    -------
    ChargeRule or None
        ``rule(position) -> q/m`` [C/kg], float64 (k,), of gas at ``position``
        (k, 3) [code length]: the model's q/m within the ionised radius, 0 beyond;
        None when nothing is charged.
    """
    return _field_and_charges(values, units)[1]


def _field_and_charges(values, units):
    """The field (or None) and the charge rule (or None when no gas is charged)."""
    model = values["field_model"]
    strength = values["field_strength"]
    toroidal = poloidal = None

    def toroidal_field(b0):
        return ToroidalField(B0=b0, reference_radius=values["reference_radius"],
                             scale_height=values["field_scale_height"], power_law_index=1.0,
                             inner_radius=values["accretion_radius"])

    def hourglass_field(b0):
        # anchored in the disk: each field line turns with the Keplerian rate of its footpoint
        return HourglassField(B0=b0, scale_height=values["poloidal_scale_height"], flare=values["poloidal_flare"],
                              profile=values["poloidal_profile"], keplerian_mass=values["star_mass"],
                              inner_radius=values["accretion_radius"])

    if model == "toroidal":
        if strength.value != 0:
            toroidal = toroidal_field(strength)
        if values["poloidal_field_strength"].value != 0:
            poloidal = hourglass_field(values["poloidal_field_strength"])
    elif strength.value != 0:
        poloidal = hourglass_field(strength)
        if values["toroidal_field_strength"].value != 0:
            toroidal = toroidal_field(values["toroidal_field_strength"])
    parts = [part for part in (toroidal, poloidal) if part is not None]
    if not parts or values["magnetisation"] == 0:
        return None, None
    # the components are summed toroidal first; the magnetisation is given in the model's own field (the
    # toroidal model's toroidal field when it has one)
    field = sum(parts)
    reference = poloidal if model == "hourglass" else parts[0]
    qm = charge_to_mass_for_magnetisation(values["magnetisation"], values["star_mass"], values["reference_radius"],
                                          reference).to_value(u.C / u.kg)
    return field, ChargeRule(qm, units.to_code(values["ionised_radius"], "length", "ionised_radius"))


class ChargeRule:
    """The scene's charges: ``charge_to_mass`` [C/kg] within the cylindrical ``ionised_radius`` [code length], 0 beyond.

    ``ionised_radius`` 0 charges all gas.  Called with positions (k, 3) [code
    length], it gives the q/m of gas there [C/kg], float64 (k,).
    """

    def __init__(self, charge_to_mass, ionised_radius):
        self.charge_to_mass, self.ionised_radius = charge_to_mass, ionised_radius

    def __call__(self, position, centre=None):
        """q/m [C/kg] of gas at ``position`` (k, 3) [code length], the radius measured from ``centre`` (default 0)."""
        charge = np.full(position.shape[0], self.charge_to_mass)
        if self.ionised_radius > 0:
            x, y = (position[:, 0], position[:, 1]) if centre is None else (position[:, 0] - centre[0],
                                                                            position[:, 1] - centre[1])
            charge[np.hypot(x, y) >= self.ionised_radius] = 0.0
        return charge


def inflow_ionisation(values, units):
    """The :class:`~diskjet.physics.ionisation.Ionisation` of gas entering the ionised radius, or None.

    None when ``ionised_inflow`` is 0 or nothing is charged.

    Raises
    ------
    ValueError
        ``ionised_inflow`` above 1, or given where all gas is charged already (``ionised_radius`` 0).
    """
    fraction = values["ionised_inflow"]
    if fraction == 0:
        return None
    if fraction > 1:
        raise ValueError(f"accretion_disk.ionised_inflow must be a fraction from 0 to 1, got {fraction!r}")
    rule = charge_rule(values, units)
    if rule is None:
        return None
    if rule.ionised_radius == 0:
        raise ValueError(f"accretion_disk.ionised_inflow ({fraction!r}) charges gas that enters ionised_radius; with "
                         f"ionised_radius = 0 AU all gas is charged already: set ionised_inflow = 0")
    return Ionisation(radius=values["ionised_radius"], charge_to_mass=rule.charge_to_mass * (u.C / u.kg),
                      fraction=fraction)
