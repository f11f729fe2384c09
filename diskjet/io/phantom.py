"""Phantom dumps: a disc from Phantom into diskjet, and a diskjet snapshot back into a dump.

Phantom (Price et al. 2018) keeps its discs as binary dumps: Fortran records
with a tagged header and tagged particle arrays.  :func:`read_phantom` and
:func:`write_phantom` go through `sarracen <https://sarracen.readthedocs.io>`_
(``pip install "diskjet[phantom]"``), which reads and writes that format.

What is read
------------
- the gas (``itype`` 1): positions, velocities, masses, smoothing lengths,
  the internal energy where the dump has one, and the particle ids ``iorig``
  (diskjet ids are ``iorig - 1``);
- the sinks: mass, position, velocity, accretion radius (Phantom's ``h``)
  and softening (Phantom's ``hsoft`` is the kernel's ``h``: the pull is
  Newtonian beyond ``2 hsoft``, which is diskjet's ``softening_length``);
- the equation of state from ``ieos``: 1 (isothermal), 2 (adiabatic), 3 and 6
  (locally isothermal disc, ``c_s = c_s0 r^-q`` with ``c_s0^2 = polyk =
  2/3 RK2`` and ``q = qfacdisc`` in the header);
- the code units ``udist``, ``umass``, ``utime``.

Arrays diskjet does not model (magnetic fields, dust, ...) and other particle
types are dropped with a :class:`PhantomDataDropped` warning that names them;
Phantom's own bookkeeping (``alpha``, ``divv``, ``dt``, ``poten``), which
diskjet recomputes, is dropped silently.

Units and G
-----------
Phantom works in code units with G = 1 and its own value of G
(:data:`PHANTOM_G`, 6.672041e-8 cm^3 g^-1 s^-2, 3.4e-4 below the CODATA value
astropy uses).  A dump whose ``utime`` is ``sqrt(udist^3 / (G umass))`` for
either value is read in diskjet's G = 1 system of length ``udist`` and mass
``umass``, so that its code-unit numbers are diskjet's code-unit numbers, bit
for bit, and a disc Phantom set up in equilibrium stays in it.  (Physical
times and velocities then follow astropy's G: they differ from Phantom's
labels by 1.7e-4.)  Any other ``utime`` is taken as it is, with G in code
units what it then is.  :func:`write_phantom` writes the G = 1 system of the
snapshot's length and mass units, with Phantom's ``utime`` for them.

The locally isothermal sound speed of Phantom's ``ieos = 3`` uses the
spherical radius, diskjet's :class:`~diskjet.LocallyIsothermal` the
cylindrical one: in a disc of aspect ratio ``H/R`` they differ by
``q (z/R)^2 / 2``, 3e-4 at ``z = H`` for ``H/R = 0.05``.
"""
from __future__ import annotations

import json
import math
import os
import tempfile
import warnings
from dataclasses import dataclass
from pathlib import Path

import astropy.units as u
import numpy as np

from .._version import __version__
from ..particles import Particles
from ..physics.gravity import CentralMass, Sink
from ..physics.hydro import Adiabatic, Isothermal, LocallyIsothermal
from ..units import UnitSystem

__all__ = ["PHANTOM_G", "PhantomDataDropped", "PhantomDump", "read_phantom", "write_phantom", "phantom_frames",
           "phantom_units", "infer_eos", "snapshot_quantities", "snapshot_h_fact", "run_overrides"]

#: Phantom's gravitational constant (its ``physcon`` module) [cm^3 g^-1 s^-2]
PHANTOM_G = 6.672041e-8

INSTALL_HINT = 'pip install "diskjet[phantom]"'

#: gas arrays diskjet reads
_READ = {"x", "y", "z", "vx", "vy", "vz", "h", "u", "iorig", "itype", "mass"}
#: gas arrays Phantom keeps for its own stepping, which diskjet recomputes
_RECOMPUTED = {"alpha", "divv", "dt", "dtold", "poten", "curlvx", "curlvy", "curlvz"}
#: sink columns diskjet reads, and the sink bookkeeping it need not carry
_SINK_READ = {"x", "y", "z", "m", "h", "hsoft", "vx", "vy", "vz"}
_SINK_BOOKKEEPING = {"maccreted", "tlast", "mprev", "massenc", "tbirth", "nseed", "sftype", "ieject"}
#: Phantom's particle types (its ``part`` module)
_TYPE_NAMES = {2: "gas (old numbering)", 3: "boundary", 4: "star", 5: "dark matter", 6: "bulge", 7: "dust"}
_EOS_NAMES = {1: "isothermal", 2: "adiabatic", 3: "locally isothermal disc",
              6: "locally isothermal disc about a sink"}
#: kernel support of Phantom's cubic spline in units of h (the sink softening reaches 2 hsoft)
_SUPPORT = 2.0
#: |G - 1| in the dump's code units below which the dump is a G = 1 system
_G_TOLERANCE = 1e-6


class PhantomDataDropped(UserWarning):
    """A Phantom dump holds arrays or particles that diskjet does not model; they were not read."""


def _sarracen():
    try:
        import sarracen
    except ImportError as error:
        raise ImportError(f"Phantom dumps are read and written through sarracen, which cannot be imported "
                          f"({error}); install it with: {INSTALL_HINT}") from error
    return sarracen


@dataclass(frozen=True)
class PhantomDump:
    """The gas, sinks and equation of state of a Phantom dump, with units.

    Attributes
    ----------
    path : Path
        The dump.
    particles : Particles
        The gas: position, velocity, mass, smoothing length (and internal
        energy where the dump has it), ids ``iorig - 1``, stored in :attr:`units`.
    sinks : tuple of Sink
        The sink particles (empty when the dump has none).
    eos : Isothermal, LocallyIsothermal or Adiabatic
        The equation of state of ``ieos``.
    units : UnitSystem
        The dump's code units (see the module notes on G).
    time : Quantity [time]
        The dump's time.
    h_fact : float
        Phantom's ``hfact``: ``h = h_fact (m / rho)^(1/3)`` (the same
        convention as :class:`diskjet.Hydro`).
    header : dict
        Every header entry, as sarracen reads it.
    dropped : tuple of str
        What was not read (arrays, particle types, sink properties), as named
        in the warning.
    """

    path: Path
    particles: Particles
    sinks: tuple
    eos: object
    units: UnitSystem
    time: u.Quantity
    h_fact: float
    header: dict
    dropped: tuple = ()

    @property
    def central_mass(self):
        """A new :class:`~diskjet.CentralMass` of the sinks (one per Simulation), or None without sinks."""
        return CentralMass(sinks=list(self.sinks)) if self.sinks else None

    @property
    def star_mass(self):
        """Total mass of the sinks, Quantity [mass] (0 without sinks)."""
        return sum((sink.mass for sink in self.sinks), 0.0 * self.units.unit("mass")).to(u.solMass)

    @property
    def accretion_radius(self):
        """Accretion radius of the first sink, Quantity [length], or None (no sink or no accretion)."""
        return self.sinks[0].accretion_radius if self.sinks else None

    def gas(self, charge_to_mass=None, units=None):
        """The gas as new :class:`~diskjet.Particles`, optionally charged and in other units.

        Parameters
        ----------
        charge_to_mass : Quantity [C/kg], scalar or (N,), optional
            Charge-to-mass ratio of the gas.
        units : UnitSystem, optional
            Unit system to store the arrays in (default :attr:`units`).

        Returns
        -------
        Particles
        """
        p = self.particles
        return Particles(position=p.position, velocity=p.velocity, mass=p.mass, smoothing_length=p.smoothing_length,
                         internal_energy=p.internal_energy, charge_to_mass=charge_to_mass, ids=p.ids.copy(),
                         units=units if units is not None else self.units)

    def __repr__(self):
        return (f"<PhantomDump {str(self.path)!r}: {self.particles.n} gas particles, {len(self.sinks)} sink(s), "
                f"{type(self.eos).__name__}, {self.units!r}>")


# ------------------------------------------------------------------ reading
def _dump_units(header, where):
    missing = [key for key in ("udist", "umass", "utime") if key not in header]
    if missing:
        raise ValueError(f"{where} has no units: its header lacks {', '.join(missing)}; pass "
                         f"read_phantom(path, units=diskjet.UnitSystem(...)) to say what its code units are")
    udist, umass, utime = (float(header[key]) for key in ("udist", "umass", "utime"))
    if not all(math.isfinite(v) and v > 0 for v in (udist, umass, utime)):
        raise ValueError(f"{where} has no valid units: udist = {udist}, umass = {umass}, utime = {utime} "
                         f"(expected finite positive cgs values)")
    if udist == umass == utime == 1.0:
        raise ValueError(f"{where} has no units: udist = umass = utime = 1, what Phantom writes when a set-up "
                         f"sets none; pass read_phantom(path, units=diskjet.UnitSystem(...)) to say what its code "
                         f"units are")
    for g in (PHANTOM_G, _astropy_g_cgs()):
        if abs(g * umass * utime ** 2 / udist ** 3 - 1.0) < _G_TOLERANCE:
            return UnitSystem(length=udist * u.cm, mass=umass * u.g)
    return UnitSystem(length=udist * u.cm, mass=umass * u.g, time=utime * u.s)


def _astropy_g_cgs():
    import astropy.constants as const

    return float(const.G.cgs.value)


def _select_gas(frame, header, where, dropped):
    if "itype" not in frame.columns:
        return frame
    itype = frame["itype"].to_numpy()
    for kind, count in zip(*np.unique(itype[itype != 1], return_counts=True)):
        name = _TYPE_NAMES.get(int(kind), "dust" if int(kind) >= int(header.get("idust", 7)) else "unknown")
        dropped.append(f"{count} {name} particles (itype {int(kind)})")
    gas = frame[itype == 1]
    if len(gas) == 0:
        raise ValueError(f"{where} holds no gas particles (itype 1)")
    return gas


def _eos(header, units, gas_columns, where, dropped):
    if "ieos" not in header:
        raise ValueError(f"{where} has no equation of state: its header lacks ieos")
    ieos = int(header["ieos"])
    V = units.unit("velocity")
    if ieos == 2:
        if "u" not in gas_columns:
            raise ValueError(f"{where}: ieos = 2 (adiabatic) but the dump has no internal energy array u")
        return Adiabatic(gamma=float(header.get("gamma", 5.0 / 3.0)))
    if ieos not in (1, 3, 6):
        raise ValueError(f"{where}: ieos = {ieos} is not an equation of state diskjet has; it reads "
                         + ", ".join(f"{k} ({name})" for k, name in _EOS_NAMES.items()))
    if "RK2" not in header:
        raise ValueError(f"{where}: ieos = {ieos} ({_EOS_NAMES[ieos]}) needs the sound speed, but the header "
                         f"lacks RK2 (= 3/2 polyk)")
    polyk = float(header["RK2"]) / 1.5
    if not polyk > 0:
        raise ValueError(f"{where}: the sound speed of ieos = {ieos} is zero (RK2 = {header['RK2']})")
    if float(header.get("cs_min", 0.0)) > 0:
        dropped.append(f"the sound-speed floor cs_min = {float(header['cs_min'])}")
    if ieos == 1:
        return Isothermal(sound_speed=math.sqrt(polyk) * V)
    # c_s = sqrt(polyk) r^-q: the sound speed at one code length
    return LocallyIsothermal(sound_speed=math.sqrt(polyk) * V, reference_radius=1.0 * units.unit("length"),
                             power_law_index=float(header.get("qfacdisc", 0.0)))


def _sinks(frame, units, where, dropped):
    if frame is None or len(frame) == 0:
        return ()
    L, V, M = units.unit("length"), units.unit("velocity"), units.unit("mass")
    ignored = sorted(name for name in frame.columns if name not in _SINK_READ | _SINK_BOOKKEEPING
                     and np.any(frame[name].to_numpy() != 0))
    if ignored:
        dropped.append("sink " + ", ".join(ignored))
    sinks = []
    for k, row in enumerate(frame.itertuples(index=False)):
        row = row._asdict()
        vel = [row.get(name, 0.0) for name in ("vx", "vy", "vz")]
        try:
            sinks.append(Sink(mass=float(row["m"]) * M, position=[row["x"], row["y"], row["z"]] * L,
                              velocity=vel * V,
                              accretion_radius=float(row["h"]) * L if row.get("h", 0.0) > 0 else None,
                              softening_length=(_SUPPORT * float(row["hsoft"]) * L if row.get("hsoft", 0.0) > 0
                                                else None)))
        except ValueError as error:
            raise ValueError(f"{where}: sink {k + 1}: {error}") from error
    return tuple(sinks)


def _warn_dropped(where, dropped):
    if dropped:
        warnings.warn(f"{where}: diskjet does not model, and did not read: {'; '.join(dropped)}",
                      PhantomDataDropped, stacklevel=3)


def read_phantom(path, units=None):
    """Read the gas, sinks and equation of state of a Phantom dump.

    Parameters
    ----------
    path : str or Path
        A Phantom dump (the standard tagged binary format).
    units : UnitSystem, optional
        The dump's code units, for a dump that has none in its header
        (default: from ``udist``, ``umass``, ``utime``; see the module notes).

    Returns
    -------
    PhantomDump

    Raises
    ------
    FileNotFoundError
        ``path`` does not exist.
    ValueError
        ``path`` is not a Phantom dump, has no units (and none were given),
        no gas, or an equation of state diskjet does not have; the message
        names the file.
    ImportError
        sarracen is not installed (``pip install "diskjet[phantom]"``).

    Warns
    -----
    PhantomDataDropped
        The dump holds arrays, particle types or sink properties diskjet does
        not model (magnetic fields, dust ...); the warning names them.

    Examples
    --------
    >>> dump = read_phantom("tests/data/phantom/disc_ic_1e4")    # doctest: +SKIP
    >>> dump.particles.n, dump.star_mass                         # doctest: +SKIP
    (10000, <Quantity 1.00036 solMass>)
    """
    path = Path(path)
    where = f"Phantom dump {str(path)!r}"
    if not path.is_file():
        raise FileNotFoundError(f"{where} does not exist" if not path.exists() else f"{where} is not a file")
    sarracen = _sarracen()
    try:
        frames = sarracen.read_phantom(str(path), separate_types="sinks")
    except OSError:
        raise
    except Exception as error:  # sarracen reports a foreign file as whatever its parser trips on
        raise ValueError(f"{str(path)!r} is not a Phantom dump: sarracen cannot read it "
                         f"({type(error).__name__}: {error})") from None
    gas, sink_frame = (frames[0], frames[1]) if isinstance(frames, list) else (frames, None)
    header = dict(gas.params)
    dump_units = units if units is not None else _dump_units(header, where)
    if not isinstance(dump_units, UnitSystem):
        raise TypeError(f"read_phantom: units must be a diskjet.UnitSystem, got {units!r}")
    dropped = []
    gas = _select_gas(gas, header, where, dropped)
    unknown = sorted(str(c) for c in gas.columns if c not in _READ | _RECOMPUTED)
    if unknown:
        dropped.append("gas arrays " + ", ".join(unknown))
    eos = _eos(header, dump_units, gas.columns, where, dropped)
    sinks = _sinks(sink_frame, dump_units, where, dropped)
    L, V, M = (dump_units.unit(kind) for kind in ("length", "velocity", "mass"))
    column = {name: gas[name].to_numpy(dtype=np.float64) for name in gas.columns
              if name in _READ - {"iorig", "itype"}}
    mass = column["mass"] if "mass" in column else float(header.get("mass", header.get("massoftype")))
    ids = None
    if "iorig" in gas.columns:
        iorig = gas["iorig"].to_numpy().astype(np.int64)
        if iorig.min() >= 1 and np.unique(iorig).size == iorig.size:
            ids = iorig - 1
    position = np.column_stack([column["x"], column["y"], column["z"]])
    velocity = np.column_stack([column.get(name, np.zeros(len(gas))) for name in ("vx", "vy", "vz")])
    try:
        particles = Particles(position=position * L, velocity=velocity * V, mass=mass * M,
                              smoothing_length=column["h"] * L if "h" in column else None,
                              internal_energy=(column["u"] * dump_units.unit("specific_energy") if "u" in column
                                               else None),
                              ids=ids, units=dump_units)
    except ValueError as error:
        raise ValueError(f"{where}: {error}") from error
    _warn_dropped(where, dropped)
    return PhantomDump(path=path, particles=particles, sinks=sinks, eos=eos, units=dump_units,
                       time=float(header.get("time", 0.0)) * dump_units.unit("time"),
                       h_fact=float(header.get("hfact", 1.2)), header=header, dropped=tuple(dropped))


# ------------------------------------------------------------------ writing
def phantom_units(units):
    """The header units (``udist``, ``umass``, ``utime``, ``umagfd``, cgs floats) of the G = 1 system of ``units``.

    ``utime`` follows from Phantom's G (:data:`PHANTOM_G`), ``umagfd`` is
    Phantom's Gaussian field unit ``sqrt(4 pi umass / udist) / utime``.

    Parameters
    ----------
    units : UnitSystem

    Returns
    -------
    dict of str to numpy.float64
    """
    udist = float(units.length.to_value(u.cm))
    umass = float(units.mass.to_value(u.g))
    utime = math.sqrt(udist ** 3 / (PHANTOM_G * umass))
    return {"udist": np.float64(udist), "umass": np.float64(umass), "utime": np.float64(utime),
            "umagfd": np.float64(math.sqrt(4.0 * math.pi * umass / udist) / utime)}


def _eos_header(eos, units):
    """ieos and its header entries for an EOS piece (in the code units of ``units``)."""
    if isinstance(eos, Isothermal):
        c = units.to_code(eos.sound_speed, "velocity", "Isothermal.sound_speed")
        return {"ieos": np.int32(1), "gamma": np.float64(1.0), "RK2": np.float64(1.5 * c * c)}
    if isinstance(eos, LocallyIsothermal):
        c0 = units.to_code(eos.sound_speed, "velocity", "LocallyIsothermal.sound_speed")
        r0 = units.to_code(eos.reference_radius, "length", "LocallyIsothermal.reference_radius")
        q = float(eos.power_law_index)
        c1 = c0 * r0 ** q  # Phantom's c_s0 is the sound speed at one code length
        return {"ieos": np.int32(3), "gamma": np.float64(1.0), "RK2": np.float64(1.5 * c1 * c1),
                "qfacdisc": np.float64(q), "cs_min": np.float64(0.0)}
    if isinstance(eos, Adiabatic):
        return {"ieos": np.int32(2), "gamma": np.float64(eos.gamma)}
    raise ValueError(f"a Phantom dump can hold isothermal, locally isothermal or adiabatic gas; the equation of "
                     f"state is {type(eos).__name__}")


#: relative tolerance of :func:`infer_eos` on values of double precision, and its factor on a coarser precision
EOS_TOLERANCE, EOS_PRECISION_FACTOR = 1e-9, 16.0


def infer_eos(position, density, pressure, units, internal_energy=None, precision=0.0):
    """The equation of state a snapshot's pressure and density follow, or None.

    ``P / rho = c_s^2`` the same everywhere: :class:`~diskjet.Isothermal`; a
    power law of the cylindrical radius about the origin:
    :class:`~diskjet.LocallyIsothermal` (with ``reference_radius`` one code
    length); ``P / (rho u)`` the same everywhere: :class:`~diskjet.Adiabatic`.
    Each must hold for every particle to 1e-9, or to 16 times ``precision``
    where that is larger (values rounded to float32 in a snapshot file carry
    relative errors up to 6e-8 each).

    Parameters
    ----------
    position : ndarray (N, 3)
    density, pressure : ndarray (N,)
    units : UnitSystem
        The code units of the arrays.
    internal_energy : ndarray (N,), optional
    precision : float
        Relative precision the values were stored with (``numpy.finfo(numpy.float32).eps``
        for the float32 variables of a snapshot; see ``snapshot_quantities``'s ``"precision"``).

    Returns
    -------
    Isothermal, LocallyIsothermal, Adiabatic or None
    """
    V = units.unit("velocity")
    tolerance = max(EOS_TOLERANCE, EOS_PRECISION_FACTOR * float(precision))
    cs2 = pressure / density
    if np.all(cs2 > 0):
        if np.ptp(cs2) <= tolerance * cs2.max():
            return Isothermal(sound_speed=float(np.sqrt(np.mean(cs2))) * V)
        radius = np.hypot(position[:, 0], position[:, 1])
        if np.all(radius > 0):
            slope, intercept = np.polyfit(np.log(radius), 0.5 * np.log(cs2), 1)
            model = np.exp(intercept + slope * np.log(radius))
            if np.max(np.abs(np.sqrt(cs2) / model - 1.0)) < tolerance:
                return LocallyIsothermal(sound_speed=float(np.exp(intercept)) * V,
                                         reference_radius=1.0 * units.unit("length"), power_law_index=-float(slope))
    if internal_energy is not None and np.all(internal_energy > 0):
        ratio = pressure / (density * internal_energy)
        if np.ptp(ratio) <= tolerance * abs(ratio.max()):
            return Adiabatic(gamma=float(1.0 + np.mean(ratio)))
    return None


def _sink_arrays(sinks, units):
    """(S,) and (S, 3) arrays of the sinks in the code units of ``units``."""
    if sinks is None:
        return None
    if isinstance(sinks, CentralMass):
        sinks = sinks.sinks
    if isinstance(sinks, Sink):
        sinks = [sinks]
    to = units.to_code
    out = {name: [] for name in ("m", "pos", "vel", "h", "hsoft", "spin", "maccreted")}
    if hasattr(sinks, "accreted_mass"):  # the live sinks of a Simulation (a SinkView)
        out["m"] = to(sinks.mass, "mass", "sink mass")
        out["pos"] = to(sinks.position, "length", "sink position")
        out["vel"] = to(sinks.velocity, "velocity", "sink velocity")
        out["h"] = to(sinks.accretion_radius, "length", "sink accretion radius")
        out["hsoft"] = to(sinks.softening_length, "length", "sink softening length") / _SUPPORT
        out["spin"] = to(sinks.spin, "angular_momentum", "sink spin")
        out["maccreted"] = to(sinks.accreted_mass, "mass", "sink accreted mass")
        return {k: np.atleast_1d(np.asarray(v, dtype=np.float64)) for k, v in out.items()}
    for k, sink in enumerate(sinks):
        if not isinstance(sink, Sink):
            raise TypeError(f"write_phantom: sinks[{k}] must be a diskjet.Sink, got {sink!r}")
        zero3 = np.zeros(3)
        out["m"].append(to(sink.mass, "mass", f"sinks[{k}].mass"))
        out["pos"].append(to(sink.position, "length", f"sinks[{k}].position") if sink.position is not None
                          else zero3)
        out["vel"].append(to(sink.velocity, "velocity", f"sinks[{k}].velocity") if sink.velocity is not None
                          else zero3)
        out["h"].append(to(sink.accretion_radius, "length", f"sinks[{k}].accretion_radius")
                        if sink.accretion_radius is not None else 0.0)
        out["hsoft"].append(to(sink.softening_length, "length", f"sinks[{k}].softening_length") / _SUPPORT
                            if sink.softening_length is not None else 0.0)
        out["spin"].append(zero3)
        out["maccreted"].append(0.0)
    return {k: np.asarray(v, dtype=np.float64) for k, v in out.items()}


def phantom_frames(gas, units, eos=None, h_fact=1.2, time=0.0, sinks=None):
    """Sarracen data frames of the gas and sinks of a snapshot, as :func:`write_phantom` writes them.

    Parameters
    ----------
    gas : dict
        Code-unit arrays of ``units``: ``position`` (N, 3), ``velocity``
        (N, 3), ``mass`` (N,) all equal, ``smoothing_length`` (N,), optional
        ``internal_energy`` (N,), ``density`` (N,) and ``ids`` (N,).
    units : UnitSystem
        A G = 1 system (``units.G == 1``): the dump's code units.
    eos : Isothermal, LocallyIsothermal, Adiabatic or None
        Equation of state (None: no ``ieos`` in the header).
    h_fact : float
        ``h = h_fact (m / rho)^(1/3)``.
    time : float
        Code time.
    sinks : dict or None
        The sinks as from a Simulation, a CentralMass or a list of Sink
        (see :func:`write_phantom`), already in code units of ``units``.

    Returns
    -------
    (SarracenDataFrame, SarracenDataFrame or None)
        The gas, with its header in ``params``, and the sinks.
    """
    sarracen = _sarracen()
    mass = np.asarray(gas["mass"], dtype=np.float64)
    if mass.size == 0:
        raise ValueError("write_phantom: the snapshot holds no gas particles")
    if not np.all(mass == mass[0]):
        raise ValueError(f"a Phantom dump gives all gas particles one mass (massoftype); this snapshot's masses "
                         f"range from {float(mass.min())!r} to {float(mass.max())!r} (code units)")
    if not units.G == 1.0:
        raise ValueError(f"Phantom's code units have G = 1; these have G = {units.G!r}")
    pos, vel = gas["position"], gas["velocity"]
    columns = {"x": pos[:, 0], "y": pos[:, 1], "z": pos[:, 2], "h": gas["smoothing_length"],
               "vx": vel[:, 0], "vy": vel[:, 1], "vz": vel[:, 2]}
    if gas.get("internal_energy") is not None and isinstance(eos, Adiabatic):
        columns["u"] = gas["internal_energy"]
    columns = {k: np.ascontiguousarray(v, dtype=np.float64) for k, v in columns.items()}
    if gas.get("density") is not None:
        columns["rho"] = np.ascontiguousarray(gas["density"], dtype=np.float64)
    ids = gas.get("ids")
    columns["iorig"] = (np.asarray(ids, dtype=np.int64) + 1 if ids is not None
                        else np.arange(1, mass.size + 1, dtype=np.int64))
    n_sinks = 0 if sinks is None else int(sinks["m"].size)
    params = {"file_identifier": f"FT:Phantom:diskjet {__version__}", "nblocks": np.int32(1),
              "nptmass": np.int32(n_sinks), "iexternalforce": np.int32(0), "isink": np.int32(0),
              "massoftype": np.float64(mass[0]), "mass": np.float64(mass[0]), "hfact": np.float64(h_fact),
              "time": np.float64(time), **phantom_units(units)}
    if eos is not None:
        params.update(_eos_header(eos, units))
    frame = sarracen.SarracenDataFrame(columns, params=params)
    sink_frame = None
    if n_sinks:
        s = sinks
        sink_columns = {"x": s["pos"][:, 0], "y": s["pos"][:, 1], "z": s["pos"][:, 2], "m": s["m"], "h": s["h"],
                        "hsoft": s["hsoft"], "maccreted": s["maccreted"], "spinx": s["spin"][:, 0],
                        "spiny": s["spin"][:, 1], "spinz": s["spin"][:, 2], "vx": s["vel"][:, 0],
                        "vy": s["vel"][:, 1], "vz": s["vel"][:, 2]}
        sink_frame = sarracen.SarracenDataFrame({k: np.array(v, dtype=np.float64) for k, v in sink_columns.items()},
                                                params={k: v for k, v in params.items() if k != "mass"})
    return frame, sink_frame


def _from_simulation(sim, units):
    """Gas arrays, EOS, h_fact, time and sinks of a Simulation, in the code units of ``units``."""
    sim.initialise()  # densities and smoothing lengths exist from then on
    state = sim.state
    same = units is sim.units

    def code(name, kind):
        values = state[name]
        return values if same else units.to_code(sim.units.to_physical(values, kind), kind, name)

    gas = {"position": code("position", "length"), "velocity": code("velocity", "velocity"),
           "mass": code("mass", "mass"), "smoothing_length": code("smoothing_length", "length"),
           "density": code("density", "density"), "ids": state["ids"]}
    if "internal_energy" in state:
        gas["internal_energy"] = code("internal_energy", "specific_energy")
    if sim.hydro is None:
        raise ValueError("write_phantom: the Simulation has no gas (hydro=None); a Phantom dump holds SPH gas")
    central = sim.central_mass
    return gas, sim.hydro.eos, sim.hydro.h_fact, sim.time, (central.sinks if central is not None else None)


def snapshot_quantities(source, snapshot=-1):
    """One snapshot of a snapshot file, run directory or :func:`~diskjet.open_snapshots` Dataset.

    Parameters
    ----------
    source : str, Path or xarray.Dataset
        ``snapshots.nc``, a run directory holding it, or the Dataset.
    snapshot : int
        Snapshot index (negative from the end).

    Returns
    -------
    dict
        ``name -> Quantity`` of the particles present in that snapshot (rows
        in particle-id order), ``"id"`` (int array), ``"time"`` and
        ``"precision"``: the relative precision of the file's float variables
        (the machine epsilon of their type: 1.2e-7 for float32).
    """
    from .snapshots import open_snapshots, quantity

    if isinstance(source, (str, os.PathLike)):
        path = Path(source)
        source = open_snapshots(path / "snapshots.nc" if path.is_dir() else path)
    if isinstance(snapshot, bool) or not isinstance(snapshot, (int, np.integer)):
        raise TypeError(f"snapshot must be an int, got {type(snapshot).__name__}")
    n = source.sizes.get("snapshot", 0)
    if not -n <= int(snapshot) < n:
        raise IndexError(f"snapshot {snapshot} out of range: the file holds {n} snapshots")
    snap = source.isel(snapshot=int(snapshot))
    if "position" not in snap:
        raise ValueError("this Dataset holds no particle positions: expected a snapshot file (snapshots.nc)")
    present = np.isfinite(snap["position"].values).all(axis=1)
    out = {}
    for name, var in snap.data_vars.items():
        if var.dims[:1] != ("particle",) or "units" not in var.attrs:
            continue
        values = quantity(var)
        out[name] = values[present]
    out["id"] = (np.asarray(snap["id"].values)[present] if "id" in snap else
                 np.asarray(snap["particle"].values)[present]).astype(np.int64)
    out["time"] = quantity(snap["time"])
    out["precision"] = max((float(np.finfo(var.dtype).eps) for var in snap.data_vars.values()
                            if var.dims[:1] == ("particle",) and var.dtype.kind == "f"), default=0.0)
    return out


def _from_snapshot(source, snapshot, units, eos):
    snap = snapshot_quantities(source, snapshot)
    if units is None:
        units = UnitSystem(length=snap["position"].unit, mass=snap["mass"].unit)
    to = units.to_code
    gas = {"position": to(snap["position"], "length", "position"), "velocity": to(snap["velocity"], "velocity",
                                                                                  "velocity"),
           "mass": to(snap["mass"], "mass", "mass"), "ids": snap["id"]}
    for name, kind in (("smoothing_length", "length"), ("density", "density"), ("pressure", "pressure"),
                       ("internal_energy", "specific_energy")):
        gas[name] = to(snap[name], kind, name) if name in snap else None
    if gas["smoothing_length"] is None:
        raise ValueError("write_phantom: the snapshot has no smoothing lengths")
    if eos is None and gas["density"] is not None and gas["pressure"] is not None:
        eos = infer_eos(gas["position"], gas["density"], gas["pressure"], units, gas["internal_energy"],
                        precision=snap["precision"])
    if eos is None:
        raise ValueError("write_phantom: the snapshot's pressure and density follow none of the equations of state "
                         "a Phantom dump holds (isothermal, locally isothermal, adiabatic); pass eos=...")
    h_fact = snapshot_h_fact(gas["smoothing_length"], gas["mass"], gas["density"])
    return gas, eos, h_fact, snap["time"], units


def snapshot_h_fact(smoothing_length, mass, density, default=1.2):
    """The ``h_fact`` of ``h = h_fact (m / rho)^(1/3)`` that a snapshot's arrays satisfy (median; any units).

    Parameters
    ----------
    smoothing_length, mass, density : ndarray (N,)
        In one system of code units (density may be None: ``default``).
    default : float

    Returns
    -------
    float
    """
    if density is None or not np.all(np.asarray(density) > 0):
        return default
    return float(np.median(smoothing_length * np.cbrt(density / mass)))


def write_phantom(path, source, snapshot=-1, sinks=None, units=None, eos=None, overwrite=False):
    """Write a diskjet snapshot as a Phantom dump (read back by sarracen and Phantom).

    Parameters
    ----------
    path : str or Path
        The dump to write.
    source : Simulation, str, Path or xarray.Dataset
        A Simulation (its current state), or a snapshot file (``snapshots.nc``,
        a run directory, or the Dataset of :func:`~diskjet.open_snapshots`).
    snapshot : int
        Which snapshot of a snapshot file (default the last).
    sinks : CentralMass, sequence of Sink, or None
        The sinks to write (default: a Simulation's own; a snapshot file holds
        none, so give them here).
    units : UnitSystem, optional
        The dump's length and mass units (G = 1 in them); default: the
        Simulation's, or au and solar masses for a snapshot in those units.
        A Simulation whose units are G = 1 ones is written bit for bit.
    eos : Isothermal, LocallyIsothermal or Adiabatic, optional
        Default: the Simulation's, or the one a snapshot's pressure and density
        follow (:func:`infer_eos`).
    overwrite : bool
        Replace an existing file.

    Returns
    -------
    Path
        The dump written.

    Raises
    ------
    FileExistsError
        ``path`` exists and ``overwrite`` is False.
    ValueError
        Unequal gas masses (Phantom has one mass per type), no gas or no
        smoothing lengths, an equation of state Phantom dumps cannot hold.
        Nothing is written in any failure: the dump is written to a
        temporary file beside ``path`` and renamed.
    ImportError
        sarracen is not installed (``pip install "diskjet[phantom]"``).
    """
    path = Path(path)
    if path.exists() and not overwrite:
        raise FileExistsError(f"{str(path)!r} exists; pass overwrite=True to replace it")
    if path.is_dir():
        raise IsADirectoryError(f"{str(path)!r} is a directory; give the name of the dump to write")
    if not path.parent.is_dir():
        raise FileNotFoundError(f"cannot write {str(path)!r}: the folder {str(path.parent)!r} does not exist")
    if units is not None and not isinstance(units, UnitSystem):
        raise TypeError(f"write_phantom: units must be a diskjet.UnitSystem, got {units!r}")
    if hasattr(source, "state") and hasattr(source, "units"):
        target = units if units is not None else source.units
        if not target.G == 1.0:
            target = UnitSystem(length=target.length, mass=target.mass)
        gas, sim_eos, h_fact, time, own_sinks = _from_simulation(source, target)
        eos = eos if eos is not None else sim_eos
        sinks = own_sinks if sinks is None else sinks
    else:
        target = None if units is None else UnitSystem(length=units.length, mass=units.mass)
        gas, eos, h_fact, time, target = _from_snapshot(source, snapshot, target, eos)
        if sinks is None:
            warnings.warn("a snapshot file holds no sinks: the dump has gas only (pass sinks=[diskjet.Sink(...)] "
                          "or the run's CentralMass)", UserWarning, stacklevel=2)
    sink_arrays = _sink_arrays(sinks, target)
    frame, sink_frame = phantom_frames({k: v for k, v in gas.items() if k != "density"}, target, eos=eos,
                                       h_fact=h_fact, time=target.to_code(time, "time", "time"), sinks=sink_arrays)
    sarracen = _sarracen()
    handle, temporary = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".part")
    os.close(handle)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)  # sarracen's notes on header keys Phantom defaults
            sarracen.write_phantom(temporary, frame, sink_frame)
        os.replace(temporary, path)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise
    return path


# ------------------------------------------------------------------ runs
def run_overrides(path):
    """``--set`` strings that start an ``accretion_disk`` run from a dump (``diskjet run --from-phantom``).

    ``initial_conditions`` (the absolute path), and the radii the dump's gas
    spans: ``inner_radius`` and ``outer_radius`` (the innermost and outermost
    cylindrical radius: the diagnostics' surface-density bins) and
    ``escape_radius`` (twice the farthest particle's distance from the origin).

    Parameters
    ----------
    path : str or Path
        A Phantom dump.

    Returns
    -------
    list of str
    """
    path = Path(path).resolve()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PhantomDataDropped)  # the run reads it again and warns then
        dump = read_phantom(path)
    pos = dump.particles.position.to_value(u.AU)
    radius = np.hypot(pos[:, 0], pos[:, 1])
    distance = np.linalg.norm(pos, axis=1)
    return [f"initial_conditions={json.dumps(str(path), ensure_ascii=False)}",
            f'inner_radius="{float(radius.min())!r} AU"', f'outer_radius="{float(radius.max())!r} AU"',
            f'escape_radius="{2.0 * float(distance.max())!r} AU"']
