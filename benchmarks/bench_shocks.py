"""What limits the convergence of the Sod shock tube: one candidate change at a time, at two resolutions.

Run with ``python -m benchmarks.bench_shocks [--sizes 64 128] [--threads 1] [--only NAME ...]``.

Each candidate is the ``shock_tube`` scene (Sod 1978, t = 0.2 s; the cubic
kernel at h_fact 1.2 unless a candidate says otherwise) with some overrides,
or with its initial internal energies changed after the first density pass
(the set-up candidates), run at each ``n_x`` of ``--sizes``
(spacing ``1 / n_x`` on the dense side).  The error is the L1 density error
of :func:`diskjet.validation.riemann.binned_l1` (bins of 0.01 over
``|x| < 0.4``, bin means against the exact solution at the bin centres); the
order is ``log2`` of the ratio of the errors at successive sizes.  Prints a
Markdown table (the one of ``docs/performance/shocks.md``) and, with
``--json``, writes the rows to a file.  The wall time is that of
``Simulation.evolve`` on a shared machine, with the CPU time of the process
next to it.
"""
import argparse
import json
import math
import os
import sys
import time

import numpy as np

SOD = (1.0, 0.0, 1.0, 0.125, 0.0, 0.1)
GAMMA = 1.4

FORMER = ['lattice="fcc"', "alpha_u=1"]

#: name -> (what it tests, scene overrides, set-up change of the internal energy or None)
CANDIDATES = {
    "former": ("the former set-up: fcc lattice (a cube axis along x), cubic, conductivity alpha_u = 1",
               FORMER, None),
    "fcc-no-conductivity": ("fcc, conductivity off", ['lattice="fcc"', "alpha_u=0"], None),
    "fcc-alpha-min-0": ("fcc, conductivity on, viscosity switch floor 0", FORMER + ["alpha_min=0"], None),
    "fcc-quintic": ("fcc, quintic kernel (h_fact 1.0), conductivity on", FORMER + ['kernel="quintic"'], None),
    "hcp": ("hcp lattice (rows along x), cubic, conductivity on", ["alpha_u=1"], None),
    "hcp-no-conductivity": ("hcp, cubic, conductivity off", ["alpha_u=0"], None),
    "hcp-conductivity-0.25": ("hcp, cubic, alpha_u = 0.25", ["alpha_u=0.25"], None),
    "hcp-alpha-min-0": ("hcp, cubic, conductivity off, viscosity switch floor 0", ["alpha_u=0", "alpha_min=0"],
                        None),
    "hcp-alpha-1": ("hcp, cubic, conductivity off, constant alpha = 1 (no switch)", ["alpha_u=0", "alpha_min=1"],
                    None),
    "hcp-h-fact-1.3": ("hcp, cubic, conductivity off, h_fact 1.3", ["alpha_u=0", "h_fact=1.3"], None),
    "hcp-h-fact-1.4": ("hcp, cubic, conductivity off, h_fact 1.4", ["alpha_u=0", "h_fact=1.4"], None),
    "hcp-half-steps": ("hcp, cubic, conductivity off, Courant 0.15 and force factor 0.125",
                       ["alpha_u=0", "run.courant=0.15", "run.force=0.125"], None),
    "hcp-matched-light": ("hcp, cubic, conductivity off, light side's u from its SPH density so that P = 0.1",
                          ["alpha_u=0"], "matched-light"),
    "hcp-matched": ("hcp, cubic, conductivity off, every u from the SPH density so that P is the sharp step",
                    ["alpha_u=0"], "matched"),
    "hcp-smoothed-pressure": ("hcp, cubic, conductivity off, P smoothed over 1.5 spacings (tanh), u from the "
                              "SPH density", ["alpha_u=0"], "smoothed"),
    "hcp-wide": ("hcp, cubic, conductivity off, cross-section n_yz = 24 (twice the default's)",
                 ["alpha_u=0", "n_yz=24"], None),
    "hcp-quintic-conductivity": ("hcp, quintic (h_fact 1.0), conductivity on", ['kernel="quintic"', "alpha_u=1"],
                                 None),
    "hcp-quintic": ("hcp, quintic (h_fact 1.0), conductivity off", ['kernel="quintic"', "alpha_u=0"], None),
}


def stretched_lattice_errors(lattice, kernel, h_fact, stretch, cells=10):
    """SPH density and x-gradient errors of a lattice stretched along x by ``stretch`` (a static check).

    A periodic block of the lattice (nearest-neighbour spacing 1 before the
    stretch) with equal masses; for one particle, ``h`` is solved from
    ``rho = m (h_fact / h)^3`` and the gradient of a linear pressure field is
    taken in the grad-h form ``-(1 / Omega rho) sum_j m_j (x_ij^2 / r) W'(r)``,
    which is 1 in the continuum.  Returns ``(rho_sph / rho - 1, gradient - 1)``.
    """
    from diskjet.core.kernels import KERNEL_IDS, kernel_table
    from diskjet.scenes.lattice import close_packed_lattice, hexagonal_close_packed

    if lattice == "hcp":
        extent = np.array([2 * cells, 2 * cells * np.sqrt(3.0) / 2.0, 2 * cells * np.sqrt(2.0 / 3.0)])
        pos, volume = hexagonal_close_packed(np.zeros(3), extent, (2 * cells, 2 * cells, 2 * cells))
    else:
        extent = np.full(3, cells * np.sqrt(2.0))
        pos, volume = close_packed_lattice(np.zeros(3), extent, (cells, cells, cells))
    pos = pos * np.array([stretch, 1.0, 1.0])
    extent = extent * np.array([stretch, 1.0, 1.0])
    volume *= stretch
    kernel = KERNEL_IDS[kernel]
    i = int(np.argmin(((pos - 0.5 * extent) ** 2).sum(axis=1)))
    d = pos - pos[i]
    d -= extent * np.round(d / extent)
    r = np.sqrt((d ** 2).sum(axis=1))
    mass = volume  # density 1
    h = h_fact * volume ** (1.0 / 3.0)
    for _ in range(100):
        w, _ = kernel_table(kernel, r / h)
        rho = mass * w.sum() / h ** 3
        h_new = h_fact * (mass / rho) ** (1.0 / 3.0)
        if abs(h_new - h) < 1e-13 * h:
            break
        h = 0.5 * (h + h_new)
    q = r / h
    w, dw = kernel_table(kernel, q)
    omega = 1.0 + h / (3.0 * rho) * mass * (-(3.0 * w + q * dw) / h ** 4).sum()
    near = r > 0
    gradient = -(mass * d[near, 0] ** 2 / r[near] * dw[near] / h ** 4).sum() / (omega * rho)
    return rho - 1.0, gradient - 1.0


def lattice_table():
    """Markdown table of :func:`stretched_lattice_errors` for the lattices and kernels of the comparison."""
    stretches = (1.0, 1.5, 2.0, 2.35)
    lines = ["| lattice | kernel (h_fact) | " + " | ".join(f"gradient error, stretch {s}" for s in stretches)
             + " | largest over stretch 1-2.4 |", "|" + "---|" * (3 + len(stretches))]
    for lattice, kernel, h_fact in (("fcc", "cubic", 1.2), ("fcc", "quintic", 1.0), ("hcp", "cubic", 1.2),
                                    ("hcp", "cubic", 1.3), ("hcp", "quintic", 1.0)):
        cells = [f"{stretched_lattice_errors(lattice, kernel, h_fact, s)[1]:+.4f}" for s in stretches]
        worst = max(abs(stretched_lattice_errors(lattice, kernel, h_fact, s)[1]) for s in np.linspace(1.0, 2.4, 29))
        lines.append(f"| {lattice} | {kernel} ({h_fact}) | " + " | ".join(cells) + f" | {worst:.4f} |")
    return "\n".join(lines)


def set_up(sim, change, n_x):
    """Change the initial internal energies after the first density pass (code units are cgs here)."""
    sim.initialise()
    s = sim.state
    x = s["position"][:, 0]
    light = x > 0.0
    if change == "smoothed":
        # signed distance to the nearer interface (x = 0, or x = +-1 across the periodic boundary), > 0 on the
        # light side
        d = np.where(np.abs(x) <= 0.5, x, np.sign(x) * (1.0 - np.abs(x)))
        pressure = 0.55 - 0.45 * np.tanh(d / (1.5 / n_x))
    else:
        pressure = np.where(light, SOD[5], SOD[2])
    matched = pressure / ((GAMMA - 1.0) * s["density"])
    s["internal_energy"][:] = np.where(light, matched, s["internal_energy"]) if change == "matched-light" else matched
    sim.mark_initialised(False)  # the first forces again, with these energies


def pinned_h_fact(overrides):
    """A candidate's overrides with the cubic kernel's h_fact pinned to 1.2, unless they set it.

    The candidates were measured against the cubic kernel at its general h_fact
    1.2; the scene has since taken 1.3 for it (the ``hcp-h-fact-1.3`` row).
    """
    if any(o.startswith("h_fact=") for o in overrides) or any(o.startswith("kernel=") for o in overrides):
        return list(overrides)
    return [*overrides, "h_fact=1.2"]


def run(name, n_x):
    """One candidate at one size: a dict of N, n_yz, steps, times and the L1 errors."""
    from diskjet.scenes import load_scene
    from diskjet.validation.riemann import binned_l1

    _, overrides, change = CANDIDATES[name]
    scene = load_scene("shock_tube", overrides=[f"n_x={n_x}", *pinned_h_fact(overrides)])
    sim = scene.build()
    if change is not None:
        set_up(sim, change, n_x)
    started, cpu = time.perf_counter(), time.process_time()
    sim.evolve(scene.t_end)
    seconds, cpu = time.perf_counter() - started, time.process_time() - cpu
    s = sim.state
    errors = binned_l1(s["position"][:, 0], (s["density"], s["velocity"][:, 0], s["pressure"]),
                       scene.t_end.to_value("s"), SOD, GAMMA)
    return {"candidate": name, "n_x": n_x, "n": sim.n, "n_yz": scene.parameters["n_yz"], "steps": sim.steps_taken,
            "seconds": seconds, "cpu_seconds": cpu, "l1_density": errors[0], "l1_velocity": errors[1],
            "l1_pressure": errors[2]}


def table(rows, sizes, threads):
    """Markdown table: one line per candidate, N, L1 and times at each size, and the order."""
    head = ["candidate", "what changes"]
    for n_x in sizes:
        head += [f"N (n_x={n_x})", f"L1 rho (1/{n_x})", f"wall [s] (1/{n_x})", f"CPU [s] (1/{n_x})"]
    head += ["order", "threads"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for name, (what, _, _) in CANDIDATES.items():
        mine = {r["n_x"]: r for r in rows if r["candidate"] == name}
        if not mine:
            continue
        cells = [name, what]
        for n_x in sizes:
            r = mine.get(n_x)
            cells += ([str(r["n"]), f"{r['l1_density']:.4f}", f"{r['seconds']:.1f}", f"{r['cpu_seconds']:.1f}"]
                      if r else ["-"] * 4)
        ordered = [mine[n]["l1_density"] for n in sizes if n in mine]
        order = (math.log(ordered[0] / ordered[-1]) / math.log(sizes[-1] / sizes[0])
                 if len(ordered) == len(sizes) > 1 else None)
        cells += [f"{order:.2f}" if order is not None else "-", str(threads)]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[64, 128])
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--only", nargs="+", choices=list(CANDIDATES), default=list(CANDIDATES))
    parser.add_argument("--json", help="write the rows to this file")
    parser.add_argument("--lattices", action="store_true",
                        help="print only the static check of stretched lattices (seconds)")
    args = parser.parse_args(argv)
    if args.lattices:
        print(lattice_table())
        return 0
    os.environ.setdefault("NUMBA_NUM_THREADS", str(args.threads))
    import numba

    numba.set_num_threads(args.threads)
    rows = []
    load = [os.getloadavg()[0]]
    for name in args.only:
        for n_x in args.sizes:
            row = run(name, n_x)
            rows.append(row)
            print(f"{name} n_x={n_x} N={row['n']}: L1 rho {row['l1_density']:.4f}, {row['seconds']:.1f} s "
                  f"(CPU {row['cpu_seconds']:.1f} s)", file=sys.stderr, flush=True)
    load.append(os.getloadavg()[0])
    print(table(rows, args.sizes, args.threads))
    print(f"\nLoad average (1 min) {load[0]:.1f} at the start, {load[1]:.1f} at the end.")
    if args.json:
        with open(args.json, "w", encoding="utf-8") as out:
            json.dump({"rows": rows, "threads": args.threads, "load": load}, out, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
