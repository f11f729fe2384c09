"""Determinism: the same scene and seed give the same bits; the run's own scene.toml reproduces it; so does
any Numba thread count."""
import json
import os
import subprocess
import sys

import numpy as np

from diskjet.cli import main
from diskjet.io.snapshots import open_snapshots
from diskjet.run import run_scene
from diskjet.scenes import load_scene
from helpers import load_closed

DISK = ["n_particles=600", "run.n_snapshots=2", "run.diagnostics_per_snapshot=2", 'run.t_end="0.5 yr"']
WALL_CLOCK = ("wall_time", "particle_updates_per_second")


def same_snapshots(a, b):
    sa, sb = open_snapshots(a / "snapshots.nc"), open_snapshots(b / "snapshots.nc")
    return sa.sizes == sb.sizes and all(np.array_equal(sa[n].values, sb[n].values, equal_nan=True)
                                        for n in list(sa.data_vars) + ["time"])


def test_same_scene_and_seed_give_the_same_bits(tmp_path):
    for name in ("a", "b"):
        run_scene(load_scene("accretion_disk", overrides=DISK), tmp_path / name, progress=False)
    assert same_snapshots(tmp_path / "a", tmp_path / "b")
    # and the seed matters: another seed places the particles elsewhere
    run_scene(load_scene("accretion_disk", overrides=DISK + ["seed=2"]), tmp_path / "c", progress=False)
    assert not same_snapshots(tmp_path / "a", tmp_path / "c")


def test_resolved_scene_file_reproduces_the_run(tmp_path):
    first, again = tmp_path / "first", tmp_path / "again"
    args = sum([["--set", o] for o in DISK + ["aspect_ratio=0.06", 'field_strength="-2 mG"']], [])
    assert main(["run", "accretion_disk", "-o", str(first), "-q", "--no-plots"] + args) == 0
    # the written scene file alone, with no --set, gives the same run
    assert main(["run", str(first / "scene.toml"), "-o", str(again), "-q", "--no-plots"]) == 0
    assert same_snapshots(first, again)
    da = load_closed(first / "diagnostics.nc", decode_timedelta=False)
    db = load_closed(again / "diagnostics.nc", decode_timedelta=False)
    for name in da.data_vars:
        if name not in WALL_CLOCK:
            assert np.array_equal(da[name].values, db[name].values, equal_nan=True), name


# runs in a fresh interpreter with a given thread count; prints a digest of every state array
THREADED = """
import hashlib, json, sys, numba
from diskjet.scenes import load_scene
out = {"threads": numba.get_num_threads()}
for case, (name, overrides) in enumerate(json.loads(sys.argv[1])):
    scene = load_scene(name, overrides=overrides)
    sim = scene.build()
    sim.evolve(scene.t_end)
    out[str(case)] = {"steps": sim.steps_taken,
                 "state": {k: hashlib.sha256(v.tobytes()).hexdigest() for k, v in sorted(sim.state.items())}}
print(json.dumps(out))
"""
# the disk (sink, field, open boundary, viscosity) and self-gravity with hydro (Evrard), each with the global
# step and with block steps (active subsets of every size go through the parallel loops)
SCENES = [("accretion_disk", ["n_particles=300", 'run.t_end="0.3 yr"']),
          ("evrard", ["n_particles=300", 'run.t_end="10 Myr"']),
          ("accretion_disk", ["n_particles=400", 'run.t_end="0.3 yr"', 'outer_radius="30 AU"',
                              'infall_outer_radius="40 AU"', 'escape_radius="100 AU"', "run.block=true"]),
          ("evrard", ["n_particles=300", 'run.t_end="10 Myr"', "run.block=true"])]


def threaded_runs(threads):
    env = {**os.environ, "NUMBA_NUM_THREADS": str(threads)}
    done = subprocess.run([sys.executable, "-c", THREADED, json.dumps(SCENES)], env=env, capture_output=True,
                          text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout.strip().splitlines()[-1])


def test_results_do_not_depend_on_the_thread_count():
    # every pass writes per-particle results only (no cross-thread sums): 1 and 2 threads give the same bits
    one, two = threaded_runs(1), threaded_runs(2)
    assert one["threads"] == 1 and two["threads"] == 2
    for case, (name, overrides) in enumerate(SCENES):
        label = f"{name} {overrides}"
        assert one[str(case)]["steps"] == two[str(case)]["steps"] > 5, label
        assert one[str(case)]["state"] == two[str(case)]["state"], label
