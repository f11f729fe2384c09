"""How much approximate force skipping could still save on top of block time steps.

Run with ``python -m benchmarks.bench_skipping [--n 10000] [--t-end "1 yr"]``.

Approximate skipping (Goswami & Pajarola 2011) reuses the forces of particles
in a steady state beyond their own time-step criteria.  With block steps a
particle is already updated only as often as its criteria ask, so the most
skipping can save is the share of the updates that falls on the steady
region.  This script runs the wide disks of ``bench_timesteps`` with block
steps and prints, by cylindrical radius, the share of particles and the
share of particle updates at the end (a particle in bin b is updated 2**b
times per longest step).  If every update beyond R were skipped, the run would
be faster by at most ``1 / (1 - share beyond R)``.

Prints a Markdown table; numbers are deterministic (no timings).
"""
import argparse

import numpy as np

from benchmarks.bench_timesteps import WIDE

RADII_AU = (0.0, 3.0, 10.0, 20.0, np.inf)


def update_shares(overrides, n, t_end):
    """Shares of particles and of particle updates per radius band of a block-step run.

    Parameters
    ----------
    overrides : list of str
        Scene overrides (``accretion_disk``).
    n : int
        Particle number.
    t_end : str
        Simulated time, e.g. ``"1 yr"``.

    Returns
    -------
    list of tuple
        ``(R_lo [AU], R_hi [AU], particle share, update share)`` per band.
    """
    from diskjet.scenes import load_scene

    scene = load_scene("accretion_disk", overrides=list(overrides) + [f"n_particles={n}", f'run.t_end="{t_end}"',
                                                                       "run.block=true"])
    sim = scene.build()
    sim.evolve(scene.t_end)
    state = sim.state
    radius_au = np.hypot(state["position"][:, 0], state["position"][:, 1]) * sim.units.unit("length").to("AU")
    rate = 2.0 ** state["time_bin"].astype(float)
    rows = []
    for lo, hi in zip(RADII_AU[:-1], RADII_AU[1:]):
        band = (radius_au >= lo) & (radius_au < hi)
        rows.append((lo, hi, float(band.mean()), float(rate[band].sum() / rate.sum())))
    return rows


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=10000)
    parser.add_argument("--t-end", default="1 yr")
    args = parser.parse_args(argv)
    cases = {"with the scene's field": WIDE, "without a field": WIDE + ['field_strength="0 G"']}
    print(f"R_out/R_in = 30, N = {args.n}, block steps, state at {args.t_end}\n")
    print("| case | R [AU] | particles | particle updates | speed-up if all updates beyond R_lo were skipped |")
    print("|---|---|---|---|---|")
    for name, overrides in cases.items():
        rows = update_shares(overrides, args.n, args.t_end)
        for k, (lo, hi, particles, updates) in enumerate(rows):
            beyond = sum(r[3] for r in rows[k:])
            bound = f"{1.0 / (1.0 - beyond):.2f}x" if k > 0 else "(the whole disk)"
            print(f"| {name} | {lo:g}-{hi:g} | {particles:.2f} | {updates:.2f} | {bound} |")


if __name__ == "__main__":
    main()
