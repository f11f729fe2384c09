"""The report of a benchmark run: one Markdown page with every table, the figures and the targets.

:func:`targets` reads the numbers the project's performance targets are about
out of the sections that ran; :func:`write_report` writes
``OUTDIR/benchmarks.md`` (the figures are already in ``OUTDIR``).
"""
import datetime
import math
import os

from .common import Table, machine_line

__all__ = ["TARGETS", "targets", "render", "write_report"]

#: the targets: key -> (what, threshold text)
TARGETS = {
    "hydro_rate": ("hydro + sink gravity step, N = 1e5, 2 threads", ">= 3e5 particle updates/s"),
    "gravity_rate": ("the same with tree self-gravity", ">= 1.5e5 particle updates/s"),
    "thread_speedup": ("2 threads against 1 on the hydro step, N = 1e5", ">= 1.7x faster"),
    "slope": ("step time against N (log-log slope)", "near 1 (O(N log N))"),
    "memory": ("peak memory beyond the baseline, N = 1e6", "<= 1 KiB (1024 B) per particle"),
    "first_step": ("second run: process start to first completed step", "<= 5 s"),
    "pysph": ("shock tube: particle-update rate against PySPH at equal or smaller L1 error", ">= 10x"),
    "sod_l1_128": ("shock tube: L1 density error at spacing 1/128 (n_x = 128), cubic and quintic",
                   "<= 0.0097 g/cm3"),
    "sod_l1_256": ("shock tube: L1 density error at spacing 1/256 (n_x = 256), cubic and quintic", "<= 0.006 g/cm3"),
    "sod_phantom": ("shock tube: wall time at Phantom's L1 density errors (0.0172 in 22.6 s, 0.0097 in 83 s, "
                    "2 threads)", "below Phantom's (ratio > 1)"),
    "rebound_tree": ("tree gravity against REBOUND's tree at equal or smaller force error", ">= 1x (no slower)"),
    "phantom_wall_1e5": ("Phantom's default disc, whole `diskjet run`, N = 1e5 to 15.92 yr",
                         "<= 15 s (Phantom 2026.0.1: 75.8 s, run alone)"),
    "phantom_wall_1e6": ("the same disc, N = 1e6 to 1.592 yr", "<= 38 s (Phantom: 190 s)"),
    "phantom_memory": ("the same run: peak resident memory, N = 1e6", "<= 600 MB (Phantom: 366 MB)"),
}


def _closest(rows, n):
    return min(rows, key=lambda r: abs(math.log(r["n"] / n))) if rows else None


def _near(row, n):
    # a target at N is judged only on a run within a factor 1.5 of that N
    return row is not None and abs(math.log(row["n"] / n)) <= math.log(1.5)


def _step(result, threads):
    return next((s for s in result["steps"] if s["threads"] == threads), None)


def _load(section):
    return f"{section.load[0]:.1f} / {section.load[1]:.1f}"


def targets(sections):
    """Rows of the target table: the measured value of each target, with its N, threads and load.

    Parameters
    ----------
    sections : dict
        Family name -> :class:`~diskjet.bench.common.Section`.

    Returns
    -------
    list of tuple
        ``(key, measured text, N, threads, load text, verdict)``; verdict is
        "met", "not met", "not measured" or "not judged" (measured at
        another N than the target's).
    """
    rows = []

    def add(key, value, n, threads, section, met):
        if met is None:
            verdict = "not measured" if value == "-" else "not judged (not measured at the target's N)"
        else:
            verdict = "met" if met else "not met"
        rows.append((key, value, n, threads, _load(section) if section else "-", verdict))

    scaling = sections.get("scaling")
    plain = [r for r in scaling.results["results"] if not r["self_gravity"]] if scaling else []
    gravity = [r for r in scaling.results["results"] if r["self_gravity"]] if scaling else []
    hydro = _closest(plain, 1e5)
    two = _step(hydro, 2) if hydro else None
    one = _step(hydro, 1) if hydro else None
    at_target = _near(hydro, 1e5)
    add("hydro_rate", f"{two['rate']:.3g} updates/s" if two else "-", hydro["n"] if hydro else "-",
        2 if two else "-", scaling, (two["rate"] >= 3e5) if (two and at_target) else None)
    g = _closest(gravity, 1e5)
    g2 = _step(g, 2) if g else None
    add("gravity_rate", f"{g2['rate']:.3g} updates/s" if g2 else "-", g["n"] if g else "-", 2 if g2 else "-",
        scaling, (g2["rate"] >= 1.5e5) if (g2 and _near(g, 1e5)) else None)
    speedup = one["seconds"] / two["seconds"] if (one and two) else None
    busy = scaling is not None and min(scaling.load) >= (os.cpu_count() or 1)
    add("thread_speedup", f"{speedup:.2f}x" if speedup else "-", hydro["n"] if hydro else "-",
        "1 and 2", scaling, (speedup >= 1.7) if (speedup and at_target and not busy) else None)
    if busy and speedup:
        rows[-1] = rows[-1][:-1] + (f"not judged (load {min(scaling.load):.1f} on {os.cpu_count()} cores: "
                                    f"no free core for the second thread)",)
    if scaling and scaling.results["slopes"]:
        slopes = scaling.results["slopes"]
        span = f"{plain[0]['n']}-{plain[-1]['n']}" if plain else "-"
        text = ", ".join(f"{v:.2f} ({t} thr.)" for t, v in slopes.items())
        ok = all(0.8 <= v <= 1.3 for v in slopes.values() if math.isfinite(v))
        add("slope", text, span, "/".join(map(str, slopes)), scaling, ok)
    else:
        add("slope", "-", "-", "-", None, None)
    big = max(plain, key=lambda r: r["n"]) if plain else None
    add("memory", f"{big['bytes_per_particle']:.0f} B/particle (stepping alone {big['step_bytes_per_particle']:.0f})"
        if big else "-", big["n"] if big else "-", "/".join(str(s["threads"]) for s in big["steps"]) if big else "-",
        scaling, (big["bytes_per_particle"] <= 1024) if _near(big, 1e6) else None)
    startup = sections.get("startup")
    runs = startup.results["runs"] if startup else []
    second = runs[1] if len(runs) > 1 else None
    add("first_step", f"{second['first_step_seconds']:.2f} s (first run {runs[0]['first_step_seconds']:.2f} s)"
        if second else "-", second["n"] if second else "-", "all", startup,
        (second["first_step_seconds"] <= 5.0) if second else None)
    shock = sections.get("shock_tube")
    ratio = shock.results.get("pysph_rate_ratio") if shock else None
    if ratio is not None:
        add("pysph", f"{ratio:.1f}x", "see table", shock.results["threads"], shock, ratio >= 10)
    else:
        add("pysph", shock.results.get("pysph_note", "-") if shock else "-", "-", "-", shock, None)
    for key, n_x, threshold in (("sod_l1_128", 128, 0.0097), ("sod_l1_256", 256, 0.006)):
        found = [r for r in shock.results["rows"] if r["n_x"] == n_x] if shock else []
        text = ", ".join(f"{r.get('kernel', 'cubic')} {r['l1_density']:.4f} (N={r['n']})" for r in found) or "-"
        add(key, text, n_x if found else "-", shock.results["threads"] if found else "-", shock,
            all(r["l1_density"] <= threshold for r in found) if found else None)
    compared = shock.results.get("phantom", []) if shock else []
    if any(c["ratio"] is not None for c in compared):
        by_spacing = {}
        for c in compared:
            by_spacing.setdefault(c["spacing"], []).append(c)
        parts, met = [], True
        for spacing, entries in by_spacing.items():
            parts.append(f"1/{round(1.0 / spacing)}: " + ", ".join(
                f"{c['kernel']} {c['ratio']:.1f}x" if c["ratio"] is not None else f"{c['kernel']} none as accurate"
                for c in entries))
            met = met and any(c["ratio"] is not None and c["ratio"] > 1.0 for c in entries)
        same_threads = shock.results["threads"] == 2
        add("sod_phantom", "; ".join(parts), "see table", shock.results["threads"], shock, met if same_threads else None)
        if not same_threads:
            rows[-1] = rows[-1][:-1] + ("not judged (Phantom's figures are for 2 threads)",)
    else:
        add("sod_phantom", "-", "-", "-", shock, None)
    grav = sections.get("gravity")
    if grav and grav.results["rebound_ratio"]:
        text = ", ".join(f"{r['ratio']:.1f}x (N={r['n']}, {r['threads']} thr.)" for r in grav.results["rebound_ratio"])
        ok = all(r["ratio"] >= 1.0 for r in grav.results["rebound_ratio"])
        add("rebound_tree", text, "see table", "1 and 2", grav, ok)
    else:
        add("rebound_tree", "-", "-", "-", grav, None)
    disc = sections.get("phantom_disc")
    disc_rows = {r["n"]: r for r in disc.results["rows"]} if disc else {}
    for key, n in (("phantom_wall_1e5", 100_000), ("phantom_wall_1e6", 1_000_000)):
        r = disc_rows.get(n)
        judged = r is not None and r["wall_verdict"] in ("met", "not met")
        add(key, f"{r['seconds']:.1f} s (median of {r['runs']}; t_end {r['t_end']:g} yr)" if r else "-",
            n if r else "-", r["threads"] if r else "-", disc, (r["wall_verdict"] == "met") if judged else None)
    r = disc_rows.get(1_000_000)
    add("phantom_memory", f"{r['peak_bytes'] / 1e6:.0f} MB ({r['bytes_per_particle']:.0f} B/particle)" if r else "-",
        r["n"] if r else "-", r["threads"] if r else "-", disc, (r["peak_bytes"] <= 600e6) if r else None)
    return rows


def render(sections, command, config, started, finished):
    """The report page as Markdown.

    Parameters
    ----------
    sections : dict
        Family name -> Section, in the order they ran.
    command : str
        The command that reproduces the run.
    config : BenchConfig
    started, finished : datetime.datetime
        When the run began and ended.

    Returns
    -------
    str
    """
    lines = ["# Benchmark suite", "",
             f"Last written by `{command}` on {started:%Y-%m-%d} "
             f"({(finished - started).total_seconds() / 60:.1f} min): {machine_line()}. Each section says when and "
             "by which command it was measured.", "",
             "Timings are the fastest of the repeats (other processes only ever add time); errors are "
             "deterministic. The machine is shared: the 1-minute load average at the start and the end of each "
             "family is given, and with a load above the core count the timings are upper bounds on the cost "
             "(rates are lower bounds). Benchmarks are not tests: nothing here is asserted.", ""]
    table = Table("Thresholds and measured values",
                  ["target", "threshold", "measured", "N", "threads", "load (start / end)", "verdict"])
    for key, value, n, threads, load, verdict in targets(sections):
        what, threshold = TARGETS[key]
        table.add(what, threshold, value, n, threads, load, verdict)
    lines += ["## Targets", "", table.to_markdown()]
    for section in sections.values():
        measured = f"Measured {section.date.replace('T', ' ')} by `{section.command}`. " if section.command else ""
        lines += [f"## {section.title}", "",
                  f"{measured}Load average {section.load[0]:.2f} at the start, {section.load[1]:.2f} at the end; "
                  f"{section.seconds:.0f} s.", ""]
        if section.text:
            lines += [section.text, ""]
        for t in section.tables:
            lines.append(t.to_markdown())
        for figure in section.figures:
            lines += [f"![{figure.stem.replace('_', ' ')}]({figure.name})", ""]
    commands = list(dict.fromkeys([s.command for s in sections.values() if s.command] or [command]))
    lines += ["## Reproduce", ""] + [f"- `{c}`" for c in commands] + [""]
    return "\n".join(lines)


def write_report(sections, outdir, command, config, started, finished=None):
    """Write ``outdir/benchmarks.md`` and return its path.

    Parameters
    ----------
    sections : dict
        Family name -> Section.
    outdir : pathlib.Path
    command : str
    config : BenchConfig
    started : datetime.datetime
    finished : datetime.datetime, optional
        Default: now.

    Returns
    -------
    pathlib.Path
    """
    finished = finished or datetime.datetime.now()
    os.makedirs(outdir, exist_ok=True)
    path = outdir / "benchmarks.md"
    tmp = path.with_suffix(".md.tmp")
    tmp.write_text(render(sections, command, config, started, finished), encoding="utf-8")
    tmp.replace(path)
    return path
