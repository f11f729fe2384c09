"""Cost of the magnetic (Lorentz) pass per particle, against the hydro step it rides on.

Run with ``python -m benchmarks.bench_magnetic [--sizes 1e4 1e5] [--threads 1 2] [--repeats 5]``.

The state is the one of ``bench_core``: a jittered lattice of adiabatic gas
with viscosity in a periodic box (about 58 neighbours), every particle
charged.  Per step the magnetic pass is one evaluation of ``(q/m) B`` at
every particle (after the drift; it serves both half kicks at that position
and the gyration step) and two half kicks with the rotation; it replaces the
two plain half kicks, whose (small) cost is not taken off.  Each figure is
the shortest of ``repeats`` timings on the same state (others sharing the
machine only add time); compare the ratios measured in one run.  Writes ``docs/performance/magnetic.md``.
"""
import argparse
import platform
import time
from pathlib import Path

import numba
import numpy as np

import diskjet
from diskjet.core import integrate as core_integrate
from diskjet.scenes import load_scene

DOC = Path(__file__).resolve().parent.parent / "docs" / "performance" / "magnetic.md"


@numba.njit
def _toroidal_code(x, y, z):
    # the toroidal preset's formula as a user function (code units): B_phi = R^-1 tanh(z / 0.05)
    R2 = x * x + y * y
    amp = np.tanh(z / 0.05) / R2
    return -amp * y, amp * x, 0.0


def fields(units):
    B = units.unit("magnetic_field")
    L = units.unit("length")
    return {
        "uniform": diskjet.UniformField(B=[0.1, 0.2, 1.0] * B),
        "toroidal": diskjet.ToroidalField(B0=1 * B, reference_radius=0.5 * L, scale_height=0.05 * L),
        "helical + dipole": (diskjet.HelicalField(B_phi=1 * B, B_z=0.3 * B, reference_radius=0.5 * L,
                                                  scale_height=0.05 * L)
                             + diskjet.DipoleField(B0=1 * B, reference_radius=0.1 * L, inner_radius=0.05 * L)),
        "custom (numba)": diskjet.CustomField(_toroidal_code),
    }


def best_time(function, repeats):
    # the shortest of the repeats: other processes on a shared machine only ever add time
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        function()
        times.append(time.perf_counter() - start)
    return min(times)


def setup(n):
    n_side = max(4, int(round(n ** (1 / 3))))
    scene = load_scene("uniform_box", overrides=[f"n_side={n_side}", 'eos="adiabatic"', "viscosity=true",
                                                 "jitter=0.3"])
    sim = scene.build()
    sim.step()  # compiles and settles the smoothing lengths
    return sim


def charged_copy(sim, field):
    """The same gas, every particle charged (|omega_c| of order 1 per code time), in ``field``."""
    p = sim.particles
    units = sim.units
    charged = diskjet.Particles(position=p.position, velocity=p.velocity, mass=p.mass,
                                smoothing_length=p.smoothing_length, internal_energy=p.internal_energy,
                                charge_to_mass=np.full(sim.n, 1.0) * units.unit("charge_to_mass"), units=units)
    out = diskjet.Simulation(charged, units=units, hydro=sim.hydro, boundary=sim.boundary, field=field)
    out.step()
    return out


def measure(sim, fields_by_name, repeats, kernel_repeats):
    s = sim.state
    step = best_time(sim.step, repeats)
    rows = {}
    for name, field in fields_by_name.items():
        mag = charged_copy(sim, field)
        piece = mag.field._pusher()
        piece.half_kick(mag, 0.0)  # compiles the custom kernels, if any

        def evaluate():
            piece.drift(mag, 0.0)          # as after a drift: the field is due for evaluation
            piece.max_gyrofrequency(mag)   # (q/m) B at every particle, and the largest |omega_c|

        plain_kick = best_time(lambda: core_integrate.kick(sim.active, s["velocity"], s["acceleration"], 0.0),
                               kernel_repeats)
        evaluation = best_time(evaluate, kernel_repeats)
        kick = best_time(lambda: piece.half_kick(mag, 0.0), kernel_repeats)  # reads the evaluated field
        gyration = best_time(lambda: piece.timestep(mag), kernel_repeats)
        # counted in full, without taking off the plain kicks it replaces (a bound from above, and immune
        # to a plain kick timed while the machine was busy)
        extra = evaluation + 2 * kick + gyration
        mag_step = best_time(mag.step, repeats)
        rows[name] = {"evaluation": evaluation, "half_kick": kick, "timestep": gyration, "plain_kick": plain_kick,
                      "extra": extra, "step_with_field": mag_step}
    return step, rows


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", nargs="+", type=float, default=[1e4, 1e5])
    parser.add_argument("--threads", nargs="+", type=int, default=[1, 2])
    parser.add_argument("--repeats", type=int, default=5, help="repeats of the steps")
    parser.add_argument("--kernel-repeats", type=int, default=50, help="repeats of the single passes")
    parser.add_argument("--no-write", action="store_true", help="print only")
    args = parser.parse_args(argv)
    results = []
    for n in args.sizes:
        sim = setup(int(n))
        by_name = fields(sim.units)
        for threads in args.threads:
            numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
            step, rows = measure(sim, by_name, args.repeats, args.kernel_repeats)
            results.append((sim.n, threads, step, rows))
            for name, r in rows.items():
                print(f"N={sim.n:8d} threads={threads} {name:18s}: hydro step {step * 1e3:8.2f} ms, magnetic pass "
                      f"{r['extra'] * 1e3:7.3f} ms ({r['extra'] / step:.2%}), {r['extra'] / sim.n * 1e9:6.1f} ns "
                      f"per particle; step with field {r['step_with_field'] * 1e3:8.2f} ms", flush=True)
    lines = [
        "# Cost of the magnetic pass",
        "",
        "Written by `python -m benchmarks.bench_magnetic`. Gas: jittered lattice, adiabatic with viscosity, "
        "periodic box, every particle charged. *Magnetic pass* = one evaluation of (q/m) B per particle "
        "(it serves both half kicks at that position and the gyration step) plus two half kicks with the "
        "rotation and the gyration step, per step (the two plain half kicks they replace are not taken off); "
        "*share* = that over the hydro step (tree, density, forces, kicks) without a field. The target is a "
        "share under 5%.",
        "",
        f"Machine: {platform.processor() or platform.machine()}, {numba.config.NUMBA_NUM_THREADS} cores available; "
        f"numba {numba.__version__}; shortest of {args.repeats} repeats (single passes: {args.kernel_repeats}). "
        "The machine is shared (with 2 threads a pass waits for the busier core): compare ratios from one run.",
        "",
        "| N | threads | field | hydro step (ms) | magnetic pass (ms) | share of the hydro step | ns per particle "
        "| field evaluation (ms) | rotation half kick (ms) | plain half kick (ms) | gyration step (ms) "
        "| step with field (ms) |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for n, threads, step, rows in results:
        for name, r in rows.items():
            lines.append(f"| {n} | {threads} | {name} | {step * 1e3:.2f} | {r['extra'] * 1e3:.3f} | "
                         f"{r['extra'] / step:.2%} | {r['extra'] / n * 1e9:.1f} | {r['evaluation'] * 1e3:.3f} | "
                         f"{r['half_kick'] * 1e3:.3f} | {r['plain_kick'] * 1e3:.3f} | "
                         f"{r['timestep'] * 1e3:.3f} | {r['step_with_field'] * 1e3:.2f} |")
    lines += ["", "Reproduce: `python -m benchmarks.bench_magnetic --sizes " + " ".join(f"{n:g}" for n in args.sizes)
              + " --threads " + " ".join(str(t) for t in args.threads) + "`.", ""]
    text = "\n".join(lines)
    if not args.no_write:
        DOC.parent.mkdir(parents=True, exist_ok=True)
        DOC.write_text(text)
    print(text)


if __name__ == "__main__":
    main()
