"""Scene registry and scene files.

A scene is initial conditions plus physics: a function that takes validated
parameters and a UnitSystem and returns a :class:`diskjet.Simulation`.  Scenes
declare their parameters (with physical types and defaults) so that scene
files are validated, ``diskjet scenes`` lists them, and the reference docs are
generated from the same declarations.

A scene file is TOML; quantities are strings::

    scene = "shock_tube"
    title = "Sod problem"            # optional

    [units]                          # optional: the scene's default code units otherwise
    length = "1 cm"
    mass = "1 g"
    time = "1 s"                     # omit for G = 1

    [parameters]                     # the scene's own parameters
    left_density = "1 g/cm3"

    [run]                            # how long and how often to write
    t_end = "0.2 s"
    n_snapshots = 10

A scene may register named *variants*: parameter and ``[run]`` settings that
set up a run of another kind (``variant = "long"`` in a file,
``diskjet run --variant long``, ``make_scene(name, variant="long")``).  A
variant's settings come first; the file's own tables and ``--set`` come after
and win.
"""
import difflib
import tomllib
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import astropy.units as u
import numpy as np

from ..parameters import Parameter, quantity_text, resolve
from ..timestepping import TimeStepping
from ..units import UnitSystem
from .toml import document_to_toml

#: parameters of the [run] table, common to every scene: how long, how often to write, the time-step
#: control (the parameters of :class:`diskjet.TimeStepping`, under their own names) and the threads
RUN_PARAMETERS = (
    Parameter("t_end", "time", None, minimum=0, strict=True, doc="simulated time to reach (scene default if omitted)"),
    Parameter("n_snapshots", "integer", 10, minimum=1, doc="number of snapshot intervals (snapshots at t=0 and "
                                                            "n_snapshots equally spaced times)"),
    *TimeStepping.parameters,
    Parameter("threads", "integer", None, minimum=1, doc="Numba threads (default: all cores)"),
    Parameter("diagnostics_per_snapshot", "integer", 5, minimum=1,
              doc="rows of the diagnostics time series per snapshot interval (scenes with diagnostics)"),
)

#: former names of [run] keys -> the names of the TimeStepping parameters they set (still read, with a warning)
RENAMED_RUN_KEYS = {"force_factor": "force", "block_steps": "block"}


def run_key(name, where="[run]"):
    """The name of a ``[run]`` key now: ``name`` itself, or the new name of a former one (with a FutureWarning).

    Parameters
    ----------
    name : str
        A key of the ``[run]`` table as given.
    where : str
        Where it was given, for the warning (``"scene file disk.toml [run]"``, ``"--set"``).

    Returns
    -------
    str
    """
    new = RENAMED_RUN_KEYS.get(name)
    if new is None:
        return name
    warnings.warn(f"{where}: {name} is now called {new} (the name of the TimeStepping parameter); write "
                  f"{new} = ... instead", FutureWarning, stacklevel=3)
    return new


def _current_run_table(table, where):
    """The ``[run]`` table with former key names replaced by the new ones (both given: an error)."""
    for key in table:
        if RENAMED_RUN_KEYS.get(key) in table:
            raise ValueError(f"{where} gives both {key} (the former name) and {RENAMED_RUN_KEYS[key]}: keep "
                             f"{RENAMED_RUN_KEYS[key]}")
    return {run_key(key, where): value for key, value in table.items()}


TOP_LEVEL_KEYS = ("scene", "title", "variant", "units", "parameters", "run")

#: the tables a variant may set
VARIANT_TABLES = ("parameters", "run")
UNIT_KEYS = ("length", "mass", "time", "magnetic_field")


@dataclass
class SceneSpec:
    """A built-in scene: its parameters, default units, output units and builder."""

    name: str
    doc: str
    parameters: tuple
    build: object
    default_units: dict
    output_units: dict
    default_t_end: str
    diagnostics: object = None
    #: ``complete(values) -> values``: fills in defaults that depend on other parameters (None: none do)
    complete: object = None
    #: ``[run]`` settings whose default differs for this scene (e.g. block steps for the disk scenes)
    run_defaults: dict = None
    #: name -> :class:`Variant`: named settings for runs of another kind (``variant = "long"``)
    variants: dict = field(default_factory=dict)

    def describe(self):
        """Multi-line reference: the scene's doc, every parameter with its default, and the variants."""
        lines = [f"{self.name}: {self.doc}", f"  default units: {self.default_units}",
                 f"  default t_end: {self.default_t_end}"]
        if self.run_defaults:
            lines.append(f"  default [run]: {', '.join(f'{k} = {v!r}' for k, v in self.run_defaults.items())}")
        lines += [f"  {p.describe()}" for p in self.parameters]
        for variant in self.variants.values():
            lines.append(f"  variant {variant.describe()}")
        return "\n".join(lines)

    def variant(self, name, where="variant"):
        """The :class:`Variant` ``name``; an unknown name raises ValueError naming ``where`` and the valid ones."""
        if not isinstance(name, str) or name not in self.variants:
            valid = ", ".join(self.variants) if self.variants else "none"
            hint = _suggest(name, self.variants) if isinstance(name, str) else ""
            raise ValueError(f"{where}: scene {self.name!r} has no variant {name!r}{hint} (its variants: {valid})")
        return self.variants[name]


@dataclass(frozen=True)
class Variant:
    """Named settings of a scene: TOML values of its ``[parameters]`` and ``[run]`` tables.

    Attributes
    ----------
    name : str
    doc : str
        One line: what the variant runs.
    parameters, run : dict
        Values as a scene file writes them (quantities as strings, ``"20 yr"``).
    """

    name: str
    doc: str
    parameters: dict = field(default_factory=dict)
    run: dict = field(default_factory=dict)

    def describe(self):
        """One line: the name, what it runs and its settings."""
        settings = [f"{key} = {value!r}" for key, value in {**self.parameters,
                                                              **{f"run.{k}": v for k, v in self.run.items()}}.items()]
        return f"{self.name!r}: {self.doc} ({', '.join(settings)})"


def _variants(scene, parameters, variants):
    """The scene's variants as :class:`Variant` objects, their keys checked against its parameters."""
    out = {}
    names = {p.name for p in parameters}
    run_names = {p.name for p in RUN_PARAMETERS}
    for name, given in (variants or {}).items():
        tables = {key: dict(value) for key, value in given.items() if key != "doc"}
        for table, values in tables.items():
            valid = names if table == "parameters" else run_names if table == "run" else None
            if valid is None:
                raise ValueError(f"scene {scene!r}, variant {name!r}: unknown table {table!r} (a variant sets "
                                 f"{', '.join(VARIANT_TABLES)})")
            unknown = sorted(set(values) - valid)
            if unknown:
                raise ValueError(f"scene {scene!r}, variant {name!r}: [{table}] has no {', '.join(unknown)}")
        out[name] = Variant(name, given.get("doc", ""), tables.get("parameters", {}), tables.get("run", {}))
    return out


SCENES = {}


def register(name, doc, parameters, default_units, output_units, default_t_end, diagnostics=None,
             complete=None, run_defaults=None, variants=None):
    """Decorator that registers a builder ``build(values, units, timestepping) -> Simulation`` as a scene.

    ``diagnostics(sim, values, state) -> dict`` (code units, names in
    :data:`diskjet.diagnostics.VARIABLES`) makes runs of the scene write a
    diagnostics time series.  ``complete(values) -> values`` fills in the
    parameters declared with default None whose defaults depend on others (it
    may raise ValueError for combinations that cannot work); the resolved scene
    then holds them.  ``run_defaults`` are the scene's own defaults of
    ``[run]`` settings (names of :data:`RUN_PARAMETERS`), which a scene file or
    ``--set`` still overrides.  ``variants`` maps names to ``{"doc": one line,
    "parameters": {...}, "run": {...}}`` with values as a scene file writes them.
    """
    unknown = set(run_defaults or {}) - {p.name for p in RUN_PARAMETERS}
    if unknown:
        raise ValueError(f"register({name!r}): run_defaults has no [run] setting {sorted(unknown)}")
    checked = _variants(name, parameters, variants)

    def decorate(build):
        SCENES[name] = SceneSpec(name, doc, tuple(parameters), build, dict(default_units), dict(output_units),
                                 default_t_end, diagnostics, complete, dict(run_defaults or {}), checked)
        return build

    return decorate


def _suggest(key, valid):
    hint = difflib.get_close_matches(key, list(valid), n=1)
    return f"; did you mean {hint[0]!r}?" if hint else ""


#: the first lines of a resolved scene file
RESOLVED_HEADER = ("The scene as resolved: every parameter, [units] and [run] setting, defaults included.\n"
                   "`diskjet run` of this file repeats the run.")


@dataclass
class Scene:
    """A loaded scene: validated parameters, units and run settings.

    Attributes
    ----------
    spec : SceneSpec
        The built-in scene this file uses.
    parameters : dict
        Validated scene parameters (Quantities for physical ones), every declared one.
    run : dict
        Validated ``[run]`` settings, every one of :data:`RUN_PARAMETERS`.
    units : UnitSystem
        Code units.
    title : str
    text : str
        The scene file as written (stored in output files).
    variant : str or None
        The scene's variant whose settings were applied (None: none).
    source : str
        Where the scene came from (a path, ``built-in:NAME``, ``make_scene``).
    overrides : list of str
        The ``key=value`` overrides applied to ``text``.
    """

    spec: SceneSpec
    parameters: dict
    run: dict
    units: UnitSystem
    title: str
    text: str
    source: str = ""
    overrides: list = field(default_factory=list)
    variant: object = None

    def resolved_document(self):
        """The fully resolved scene as a document (dict) of TOML values.

        Every scene parameter and every ``[run]`` setting with its value,
        defaults included (Quantities as written by :func:`diskjet.scenes.toml.toml_value`),
        and the ``[units]`` table (``time`` only where it was given: else it
        follows from G = 1).  Settings that are None (off, or "all cores") are
        left out, which reads back as None.  A variant is named too (its values
        are in the tables already).
        """
        units = {key: value for key, value in self.units.to_dict().items()
                 if key in UNIT_KEYS and not (key == "time" and self.units.time_from_G)}
        variant = {} if self.variant is None else {"variant": self.variant}
        return {
            "scene": self.name,
            "title": self.title,
            **variant,
            "units": units,
            "parameters": {p.name: self.parameters[p.name] for p in self.spec.parameters
                           if self.parameters[p.name] is not None},
            "run": {p.name: self.run[p.name] for p in RUN_PARAMETERS if self.run[p.name] is not None},
        }

    def resolved_text(self):
        """The fully resolved scene as a TOML scene file: loading it gives this scene again, to the bit.

        Written as ``scene.toml`` into a run's output directory, as the
        ``scene_resolved`` attribute of its files and into its checkpoints.
        """
        return document_to_toml(self.resolved_document(), header=RESOLVED_HEADER)

    @property
    def name(self):
        """Name of the built-in scene."""
        return self.spec.name

    @property
    def t_end(self):
        """Simulated end time, Quantity [time]."""
        return self.run["t_end"]

    def timestepping(self):
        """The :class:`diskjet.TimeStepping` of the ``[run]`` settings."""
        return TimeStepping(**{p.name: self.run[p.name] for p in TimeStepping.parameters})

    def build(self):
        """Make the :class:`diskjet.Simulation` of this scene."""
        return self.spec.build(self.parameters, self.units, self.timestepping())


def _parse_override(text):
    if "=" not in text:
        raise ValueError(f"--set expects key=value, got {text!r}")
    key, value = text.split("=", 1)
    key = key.strip()
    try:
        parsed = tomllib.loads(f"v = {value}")["v"]
    except tomllib.TOMLDecodeError:
        parsed = value.strip()
    return key, parsed


def apply_overrides(document, overrides, spec):
    """Apply ``key=value`` strings to a scene document (dict).

    ``key`` is ``table.name`` (``parameters.left_density``, ``run.t_end``,
    ``units.length``) or a bare name looked up in the scene's parameters,
    then in ``[run]``.
    """
    for text in overrides:
        key, value = _parse_override(text)
        if "." in key:
            table, name = key.split(".", 1)
            if table not in ("parameters", "run", "units"):
                raise ValueError(f"--set {key}: unknown table {table!r}{_suggest(table, ('parameters', 'run', 'units'))}")
        else:
            name = key
            if name in {p.name for p in spec.parameters}:
                table = "parameters"
            elif name in {p.name for p in RUN_PARAMETERS} or name in RENAMED_RUN_KEYS:
                table = "run"
            elif name in ("title",):
                document["title"] = value
                continue
            else:
                valid = [p.name for p in spec.parameters] + [p.name for p in RUN_PARAMETERS]
                raise ValueError(f"--set {key}: scene {spec.name!r} has no parameter {key!r}{_suggest(key, valid)}")
        if table == "run":
            name = run_key(name, f"--set {key}")
        document.setdefault(table, {})[name] = value
    return document


def apply_variant(document, spec, name, where="variant"):
    """The document with the settings of ``spec``'s variant ``name`` under its own tables (a new dict).

    The document's values (its ``[run]`` keys under their current names) win
    over the variant's; an unknown variant raises ValueError naming ``where``,
    the name given and the scene's variants.
    """
    variant = spec.variant(name, where)
    out = dict(document, variant=name)
    for table in VARIANT_TABLES:
        given = document.get(table, {})
        if not isinstance(given, dict):
            continue  # refused below, as for any document
        out[table] = {**getattr(variant, table), **given}
    return out


def scene_from_document(document, text="", source="", overrides=(), variant=None):
    """Validate a scene document (the parsed TOML) and return a :class:`Scene`.

    ``variant`` names one of the scene's variants (as ``variant = "..."`` in
    the document does; both given: they must agree).
    """
    for key in document:
        if key not in TOP_LEVEL_KEYS:
            raise ValueError(f"scene file {source or ''} has an unknown key {key!r}{_suggest(key, TOP_LEVEL_KEYS)} "
                             f"(valid top-level keys: {', '.join(TOP_LEVEL_KEYS)})")
    name = document.get("scene")
    if name is None:
        raise ValueError(f"scene file {source} must name its scene, e.g. scene = \"shock_tube\" "
                         f"(built-in scenes: {', '.join(SCENES)})")
    if not isinstance(name, str):
        raise ValueError(f"scene must be the name of a built-in scene as a string, e.g. scene = \"shock_tube\", "
                         f"got {name!r} (built-in scenes: {', '.join(SCENES)})")
    if not isinstance(document.get("title", ""), str):
        raise ValueError(f"title must be a string, got {document['title']!r}")
    if name not in SCENES:
        raise ValueError(f"unknown scene {name!r}{_suggest(name, SCENES)} (built-in scenes: {', '.join(SCENES)})")
    spec = SCENES[name]
    document = {k: (dict(v) if isinstance(v, dict) else v) for k, v in document.items()}
    written = document.get("variant")
    if variant is not None and written is not None and variant != written:
        raise ValueError(f"variant: {variant!r} was asked for, but the scene file {source} is variant {written!r}")
    chosen = variant if variant is not None else written
    if isinstance(document.get("run"), dict):
        document["run"] = _current_run_table(document["run"], f"scene file {source} [run]" if source else "[run]")
    if chosen is not None:
        document = apply_variant(document, spec, chosen, "--variant" if variant is not None else "variant")
    apply_overrides(document, overrides, spec)
    for table in ("units", "parameters", "run"):
        if table in document and not isinstance(document[table], dict):
            raise ValueError(f"[{table}] must be a table of key = value pairs, got {document[table]!r}")
    unit_table = {**spec.default_units, **document.get("units", {})}
    for key in unit_table:
        if key not in UNIT_KEYS:
            raise ValueError(f"[units] has no key {key!r}{_suggest(key, UNIT_KEYS)} (valid: {', '.join(UNIT_KEYS)})")
    units = UnitSystem(**{k: v for k, v in unit_table.items() if v is not None})
    parameters = resolve(spec.parameters, document.get("parameters", {}), f"{name}.parameters")
    if spec.complete is not None:
        parameters = spec.complete(parameters)
    run = resolve(RUN_PARAMETERS, {**(spec.run_defaults or {}), **document.get("run", {})}, "run")
    if run["t_end"] is None:
        run["t_end"] = u.Quantity(spec.default_t_end)
    title = document.get("title", f"diskjet {name}")
    scene = Scene(spec=spec, parameters=parameters, run=run, units=units, title=title, text=text, source=source,
                  overrides=list(overrides), variant=chosen)
    try:
        scene.timestepping()  # settings that exclude each other fail here, before anything is built
    except ValueError as error:
        raise ValueError(f"[run]: {error}") from None
    return scene


def load_scene(path_or_name, overrides=(), variant=None):
    """Load a scene file (TOML) or a built-in scene by name, with optional ``key=value`` overrides.

    Parameters
    ----------
    path_or_name : str or Path
        A ``.toml`` file, or the name of a built-in scene (its defaults).
    overrides : sequence of str
        ``key=value`` strings as given to ``diskjet run --set``.
    variant : str, optional
        One of the scene's variants (``diskjet run --variant``), under the file's values and the overrides.

    Returns
    -------
    Scene
    """
    path = Path(path_or_name)
    if path.suffix == ".toml" or path.exists():
        if not path.exists():
            raise FileNotFoundError(f"scene file {str(path)!r} does not exist")
        try:
            text = path.read_text(encoding="utf-8")
        except UnicodeDecodeError as error:
            raise ValueError(f"scene file {str(path)!r} is not UTF-8 text ({error.reason} at byte "
                             f"{error.start}); a scene file is TOML") from None
        except OSError as error:
            raise type(error)(f"scene file {str(path)!r} cannot be read: {error.strerror or error}") from None
        try:
            document = tomllib.loads(text)
        except tomllib.TOMLDecodeError as error:
            raise ValueError(f"scene file {str(path)!r} is not valid TOML: {error}") from None
        return scene_from_document(document, text=text, source=str(path), overrides=overrides, variant=variant)
    name = str(path_or_name)
    if name not in SCENES:
        raise ValueError(f"{name!r} is neither a scene file nor a built-in scene{_suggest(name, SCENES)} "
                         f"(built-in scenes: {', '.join(SCENES)})")
    text = f'scene = "{name}"\n'
    return scene_from_document({"scene": name}, text=text, source=f"built-in:{name}", overrides=overrides,
                               variant=variant)


def _document_value(value, key):
    if isinstance(value, u.Quantity):
        if not value.isscalar:
            raise ValueError(f"{key} must be a scalar Quantity, got an array of shape {value.shape}")
        return quantity_text(value)
    if isinstance(value, (bool, int, float, str)) or value is None:
        return float(value) if isinstance(value, np.floating) else value
    if isinstance(value, np.integer):
        return int(value)
    raise ValueError(f"{key}: expected a Quantity, a number, a string or a boolean, got {type(value).__name__} "
                     f"{value!r}")


def make_scene(name, t_end=None, title=None, units=None, run=None, variant=None, **parameters):
    """A built-in scene from Python values: Quantities where the parameter has units.

    The same validation as a scene file applies (a plain number where units
    are needed, a wrong dimension or an unknown name raises ValueError naming
    the parameter); the resulting :class:`Scene` writes the resolved TOML into
    its output, so a run can be repeated from the file.

    Parameters
    ----------
    name : str
        Built-in scene (see ``diskjet scenes``).
    t_end : Quantity [time], optional
        Simulated end time (default: the scene's).
    title : str, optional
    units : dict, optional
        Code units, e.g. ``{"length": "1 AU"}`` (default: the scene's).
    run : dict, optional
        ``[run]`` settings (``n_snapshots``, ``threads`` ...).
    variant : str, optional
        One of the scene's variants (``diskjet scenes`` lists them); the values given here win over its own.
    **parameters
        Scene parameters, e.g. ``disk_mass=0.02 * u.solMass``.

    Examples
    --------
    >>> import astropy.units as u
    >>> scene = make_scene("accretion_disk", n_particles=2000, field_strength=-2 * u.mG, t_end=1 * u.yr)
    >>> scene.parameters["field_strength"]
    <Quantity -2. mG>
    """
    document = {"scene": name}
    if title is not None:
        document["title"] = title
    if variant is not None:
        document["variant"] = variant
    if units:
        document["units"] = {k: _document_value(v, f"units.{k}") for k, v in units.items()}
    if parameters:
        document["parameters"] = {k: _document_value(v, k) for k, v in parameters.items()}
    run_table = {k: _document_value(v, f"run.{k}") for k, v in (run or {}).items()}
    if t_end is not None:
        run_table["t_end"] = _document_value(t_end, "t_end")
    if run_table:
        document["run"] = run_table
    document = {k: ({n: v for n, v in t.items() if v is not None} if isinstance(t, dict) else t)
                for k, t in document.items()}
    return scene_from_document(document, text=document_to_toml(document), source="make_scene")
