"""Reference pages generated from the code: scene-file parameters and output variables, as Markdown.

The documentation build (``docs/_ext/diskjet_docs.py``) writes these pages
from the same declarations that validate scene files and write the netCDF
files, so the reference cannot drift from the code:

- :func:`scene_reference`: every built-in scene of
  :data:`diskjet.scenes.SCENES` with every :class:`~diskjet.parameters.Parameter`
  (kind, default, allowed values, meaning), its code units and output units,
  and the ``[run]`` table (:data:`diskjet.scenes.RUN_PARAMETERS`);
- :func:`output_reference`: every variable of ``snapshots.nc``
  (:data:`diskjet.run.SNAPSHOT_VARIABLES`) and ``diagnostics.nc``
  (:data:`diskjet.diagnostics.VARIABLES`) with its dimensions, the units each
  scene writes it in (the spelling found in the file) and its meaning, the
  coordinates and the global attributes;
- :func:`scene_terms`: the physics each scene switches on (each scene is
  built at a small size, not run);
- :func:`toplevel_reference`: the names of ``import diskjet`` and where the
  API reference documents them.

Plain Python (no Sphinx): ``python -m diskjet._reference OUTDIR`` writes
``scenes.md``, ``output.md``, ``terms.md`` and ``toplevel.md`` to ``OUTDIR``;
``tests/test_docs_reference.py`` checks them against the code and against the
files of real runs.
"""
import re
import sys
from pathlib import Path

#: the coordinates of ``snapshots.nc``: name -> (dimensions, units, meaning)
SNAPSHOT_COORDINATES = {
    "time": ("snapshot", "the scene's output time unit", "simulated time of the snapshot"),
    "particle": ("particle", "", "stable particle id, 0 .. N-1 (the column of each particle in every snapshot)"),
    "axis": ("axis", "", "Cartesian axis: `x`, `y`, `z`"),
}

#: ``id`` is written by every run next to :data:`diskjet.run.SNAPSHOT_VARIABLES`
SNAPSHOT_ID = ("snapshot, particle", "", "stable particle id (-1: the particle was removed, e.g. accreted)")

#: the coordinates of ``diagnostics.nc``: name -> (dimensions, units, meaning)
DIAGNOSTICS_COORDINATES = {
    "time": ("time", "the scene's output time unit", "simulated time of the row"),
    "radius": ("radius", "the scene's output length unit",
               "cylindrical radius of the centres of the surface-density bins (`n_radial_bins` bins)"),
    "axis": ("axis", "", "Cartesian component of `momentum`: `x`, `y`, `z`"),
}

#: when a snapshot variable is written (the others are in every snapshot file)
WRITTEN_WHEN = {
    "density": "gas (scenes with hydrodynamics)",
    "smoothing_length": "gas (scenes with hydrodynamics)",
    "internal_energy": "gas: evolved (adiabatic) or `3/2 c_s^2` (isothermal) or `P / ((gamma-1) rho)` (polytropic)",
    "pressure": "gas (scenes with hydrodynamics)",
    "charge_to_mass": "charged particles (a magnetic field is switched on)",
}

#: global attributes of both files: name -> meaning
GLOBAL_ATTRIBUTES = {
    "Conventions": "`CF-1.10`",
    "title": "the scene's title",
    "source": "`diskjet` and its version",
    "history": "UTC time and command line of the run",
    "scene": "the scene file as given (with the `--set` overrides as comments)",
    "scene_resolved": "the fully resolved scene as TOML (every parameter, `[units]` and `[run]` setting, defaults "
                      "and overrides included): `diskjet run` of it repeats the run",
    "scene_name": "the built-in scene",
    "unit_system": "the code units (lengths, masses, times, the value of G, the code velocity)",
}


def _diagnostics_attributes():
    from .profiling import PASSES

    out = {"profile": "the run's wall time per pass as a text table (seconds, share), as `diskjet run` prints it"}
    for name, covers in PASSES.items():
        out[f"profile_{name}_seconds"] = f"wall-clock seconds in the `{name}` pass: {covers}"
    out["profile_total_seconds"] = "wall-clock seconds of the whole run (the passes, set-up and the rest)"
    return out


#: attributes of diagnostics.nc alone, written when the run ends: name -> meaning
DIAGNOSTICS_ATTRIBUTES = _diagnostics_attributes()


def _cell(text):
    """Text safe in a Markdown table cell: pipes escaped, asterisks escaped outside code spans."""
    parts = str(text).replace("\n", " ").split("`")
    parts = [part if k % 2 else part.replace("*", "\\*") for k, part in enumerate(parts)]
    return "`".join(parts).replace("|", "\\|")


def _table(header, rows):
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(_cell(c) for c in row) + " |" for row in rows]
    return lines


def _markdown(text):
    """reST inline markup of a docstring line as Markdown: roles and double backticks become code spans."""
    return re.sub(r":[\w:]+:`~?([^`]+)`", r"`\1`", text).replace("``", "`")


def _code(text):
    return f"`{text}`" if text not in ("", None) else ""


def parameter_default(parameter):
    """The default of a parameter as a scene file would write it (``required``; ``none`` when off or the scene's)."""
    if parameter.required:
        return "required"
    if parameter.default is None:
        return "none"
    if isinstance(parameter.default, bool):
        return "true" if parameter.default else "false"
    if isinstance(parameter.default, str):
        return f'"{parameter.default}"'
    return repr(parameter.default)


def parameter_allowed(parameter):
    """The values a parameter accepts, in words: its kind, bounds and choices."""
    if parameter.kind == "choice":
        return "one of " + ", ".join(f'"{c}"' for c in parameter.choices)
    words = {"number": "a number", "integer": "an integer", "boolean": "true or false", "string": "a string",
             "vector": "a vector"}
    text = words.get(parameter.kind, f"a Quantity string of {parameter.kind.replace('_', ' ')}")
    if parameter.minimum is not None:
        text += f" {'>' if parameter.strict else '>='} {parameter.minimum:g}"
    return text


def _unit_system(spec):
    from .units import UnitSystem

    return UnitSystem(**{k: v for k, v in spec.default_units.items() if v is not None})


def scene_units(name):
    """The code units and output units of a built-in scene.

    Returns
    -------
    (UnitSystem, dict)
        The scene's default code units, and physical kind -> unit string
        written into its files for every kind the scene names.
    """
    from .scenes import SCENES

    spec = SCENES[name]
    return _unit_system(spec), dict(spec.output_units)


def snapshot_unit(name, kind):
    """The unit string of physical ``kind`` in ``snapshots.nc`` of built-in scene ``name`` (as written)."""
    from .run import output_unit, unit_string
    from .scenes import load_scene

    scene = load_scene(name)
    return unit_string(output_unit(scene, kind, scene.units))


def diagnostics_unit(name, kind):
    """The unit string of diagnostics ``kind`` in ``diagnostics.nc`` of built-in scene ``name`` (as written)."""
    from .run import diagnostic_unit, unit_string
    from .scenes import load_scene

    scene = load_scene(name)
    return unit_string(diagnostic_unit(scene, kind, scene.units)[0])


def _parameter_rows(parameters):
    return [(f"`{p.name}`", p.kind, _code(parameter_default(p)), parameter_allowed(p), p.doc) for p in parameters]


def scene_reference():
    """Markdown reference of the scene file: every key, every scene, every parameter.

    Returns
    -------
    str
        MyST Markdown (tables); level-2 headings per scene, labelled
        ``scene-NAME`` for cross-references.
    """
    from .scenes import RUN_PARAMETERS, SCENES
    from .scenes.registry import RENAMED_RUN_KEYS, TOP_LEVEL_KEYS, UNIT_KEYS

    lines = ["## The file", "",
             "A scene file is TOML. Top-level keys: " + ", ".join(f"`{k}`" for k in TOP_LEVEL_KEYS) + ".",
             "`scene` names a built-in scene (below), `variant` one of its variants (named settings listed with "
             "the scene, under the file's own); `[parameters]` holds that scene's parameters, `[run]` "
             "the run settings shared by every scene and `[units]` the code units "
             "(keys " + ", ".join(f"`{k}`" for k in UNIT_KEYS) + "; omit `time` for G = 1). "
             "Physical values are Quantity strings in any unit of the right dimension (`\"1.5 AU\"`, "
             "`\"2e-3 solMass\"`, `\"-1 mG\"`); a plain number where units are needed, a wrong dimension "
             "or an unknown key is an error that names the parameter. The same keys work as "
             "`diskjet run --set key=value` (bare names are looked up in the scene's parameters, then in `[run]`) "
             "and as keyword arguments of `diskjet.make_scene` (Quantities).", "",
             "(run-table)=", "## `[run]`: every scene", "",
             "The time-step settings are the parameters of `diskjet.TimeStepping`, under the same names. "
             "Former names, still read with a warning: "
             + ", ".join(f"`{old}` (now `{new}`)" for old, new in RENAMED_RUN_KEYS.items()) + ".", ""]
    lines += _table(["key", "kind", "default", "accepts", "meaning"], _parameter_rows(RUN_PARAMETERS))
    lines.append("")
    for name, spec in SCENES.items():
        units, output = scene_units(name)
        lines += [f"(scene-{name})=", f"## `{name}`", "", spec.doc[0].upper() + spec.doc[1:] + ".", "",
                  f"- {units.describe()}",
                  f"- default `t_end`: `{spec.default_t_end}`",
                  "- output units: " + (", ".join(f"{kind.replace('_', ' ')} `{unit}`"
                                                  for kind, unit in output.items()) or "the code units"),
                  f"- diagnostics time series (`diagnostics.nc`): {'yes' if spec.diagnostics else 'no'}", ""]
        lines += _table(["parameter", "kind", "default", "accepts", "meaning"], _parameter_rows(spec.parameters))
        lines.append("")
        if spec.variants:
            lines += [f"(scene-{name}-variants)=", f"### Variants of `{name}`", "",
                      f"Named settings (`variant = \"NAME\"` in the file, `diskjet run --variant NAME`, "
                      f"`make_scene(\"{name}\", variant=\"NAME\")`; the file's own values win):", ""]
            lines += _table(["variant", "runs", "sets"],
                            [(f"`{v.name}`", v.doc, ", ".join(_code(f"{key} = {value!r}") for key, value in
                                                              {**v.parameters, **{f"run.{k}": x for k, x in
                                                                                  v.run.items()}}.items()))
                             for v in spec.variants.values()])
            lines.append("")
    return "\n".join(lines) + "\n"


def _by_scene(unit_of, kind):
    """``unit (scene, scene); unit (scene)``: the scenes that name an output unit for ``kind``, grouped by unit."""
    from .scenes import SCENES

    groups = {}
    others = []
    for name, spec in SCENES.items():
        if kind in spec.output_units:
            groups.setdefault(unit_of(name), []).append(name)
        else:
            others.append(name)
    text = "; ".join(f"{_code(unit) or 'dimensionless'} ({', '.join(names)})" for unit, names in groups.items())
    if others:
        text += ("; " if text else "") + "the code unit in the other scenes"
    return text


def output_reference():
    """Markdown reference of ``snapshots.nc`` and ``diagnostics.nc``: every variable, its units and meaning.

    Returns
    -------
    str
        MyST Markdown; the units are the strings found in the files of each
        built-in scene (run with its default units).
    """
    from .diagnostics import FIXED_AXES, PROFILES, VARIABLES
    from .io.snapshots import VECTOR
    import numpy as np

    from .io.snapshots import CHUNK_PARTICLES
    from .run import DIAGNOSTICS_FILE, SNAPSHOT_FILE, SNAPSHOT_FLOAT, SNAPSHOT_VARIABLES
    from .scenes import SCENES

    float_type = np.dtype(SNAPSHOT_FLOAT).name
    lines = ["(output-snapshots)=", f"## `{SNAPSHOT_FILE}`: particle snapshots", "",
             "Dimensions `snapshot` (unlimited), `particle` (N), `axis` (3). A particle that left the run "
             "(accreted, escaped) keeps fill values (NaN, id -1) in its column.", "",
             f"The float variables are {float_type} (`diskjet.run.SNAPSHOT_FLOAT`): snapshots are output only, "
             + ("so single precision (about 7 significant digits, values up to 3.4e38 in the file's unit) keeps "
                "the file and the memory of reading it back at half; " if float_type == "float32" else "")
             + "checkpoints (`checkpoint.npz`) hold every value as the run has it, float64, so that a restart "
             "continues bit for bit. `diskjet.read_snapshot` and `diskjet.io.snapshots.quantity` give float64 "
             f"Quantities. Each variable is written in chunks of one snapshot and at most {CHUNK_PARTICLES} "
             "particles; the values that repeat from particle to particle (ids, masses, charge-to-mass "
             "ratios) are zlib-compressed, the others (position, velocity, density, smoothing length ...) "
             "stored as they are (compression saved a fifth or a sixth of their bytes at thirty times the cost "
             "of writing them).", "",
             "### Coordinates", ""]
    rows = []
    for name, (dims, units, meaning) in SNAPSHOT_COORDINATES.items():
        rows.append((f"`{name}`", dims, units, meaning))
    lines += _table(["name", "dimensions", "units", "meaning"], rows)
    lines += ["", "### Variables", ""]
    rows = [("`id`", SNAPSHOT_ID[0], "", SNAPSHOT_ID[2], "always", "int64")]
    for name, (kind, physical, long_name) in SNAPSHOT_VARIABLES.items():
        dims = "snapshot, particle, axis" if kind == VECTOR else "snapshot, particle"
        units = _by_scene(lambda scene, physical=physical: snapshot_unit(scene, physical), physical)
        rows.append((f"`{name}`", dims, f"{physical.replace('_', ' ')}: {units}", long_name,
                     WRITTEN_WHEN.get(name, "always"), float_type))
    lines += _table(["name", "dimensions", "units (scenes)", "meaning", "written for", "type"], rows)
    with_diagnostics = [name for name, spec in SCENES.items() if spec.diagnostics is not None]
    lines += ["", "(output-diagnostics)=", f"## `{DIAGNOSTICS_FILE}`: the disk and jet time series", "",
              "Written by the scenes with diagnostics (" + ", ".join(f"`{n}`" for n in with_diagnostics) + "), "
              "`diagnostics_per_snapshot` rows per snapshot interval, synced row by row. Dimensions `time` "
              "(unlimited), `radius`, `axis`. Read it with `diskjet.open_run(OUTDIR)` and get Quantities with "
              "`ds.diskjet.quantity(name)`.", "", "### Coordinates", ""]
    rows = [(f"`{name}`", dims, units, meaning) for name, (dims, units, meaning) in DIAGNOSTICS_COORDINATES.items()]
    lines += _table(["name", "dimensions", "units", "meaning"], rows)
    for axis in FIXED_AXES:
        if axis not in DIAGNOSTICS_COORDINATES:
            raise RuntimeError(f"the fixed axis {axis!r} of diagnostics.nc needs a line in DIAGNOSTICS_COORDINATES")
    lines += ["", "### Variables", ""]
    rows = []
    for name, (kind, long_name) in VARIABLES.items():
        dims = "time" + (f", {PROFILES[name]}" if name in PROFILES else "")
        units = "; ".join(f"{_code(diagnostics_unit(scene, kind)) or 'dimensionless'}"
                          + (f" ({scene})" if len(with_diagnostics) > 1 else "") for scene in with_diagnostics)
        rows.append((f"`{name}`", dims, units, kind.replace("_", " "), long_name))
    lines += _table(["name", "dimensions", "units", "kind", "meaning"], rows)
    lines += ["", "(output-attributes)=", "## Global attributes (both files)", ""]
    lines += _table(["attribute", "meaning"], [(f"`{k}`", v) for k, v in GLOBAL_ATTRIBUTES.items()])
    lines += ["", "(output-profile)=", "## Timing attributes (diagnostics.nc)", "",
              "Written when the run ends (also after a failure or a signal), and rewritten by a restart with the "
              "time of every session added up.", ""]
    lines += _table(["attribute", "meaning"], [(f"`{k}`", v) for k, v in DIAGNOSTICS_ATTRIBUTES.items()])
    return "\n".join(lines) + "\n"


def _small_overrides(spec):
    # the fewest particles that still build: which terms a scene switches on does not depend on resolution
    out = []
    for p in spec.parameters:
        if p.kind == "integer" and p.name.startswith("n_") and isinstance(p.default, int):
            out.append(f"{p.name}={min(p.default, 200 if p.name == 'n_particles' else 8)}")
    return out


def _terms(sim):
    """The physics a built Simulation runs, in words, with the equation numbers of the physics page."""
    hydro = sim.hydro
    if hydro is None:
        eos = viscosity = conductivity = energy = "-"
    else:
        eos = f"{type(hydro.eos).__name__} (3.{_EOS_EQUATION.get(type(hydro.eos).__name__, '?')})"
        visc = hydro.viscosity
        if visc is None:
            viscosity = "-"
        elif visc.switch == "shakura_sunyaev":
            viscosity = f"Shakura-Sunyaev, alpha_SS = {visc.alpha_ss:g} (5.6-5.7)"
        elif visc.switch == "morris_monaghan":
            viscosity = f"Morris-Monaghan switch, alpha {visc.alpha_min:g}-{visc.alpha:g} (5.1-5.4)"
        else:
            viscosity = f"constant alpha = {visc.alpha:g} (5.1-5.3)"
        conductivity = "-" if hydro.conductivity is None else f"alpha_u = {hydro.conductivity.alpha_u:g} (5.5)"
        energy = "evolved (4.2)" if hydro.evolves_energy else "-"
    gravity = []
    if sim.central_mass is not None:
        gravity.append(f"central mass, {len(sim.central_mass.sinks_given)} sink(s) (7.1, 7.4)")
    if sim.self_gravity is not None:
        gravity.append(f"self-gravity, {sim.self_gravity.method} (7.1-7.3)")
    if sim.field is None:
        field = "-"
    else:
        shape = getattr(sim.field, "field", sim.field)
        # rotating field lines carry the electric field of (8.6)-(8.7), lines carried by a moving star that of (8.8)
        rotates = hasattr(shape, "rotation_code") and shape.rotation_code(sim.units) is not None
        equations = "8.1-8.7" if rotates else "8.1-8.5"
        if getattr(sim.field, "centre", "origin") == "central_mass":
            field = f"{type(shape).__name__} on the central sink ({'8.1-8.8' if rotates else equations + ', 8.8'})"
        else:
            field = f"{type(shape).__name__} ({equations})"
    boundary = "-" if sim.boundary is None else type(sim.boundary).__name__
    return eos, viscosity, conductivity, energy, "; ".join(gravity) or "-", field, boundary


_EOS_EQUATION = {"Isothermal": 1, "LocallyIsothermal": 2, "Adiabatic": 3, "Polytropic": 4}


def scene_terms():
    """Markdown table of the physics each built-in scene switches on at its defaults (built, not run).

    Returns
    -------
    str
        One row per scene of :data:`diskjet.scenes.SCENES`: equation of state,
        viscosity, conductivity, energy equation, gravity, magnetic field and
        boundary, with the equation numbers of the physics page.
    """
    from .scenes import SCENES, load_scene

    rows = []
    for name, spec in SCENES.items():
        sim = load_scene(name, _small_overrides(spec)).build()
        rows.append((f"{{ref}}`{name} <scene-{name}>`",) + _terms(sim))
    header = ["scene", "equation of state", "viscosity", "conductivity", "energy equation", "gravity",
              "magnetic field", "boundary"]
    return "\n".join(_table(header, rows)) + "\n"


def public_modules():
    """Names of the public modules of the package (no part of the dotted name starts with ``_``)."""
    import pkgutil

    import diskjet

    names = [m.name for m in pkgutil.walk_packages(diskjet.__path__, "diskjet.")]
    return ["diskjet"] + sorted(n for n in names if not any(part.startswith("_") for part in n.split(".")))


def canonical_name(obj):
    """``module.qualname`` of a class or function, where the API reference documents it."""
    target = getattr(obj, "py_func", obj)  # a Numba dispatcher: the function it compiles
    return f"{target.__module__}.{target.__qualname__}"


def toplevel_reference():
    """Markdown table of the names ``import diskjet`` gives, each linked to its documentation.

    Returns
    -------
    str
        One row per name of ``diskjet.__all__`` (except ``__version__``):
        name, the first line of its docstring, the module that defines it.
    """
    import inspect

    import diskjet

    rows = []
    for name in diskjet.__all__:
        obj = getattr(diskjet, name)
        if not (inspect.isclass(obj) or callable(obj)):
            continue
        summary = _markdown((inspect.getdoc(obj) or "").split("\n\n")[0].replace("\n", " "))
        rows.append((f"{{py:obj}}`diskjet.{name} <{canonical_name(obj)}>`", summary, f"`{obj.__module__}`"))
    return "\n".join(_table(["name", "what", "defined in"], rows)) + "\n"


def write_pages(outdir):
    """Write the generated pages (Markdown bodies without a title) into ``outdir``; returns their paths.

    ``scenes.md`` (:func:`scene_reference`), ``output.md``
    (:func:`output_reference`), ``terms.md`` (:func:`scene_terms`) and
    ``toplevel.md`` (:func:`toplevel_reference`); a page whose text is
    unchanged is not rewritten.
    """
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    paths = []
    pages = (("scenes.md", scene_reference()), ("output.md", output_reference()), ("terms.md", scene_terms()),
             ("toplevel.md", toplevel_reference()))
    for filename, text in pages:
        path = outdir / filename
        if not path.exists() or path.read_text(encoding="utf-8") != text:  # unchanged pages keep their time
            path.write_text(text, encoding="utf-8")
        paths.append(path)
    return paths


if __name__ == "__main__":
    for written in write_pages(sys.argv[1] if len(sys.argv) > 1 else "."):
        print(f"wrote {written}")
