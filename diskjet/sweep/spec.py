"""Sweep files: a base scene, the parameters to vary (with units) and how to combine them.

A sweep file is TOML::

    scene = "accretion_disk"          # built-in scene or a scene file (relative to this file)
    title = "jet against magnetisation and disk mass"   # optional
    combine = "product"               # "product" (a grid, the default), "zip", or groups:
                                      # [["a", "b"], ["c"]] zips a with b, then the product with c

    [set]                             # the same for every run, as `diskjet run --set`
    n_particles = 2000
    run.t_end = "1 yr"

    [vary.magnetisation]              # a list
    values = [0.5, 1.0, 2.0]

    [vary.disk_mass]                  # start, stop (both included) and num: linear or log spacing
    start = "0.003 solMass"
    stop = "0.03 solMass"
    num = 3
    spacing = "log"

    [vary.field_strength]             # start, stop and step (stop included when it lies on the grid)
    start = -2.0
    stop = -0.5
    step = 0.5
    unit = "mG"                       # the unit of plain numbers

    [seeds]                           # optional; the default is one seed per run
    mode = "per_run"                  # "per_run": start + run index; "same": start for every run; "none"
    start = 1

Keys of ``[set]`` and ``[vary]`` are those of ``diskjet run --set``: a scene
parameter (``magnetisation``), or ``run.NAME`` / ``parameters.NAME``.  Every
value is checked against the scene's declared parameter (kind, units, bounds)
when the file is read, so a bad sweep fails before any run starts.
"""
import difflib
import itertools
import math
import tomllib
from dataclasses import asdict, dataclass, field
from pathlib import Path

import astropy.units as u

from ..scenes import RUN_PARAMETERS, SCENES, scene_from_document
from ..scenes.registry import RENAMED_RUN_KEYS, run_key
from ..scenes.toml import toml_value

TOP_LEVEL_KEYS = ("scene", "title", "combine", "set", "vary", "seeds")
VARY_KEYS = ("values", "start", "stop", "num", "step", "spacing", "unit")
SEED_KEYS = ("mode", "start", "parameter")
SEED_MODES = ("per_run", "same", "none")
#: Numba threads of each run unless the sweep file sets ``run.threads``: one per worker process
DEFAULT_THREADS = 1


def _suggest(key, valid):
    hint = difflib.get_close_matches(str(key), [str(v) for v in valid], n=1)
    return f"; did you mean {hint[0]!r}?" if hint else ""


@dataclass(frozen=True)
class SweptParameter:
    """One varied parameter: its values as plain numbers in one unit.

    Attributes
    ----------
    name : str
        Coordinate name (the parameter's name, e.g. ``"disk_mass"``).
    key : str
        The override key (``"parameters.disk_mass"``, ``"run.t_end"``).
    kind : str
        Physical kind of the declared parameter (``"mass"``), or ``"number"`` / ``"integer"``.
    unit : str
        Unit of ``values`` (astropy spelling); ``""`` for plain numbers.
    values : tuple
        The values, floats (ints for integer parameters) in ``unit``.
    doc : str
        The declared parameter's description.
    """

    name: str
    key: str
    kind: str
    unit: str
    values: tuple
    doc: str = ""

    def override(self, value):
        """The ``key=value`` override of one value (a quantity string for physical kinds)."""
        if self.unit:
            return f"{self.key}={toml_value(f'{value!r} {self.unit}')}"
        return f"{self.key}={toml_value(value)}"


@dataclass(frozen=True)
class SweepRun:
    """One run of a sweep.

    Attributes
    ----------
    index : int
        Position in the sweep (row-major over the grid for a product).
    name : str
        Run directory name inside the sweep directory (``run-0003``).
    values : dict
        Swept parameter name -> value (in the parameter's ``unit``).
    seed : int or None
        The run's seed (None when the sweep sets no seed).
    overrides : tuple of str
        Every ``key=value`` applied to the base scene (fixed, swept, seed, threads).
    labels : dict
        Swept parameter name -> the value with its unit as text (``"0.01 solMass"``).
    """

    index: int
    name: str
    values: dict
    seed: object
    overrides: tuple
    labels: dict = field(default_factory=dict)

    def describe(self):
        """``magnetisation=2.0, disk_mass=0.01 solMass, seed=3``-like text for messages."""
        parts = [f"{k}={self.labels.get(k, repr(v))}" for k, v in self.values.items()]
        if self.seed is not None:
            parts.append(f"seed={self.seed}")
        return ", ".join(parts)


@dataclass
class Sweep:
    """A parsed sweep: base scene, swept parameters and the expanded list of runs.

    Attributes
    ----------
    base_text : str
        The base scene file (``scene = "NAME"`` for a built-in scene); runs rebuild
        their scene from it, so workers need no access to the sweep's files.
    base_source : str
        Where the base scene came from (file path or ``built-in:NAME``).
    parameters : tuple of SweptParameter
    groups : tuple of tuple of str
        Parameters zipped together; the runs are the product of the groups.
    fixed : tuple of str
        Overrides common to every run.
    seeds : dict
        ``mode``, ``start``, ``parameter``.
    runs : tuple of SweepRun
    title : str
    text : str
        The sweep file as written.
    source : str
    """

    base_text: str
    base_source: str
    parameters: tuple
    groups: tuple
    fixed: tuple
    seeds: dict
    runs: tuple
    title: str = ""
    text: str = ""
    source: str = ""
    scene_name: str = ""

    @property
    def is_grid(self):
        """Whether the runs fill a grid with one dimension per parameter (a pure product)."""
        return all(len(g) == 1 for g in self.groups)

    @property
    def shape(self):
        """Grid shape (one length per group)."""
        by_name = {p.name: p for p in self.parameters}
        return tuple(len(by_name[g[0]].values) for g in self.groups)

    def parameter(self, name):
        """The :class:`SweptParameter` called ``name``."""
        for p in self.parameters:
            if p.name == name:
                return p
        raise KeyError(f"the sweep varies no parameter {name!r} (varied: {', '.join(p.name for p in self.parameters)})")

    def scene(self, run):
        """The :class:`diskjet.scenes.Scene` of one run (the base scene with the run's overrides)."""
        return scene_from_document(tomllib.loads(self.base_text), text=self.base_text, source=self.base_source,
                                   overrides=list(run.overrides))

    def to_dict(self):
        """Plain data for ``sweep.json`` (the sweep directory's manifest)."""
        return {
            "title": self.title, "source": self.source, "text": self.text, "scene_name": self.scene_name,
            "base_text": self.base_text, "base_source": self.base_source,
            "parameters": [dict(asdict(p), values=list(p.values)) for p in self.parameters],
            "groups": [list(g) for g in self.groups], "fixed": list(self.fixed), "seeds": dict(self.seeds),
            "runs": [dict(asdict(r), overrides=list(r.overrides)) for r in self.runs],
        }

    @classmethod
    def from_dict(cls, data):
        """The inverse of :meth:`to_dict`."""
        parameters = tuple(SweptParameter(**dict(p, values=tuple(p["values"]))) for p in data["parameters"])
        runs = tuple(SweepRun(**dict(r, overrides=tuple(r["overrides"]))) for r in data["runs"])
        return cls(base_text=data["base_text"], base_source=data["base_source"], parameters=parameters,
                   groups=tuple(tuple(g) for g in data["groups"]), fixed=tuple(data["fixed"]),
                   seeds=dict(data["seeds"]), runs=runs, title=data["title"], text=data["text"],
                   source=data["source"], scene_name=data["scene_name"])


def _flatten(table, prefix="", leaf=None):
    """Nested TOML tables -> dotted keys (``run.t_end``); ``leaf(d)`` marks tables that are values."""
    out = {}
    for key, value in table.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict) and not (leaf is not None and leaf(value)):
            out.update(_flatten(value, f"{name}.", leaf))
        else:
            out[name] = value
    return out


def _declared(spec, key, where):
    """(override key, Parameter) of a ``--set``-style key in the scene ``spec``."""
    scene_parameters = {p.name: p for p in spec.parameters}
    run_parameters = {p.name: p for p in RUN_PARAMETERS}
    if "." in key:
        table, name = key.split(".", 1)
        tables = {"parameters": scene_parameters, "run": run_parameters}
        if table not in tables:
            raise ValueError(f"{where}: {key!r} is not a parameter that can be varied: expected a parameter of "
                             f"scene {spec.name!r}, or run.NAME / parameters.NAME{_suggest(table, tables)}")
        declared = tables[table]
    else:
        name = key
        table = ("parameters" if name in scene_parameters
                 else "run" if name in run_parameters or name in RENAMED_RUN_KEYS else None)
        declared = scene_parameters if table == "parameters" else run_parameters
    if table == "run":
        name = run_key(name, where)
    if table is None or name not in declared:
        valid = list(scene_parameters) + [f"run.{n}" for n in run_parameters]
        raise ValueError(f"{where}: scene {spec.name!r} has no parameter {key!r}{_suggest(key, valid)} "
                         f"(see 'diskjet scenes')")
    return f"{table}.{name}", declared[name]


def _number(value, where, what):
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"{where}: {what} must be a number, got {value!r}")
    return value


def _magnitude(value, unit, parameter, where, what):
    """(number, unit string) of one value given in a sweep file."""
    physical = parameter.kind not in ("number", "integer")
    if isinstance(value, str):
        if not physical:
            raise ValueError(f"{where}: {what} must be a plain number ({parameter.name} is a {parameter.kind} "
                             f"without units), got {value!r}")
        try:
            quantity = u.Quantity(value)
        except (TypeError, ValueError) as error:
            raise ValueError(f"{where}: {what} {value!r} is not a quantity like \"1 AU\" ({error})") from None
        if unit:
            try:
                return float(quantity.to_value(unit)), unit
            except u.UnitConversionError:
                raise ValueError(f"{where}: {what} {value!r} cannot be converted to {unit!r} ({parameter.name} is "
                                 f"a {parameter.kind}; its values take the unit of the first one, or unit = ...)") from None
        return float(quantity.value), quantity.unit.to_string()
    _number(value, where, what)
    if physical and not unit:
        raise ValueError(f"{where}: {what} needs units ({parameter.name} is a {parameter.kind}): write it as a "
                         f"string such as \"{value} {_example_unit(parameter)}\" or give unit = \"...\"")
    return value, unit


def _example_unit(parameter):
    default = parameter.default
    if isinstance(default, str):
        try:
            return u.Quantity(default).unit.to_string()
        except (TypeError, ValueError):
            pass
    return "UNIT"


def _expand_values(entry, parameter, where):
    """The list of values (numbers in one unit) and the unit of one ``[vary.NAME]`` table."""
    if not isinstance(entry, dict):
        raise ValueError(f"{where} must be a table with values = [...] or start/stop with num or step, "
                         f"got {entry!r}")
    for key in entry:
        if key not in VARY_KEYS:
            raise ValueError(f"{where} has an unknown key {key!r}{_suggest(key, VARY_KEYS)} "
                             f"(valid: {', '.join(VARY_KEYS)})")
    unit = entry.get("unit", "")
    if unit:
        if parameter.kind in ("number", "integer"):
            raise ValueError(f"{where}.unit: {parameter.name} is a plain {parameter.kind}, give no unit "
                             f"(got {unit!r})")
        try:
            unit = u.Unit(unit).to_string()
        except ValueError:
            raise ValueError(f"{where}.unit: {unit!r} is not a unit astropy knows") from None
    if "values" in entry:
        extra = [k for k in ("start", "stop", "num", "step", "spacing") if k in entry]
        if extra:
            raise ValueError(f"{where}: give either values = [...] or start/stop with num or step, "
                             f"not both (also has {', '.join(extra)})")
        values = entry["values"]
        if not isinstance(values, list) or not values:
            raise ValueError(f"{where}.values must be a non-empty list, got {values!r}")
        numbers = []
        for i, value in enumerate(values):
            number, unit = _magnitude(value, unit, parameter, where, f"values[{i}]")
            numbers.append(number)
        return numbers, unit
    missing = [k for k in ("start", "stop") if k not in entry]
    if missing:
        raise ValueError(f"{where} must have values = [...] or start and stop (missing {', '.join(missing)})")
    start, unit = _magnitude(entry["start"], unit, parameter, where, "start")
    stop, unit = _magnitude(entry["stop"], unit, parameter, where, "stop")
    spacing = entry.get("spacing", "linear")
    if spacing not in ("linear", "log"):
        raise ValueError(f"{where}.spacing must be \"linear\" or \"log\", got {spacing!r}{_suggest(spacing, ('linear', 'log'))}")
    if ("num" in entry) == ("step" in entry):
        raise ValueError(f"{where}: give exactly one of num (number of values) and step (their spacing)")
    if "num" in entry:
        num = entry["num"]
        if isinstance(num, bool) or not isinstance(num, int) or num < 1:
            raise ValueError(f"{where}.num must be a positive integer, got {num!r}")
        if spacing == "log":
            if start == 0 or stop == 0 or (start > 0) != (stop > 0):
                raise ValueError(f"{where}: log spacing needs start and stop of the same sign and not zero, "
                                 f"got {start!r} and {stop!r}")
            sign = 1.0 if start > 0 else -1.0
            a, b = math.log(abs(start)), math.log(abs(stop))
            values = [sign * math.exp(a + (b - a) * k / (num - 1)) if num > 1 else float(start) for k in range(num)]
            if num > 1:
                values[0], values[-1] = float(start), float(stop)  # the ends exactly as written
        else:
            values = [_decimal(start + (stop - start) * k / (num - 1)) if num > 1 else start for k in range(num)]
            values[-1] = stop if num > 1 else start
        return values, unit
    if spacing == "log":
        raise ValueError(f"{where}: log spacing is given with num (the number of values), not step")
    step = _number(entry["step"], where, "step")
    if step == 0 or (stop - start) * step < 0:
        raise ValueError(f"{where}.step {step!r} does not lead from start {start!r} to stop {stop!r}")
    count = int(math.floor((stop - start) / step + 1e-9)) + 1
    if count > 100_000:
        raise ValueError(f"{where}: start, stop and step give {count} values; expected at most 100000")
    integers = all(isinstance(v, int) for v in (start, stop, step))
    return [start + k * step if integers else _decimal(start + k * step) for k in range(count)], unit


def _decimal(value):
    """``value`` to 15 significant digits: ``0.1 + 2 * 0.1`` is 0.3, as written, not 0.30000000000000004."""
    return float(f"{value:.15g}")


def _checked(values, unit, parameter, where):
    """Check every value against the declared parameter; integers come back as ints."""
    out = []
    for value in values:
        if parameter.kind == "integer":
            if isinstance(value, float):
                if not value.is_integer():
                    raise ValueError(f"{where}: {parameter.name} is an integer, but the values include {value!r}")
                value = int(value)
        elif isinstance(value, int):
            value = float(value)
        given = f"{value!r} {unit}" if unit else value
        parameter.validate(given, owner=where)
        out.append(value)
    return out


def _groups(combine, names, where="combine"):
    if combine == "product":
        return tuple((n,) for n in names)
    if combine == "zip":
        return (tuple(names),)
    if not isinstance(combine, list) or not all(isinstance(g, list) and g for g in combine):
        raise ValueError(f"{where} must be \"product\", \"zip\" or a list of groups of parameter names such as "
                         f"[[\"magnetisation\", \"field_strength\"], [\"disk_mass\"]], got {combine!r}")
    seen = [n for g in combine for n in g]
    for n in seen:
        if n not in names:
            raise ValueError(f"{where}: {n!r} is not a varied parameter{_suggest(n, names)} (varied: {', '.join(names)})")
    twice = sorted({n for n in seen if seen.count(n) > 1})
    left = [n for n in names if n not in seen]
    if twice or left:
        raise ValueError(f"{where}: every varied parameter must be in exactly one group"
                         + (f"; {', '.join(twice)} appear more than once" if twice else "")
                         + (f"; {', '.join(left)} appear in none" if left else ""))
    return tuple(tuple(g) for g in combine)


def _base_scene(document, source):
    name = document.get("scene")
    if not isinstance(name, str):
        raise ValueError(f"sweep file {source}: scene must name the base scene, a built-in scene "
                         f"({', '.join(SCENES)}) or a scene file, e.g. scene = \"accretion_disk\"; got {name!r}")
    path = Path(name)
    if not path.is_absolute() and source and Path(source).exists():
        path = Path(source).parent / path
    if name.endswith(".toml") or (name not in SCENES and path.exists()):
        if not path.exists():
            raise FileNotFoundError(f"sweep file {source}: the base scene file {str(path)!r} does not exist")
        text = path.read_text()
        return text, str(path)
    if name not in SCENES:
        raise ValueError(f"sweep file {source}: scene {name!r} is neither a built-in scene{_suggest(name, SCENES)} "
                         f"({', '.join(SCENES)}) nor a scene file")
    return f'scene = "{name}"\n', f"built-in:{name}"


def parse_sweep(document, text="", source=""):
    """Validate a sweep document (the parsed TOML) and expand it into runs.

    Parameters
    ----------
    document : dict
        The sweep file as parsed by :mod:`tomllib`.
    text, source : str
        The file's text and path (stored in the sweep directory and used in messages).

    Returns
    -------
    Sweep

    Raises
    ------
    ValueError
        With a message that names the offending key and what was expected.
    """
    label = f"sweep file {source}" if source else "sweep"
    for key in document:
        if key not in TOP_LEVEL_KEYS:
            raise ValueError(f"{label} has an unknown key {key!r}{_suggest(key, TOP_LEVEL_KEYS)} "
                             f"(valid top-level keys: {', '.join(TOP_LEVEL_KEYS)})")
    base_text, base_source = _base_scene(document, source)
    try:
        base_document = tomllib.loads(base_text)
    except tomllib.TOMLDecodeError as error:
        raise ValueError(f"{label}: the base scene {base_source} is not valid TOML: {error}") from None
    base = scene_from_document(base_document, text=base_text, source=base_source)
    spec = base.spec

    fixed_table = document.get("set", {})
    if not isinstance(fixed_table, dict):
        raise ValueError(f"{label}: [set] must be a table of key = value pairs, got {fixed_table!r}")
    fixed = {}
    for key, value in _flatten(fixed_table).items():
        if key == "title":
            fixed[key] = value
            continue
        full, _ = (key, None) if key.startswith("units.") else _declared(spec, key, f"{label} [set]")
        fixed[full] = value
    fixed_overrides = [f"{k}={toml_value(v)}" for k, v in fixed.items()]

    vary_table = document.get("vary")
    if not isinstance(vary_table, dict) or not vary_table:
        raise ValueError(f"{label} must vary at least one parameter: add a table such as "
                         f"[vary.magnetisation] with values = [1.0, 2.0]")
    parameters = []
    for key, entry in _flatten(vary_table, leaf=lambda d: not all(isinstance(v, dict) for v in d.values())).items():
        where = f"{label} [vary.{key}]"
        full, declared = _declared(spec, key, where)
        if declared.kind in ("boolean", "string", "choice", "vector"):
            raise ValueError(f"{where}: only numbers and quantities can be varied; {declared.name} is a "
                             f"{declared.kind}")
        if full in fixed:
            raise ValueError(f"{where}: {key!r} is both varied and fixed in [set]; remove one")
        if any(p.key == full for p in parameters):
            raise ValueError(f"{where}: {declared.name!r} is varied twice")
        values, unit = _expand_values(entry, declared, where)
        values = _checked(values, unit, declared, where)
        parameters.append(SweptParameter(name=declared.name, key=full, kind=declared.kind, unit=unit,
                                         values=tuple(values), doc=declared.doc))
    names = [p.name for p in parameters]
    groups = _groups(document.get("combine", "product"), names, f"{label}: combine")
    by_name = {p.name: p for p in parameters}
    for group in groups:
        lengths = {n: len(by_name[n].values) for n in group}
        if len(set(lengths.values())) > 1:
            raise ValueError(f"{label}: zipped parameters need as many values each, got "
                             + ", ".join(f"{n}: {k}" for n, k in lengths.items()))

    seeds = _seeds(document.get("seeds"), spec, base, fixed, parameters, label)
    # one Numba thread per run unless the file says otherwise: workers then do not oversubscribe the cores
    threads_given = "run.threads" in fixed or any(p.key == "run.threads" for p in parameters)
    threads = [] if threads_given else [f"run.threads={DEFAULT_THREADS}"]

    runs = []
    for index, combination in enumerate(itertools.product(*[range(len(by_name[g[0]].values)) for g in groups])):
        values = {}
        for group, k in zip(groups, combination):
            for n in group:
                values[n] = by_name[n].values[k]
        seed = None
        if seeds["mode"] == "per_run":
            seed = seeds["start"] + index
        elif seeds["mode"] == "same":
            seed = seeds["start"]
        overrides = list(fixed_overrides) + threads + [by_name[n].override(v) for n, v in values.items()]
        if seed is not None:
            overrides.append(f"parameters.{seeds['parameter']}={seed}")
        labels = {n: f"{v!r} {by_name[n].unit}".rstrip() for n, v in values.items()}
        runs.append(SweepRun(index=index, name=f"run-{index:04d}", values=values, seed=seed,
                             overrides=tuple(overrides), labels=labels))
    sweep = Sweep(base_text=base_text, base_source=base_source, parameters=tuple(parameters), groups=groups,
                  fixed=tuple(fixed_overrides), seeds=seeds, runs=tuple(runs), title=str(document.get("title", "")),
                  text=text, source=source, scene_name=spec.name)
    for run in runs:  # every run's scene is valid before any starts
        try:
            sweep.scene(run)
        except ValueError as error:
            raise ValueError(f"{label}: run {run.name} ({run.describe()}): {error}") from None
    return sweep


def _seeds(table, spec, base, fixed, parameters, label):
    """The seed settings: mode, start and the scene parameter that takes the seed."""
    where = f"{label} [seeds]"
    scene_names = {p.name for p in spec.parameters}
    given = table is not None
    table = {} if table is None else table
    if not isinstance(table, dict):
        raise ValueError(f"{where} must be a table with mode and start, got {table!r}")
    for key in table:
        if key not in SEED_KEYS:
            raise ValueError(f"{where} has an unknown key {key!r}{_suggest(key, SEED_KEYS)} "
                             f"(valid: {', '.join(SEED_KEYS)})")
    parameter = table.get("parameter", "seed")
    if not isinstance(parameter, str):
        raise ValueError(f"{where}.parameter must be the name of the scene's seed parameter, got {parameter!r}")
    mode = table.get("mode", "per_run" if (given or parameter in scene_names) else "none")
    if mode not in SEED_MODES:
        raise ValueError(f"{where}.mode must be one of {', '.join(SEED_MODES)}, got {mode!r}{_suggest(mode, SEED_MODES)}")
    key = f"parameters.{parameter}"
    set_elsewhere = key in fixed or any(p.key == key for p in parameters)
    if set_elsewhere:
        if given and mode != "none":
            raise ValueError(f"{where}: {parameter!r} is also given in [set] or [vary]; set the seed in one place")
        return {"mode": "none", "start": None, "parameter": parameter}
    if mode == "none":
        return {"mode": "none", "start": None, "parameter": parameter}
    if parameter not in scene_names:
        raise ValueError(f"{where}: scene {spec.name!r} has no seed parameter {parameter!r}"
                         f"{_suggest(parameter, scene_names)}; give parameter = \"...\" or mode = \"none\"")
    start = table.get("start", base.parameters.get(parameter))
    if isinstance(start, bool) or not isinstance(start, int):
        raise ValueError(f"{where}.start must be an integer, got {start!r}")
    return {"mode": mode, "start": start, "parameter": parameter}


def load_sweep(path):
    """Read and validate a sweep file (TOML); see the module documentation for the format.

    Parameters
    ----------
    path : str or Path

    Returns
    -------
    Sweep
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"sweep file {str(path)!r} does not exist")
    text = path.read_text()
    try:
        document = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise ValueError(f"sweep file {str(path)!r} is not valid TOML: {error}") from None
    return parse_sweep(document, text=text, source=str(path))
