"""A first run's compilation shared with a helper process (diskjet.compile_ahead)."""
import json
import os
import subprocess
import sys
import textwrap

from numba.core import types

from diskjet import compile_ahead
from diskjet.compile_ahead import Entry, compile_claimed, read_manifest, write_manifest

ARRAY_1D = types.Array(types.float64, 1, "C")
INDICES = types.Array(types.int64, 1, "C")


def test_manifest_round_trips_and_lists_the_longest_first(tmp_path):
    entries = [Entry("diskjet.core.guards", "any_nonzero", (ARRAY_1D, types.int64), 0.5),
               Entry("diskjet.core.forces", "hydro_force_pass", (types.UniTuple(ARRAY_1D, 3), types.boolean), 9.0)]
    path = tmp_path / "manifest.txt"
    write_manifest(entries, path)
    assert read_manifest(path) == [entries[1], entries[0]]


def test_a_first_class_function_argument_round_trips(tmp_path):
    # the parallel loops of diskjet.core.ranges take their range function as a FunctionType argument, whose
    # repr (FunctionType[none(int64, array(float64, 1d, C))]) does not read back
    loop_function = types.FunctionType(types.none(types.int64, types.int64, types.UniTuple(ARRAY_1D, 2),
                                                  types.boolean))
    entries = [Entry("diskjet.core.density", "_density_chunks", (loop_function, INDICES, types.boolean), 0.7),
               Entry("diskjet.core.guards", "any_nonzero", (ARRAY_1D,), 0.5)]
    path = tmp_path / "manifest.txt"
    write_manifest(entries, path)
    assert read_manifest(path) == entries
    assert "FunctionType(none(int64, int64, UniTuple(" in path.read_text(encoding="utf-8")


def test_an_entry_keeps_the_entries_it_follows_through_the_file(tmp_path):
    entries = [Entry("diskjet.core.density", "density_pass", (ARRAY_1D,), 9.0),
               Entry("diskjet.core.forces", "hydro_force_pass", (ARRAY_1D,), 8.0,
                     ("diskjet.core.density.density_pass",))]
    path = tmp_path / "manifest.txt"
    write_manifest(entries, path)
    assert read_manifest(path) == entries


def test_an_entry_waits_while_another_process_compiles_one_it_follows(tmp_path):
    # entry 0 is claimed by another process that has not finished it: entry 1, which shares its callees, is
    # taken after the entry that does not (and still compiled, last, rather than left to the run)
    entries = [Entry("diskjet.core.guards", "any_nonzero", (INDICES, INDICES), 3.0),
               Entry("diskjet.core.guards", "rows_finite", (types.Array(types.float64, 2, "C"), INDICES), 2.0,
                     ("diskjet.core.guards.any_nonzero",)),
               Entry("diskjet.core.integrate", "support_radius", (ARRAY_1D, types.float64, ARRAY_1D), 1.0)]
    (tmp_path / "0").touch()
    compiled = compile_claimed(entries, str(tmp_path))
    assert compiled == ["diskjet.core.integrate.support_radius", "diskjet.core.guards.rows_finite"]
    assert {"done-1", "done-2"} <= set(os.listdir(tmp_path)) and "done-0" not in os.listdir(tmp_path)


def test_the_shipped_manifest_names_functions_of_this_code():
    entries = read_manifest()
    assert len(entries) > 20
    names = [entry.name for entry in entries]
    # the two passes that cost most to compile lead the list, so that the two processes share them
    assert set(names[:4]) >= {"diskjet.core.forces.force_leaves", "diskjet.core.density.density_leaves"}
    # ... and their parallel loops, which receive them as first-class functions (diskjet.core.ranges)
    assert {"diskjet.core.forces._force_chunks", "diskjet.core.density._density_chunks"} <= set(names)
    missing = [entry.name for entry in entries if compile_ahead.dispatcher(entry) is None]
    assert not missing, f"no longer in the code (python -m benchmarks.record_compile_manifest): {missing}"


def test_each_entry_is_compiled_once_by_whoever_claims_it(tmp_path):
    entries = [Entry("diskjet.core.guards", "any_nonzero", (INDICES, INDICES), 1.0),
               Entry("diskjet.core.nowhere", "gone", (INDICES, INDICES), 0.9),  # a module that is gone: skipped
               Entry("diskjet.core.guards", "any_nonzero", (types.unicode_type,), 0.8)]  # fails to type: skipped
    first = compile_claimed(entries, str(tmp_path))
    assert first == ["diskjet.core.guards.any_nonzero"]
    assert sorted(name for name in os.listdir(tmp_path) if name.isdigit()) == ["0", "1", "2"]  # the failures too
    assert compile_claimed(entries, str(tmp_path)) == []  # a second process finds them all taken
    assert compile_ahead.in_cache(entries[0]) and not compile_ahead.in_cache(entries[1])


def test_other_scenes_and_the_switch_leave_the_compilation_to_the_run(monkeypatch):
    assert compile_ahead.compile_ahead("sedov") == 0.0
    monkeypatch.setenv(compile_ahead.ENVIRONMENT_SWITCH, "0")
    assert not compile_ahead.enabled("accretion_disk")
    assert compile_ahead.compile_ahead("accretion_disk") == 0.0
    assert f"{compile_ahead.ENVIRONMENT_SWITCH}=0" in compile_ahead.__doc__


_COLD_RUN = textwrap.dedent("""
    import json, sys
    from numba.core import event
    from diskjet import compile_ahead
    from diskjet.run import run_scene
    from diskjet.scenes import load_scene

    entries = compile_ahead.read_manifest()
    assert not any(compile_ahead.in_cache(entry) for entry in entries[:3])  # an empty cache

    class Compiled(event.Listener):
        depth = 0
        names = []
        def on_start(self, ev):
            if self.depth == 0:
                func = ev.data["dispatcher"].py_func
                self.names.append(func.__module__ + "." + func.__qualname__)
            self.depth += 1
        def on_end(self, ev):
            self.depth -= 1

    listener = Compiled()
    event.register("numba:compile", listener)
    seconds = compile_ahead.compile_ahead("accretion_disk")
    here = [name for name in listener.names if name.startswith("diskjet.")]
    listener.names.clear()
    scene = load_scene("accretion_disk", overrides=['run.t_end="0.02 yr"'])  # the default N: its code paths
    result = run_scene(scene, sys.argv[1], progress=False)
    json.dump({"seconds": seconds, "here": here, "entries": len(entries),
               "cached": sum(compile_ahead.in_cache(entry) for entry in entries),
               "run": [name for name in listener.names if name.startswith("diskjet.")],
               "compile_pass": result.simulation.profile.seconds["compile"]}, sys.stdout)
""")


def test_a_cold_run_compiles_ahead_on_two_processes_and_then_compiles_nothing(tmp_path):
    # With an empty Numba cache: this process and the helper share the manifest's functions (each compiles
    # some), all of them land in the cache, and the short default run that follows compiles no function of
    # diskjet called from Python: the manifest holds everything it calls.
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"))
    env.pop(compile_ahead.ENVIRONMENT_SWITCH, None)
    done = subprocess.run([sys.executable, "-c", _COLD_RUN, str(tmp_path / "run")], env=env, capture_output=True,
                          text=True, timeout=900)
    assert done.returncode == 0, done.stderr[-3000:]
    report = json.loads(done.stdout.strip().splitlines()[-1])
    assert report["seconds"] > 0 and report["compile_pass"] == 0.0  # run_scene found the cache warm
    assert 0 < len(report["here"]) < report["entries"], report["here"]  # the helper compiled the rest
    assert report["cached"] == report["entries"]
    assert report["run"] == [], f"compiled by the run, missing from the manifest: {report['run']}"


def test_without_a_second_process_this_one_compiles_the_list(tmp_path, monkeypatch):
    manifest = tmp_path / "manifest.txt"
    write_manifest([Entry("diskjet.core.guards", "any_nonzero", (INDICES, INDICES), 1.0)], manifest)
    compiled = []
    monkeypatch.setattr(compile_ahead, "in_cache", lambda entry: False)  # as if the cache were empty

    def no_process(*args, **kwargs):
        raise OSError("cannot start a process")

    def record(entries, claims):
        compiled.extend(entry.name for entry in entries)
        return compiled

    monkeypatch.setattr(compile_ahead.subprocess, "Popen", no_process)
    monkeypatch.setattr(compile_ahead, "compile_claimed", record)
    assert compile_ahead.compile_ahead("accretion_disk", manifest) > 0.0
    assert compiled == ["diskjet.core.guards.any_nonzero"]


_HYDRO_PASSES = textwrap.dedent("""
    import json
    import numpy as np
    from diskjet.core import density, forces
    from diskjet.core.kernels import CUBIC
    from diskjet.core.tree import Tree, sort_order

    rng = np.random.default_rng(3)
    n = 400
    pos = rng.random((n, 3))
    order, keys = sort_order(pos)
    pos = np.ascontiguousarray(pos[order])
    h = np.full(n, 0.15)
    tree = Tree(pos, 2.0 * h, np.zeros(3), keys=keys)
    vel = rng.standard_normal((n, 3))
    mass = np.full(n, 1.0 / n)
    every = np.zeros(0, dtype=np.bool_)
    rho, omega, div_v = np.empty(n), np.empty(n), np.empty(n)
    n_neighbours, status = np.zeros(n, dtype=np.int64), np.zeros(n, dtype=np.int64)
    density.density_pass(tree.leaves, every, pos, vel, mass, h, (CUBIC, 2.0, 1.2, 1e-6, 50), tree.arrays, rho,
                         omega, div_v, n_neighbours, status, np.zeros(0))
    radius = 2.0 * h
    tree.update_radii(radius)
    gas = (rho, omega, rho.copy(), np.ones(n), np.zeros(1), np.zeros(1))
    constants = (CUBIC, True, 1.0, 2.0, 0.0, False, True)
    forces.hydro_force_pass(tree.leaves, every, pos, vel, mass, h, radius, gas, constants, tree.arrays,
                            (np.zeros((n, 3)), np.zeros(1), np.empty(n)), (0.0, np.zeros(0), np.zeros(0)))
    signatures = {name: [str(sig) for sig in function.signatures] for name, function in
                  (("density_leaves", density.density_leaves), ("_solve_h", density._solve_h),
                   ("force_leaves", forces.force_leaves), ("_density_chunks", density._density_chunks),
                   ("_force_chunks", forces._force_chunks))}
    # the functions each parallel loop's compiled module defines (with what it linked in)
    defined = {loop.__name__: [line for line in "".join(loop.inspect_llvm().values()).splitlines()
                               if line.startswith("define")]
               for loop in (density._density_chunks, forces._force_chunks)}
    print(json.dumps({"signatures": signatures, "defined": defined}))
""")


def test_the_hydro_passes_compile_their_range_functions_once(tmp_path):
    # Each function compiles once: a chunk function called with the parallel loop's bare (unsigned) index
    # compiled twice (3.5 s for each pass on this machine's first run), and so did the smoothing-length solve,
    # reached with a literal 0 as well as an int64 neighbour count.  And the parallel loops call the range
    # functions by address: a loop that linked one in compiled its code again (2.3 s for each pass).
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"))
    done = subprocess.run([sys.executable, "-c", _HYDRO_PASSES], env=env, capture_output=True, text=True,
                          timeout=900)
    assert done.returncode == 0, done.stderr[-3000:]
    found = json.loads(done.stdout.strip().splitlines()[-1])
    for name, compiled in found["signatures"].items():
        assert len(compiled) == 1, f"{name} compiled {len(compiled)} times: {compiled}"
    for loop, definitions in found["defined"].items():
        assert definitions, f"no compiled code inspected for {loop}"
        linked = [line for line in definitions if "_leaves" in line or "gather_leaf" in line or "_solve_h" in line]
        assert not linked, f"{loop} links the code of its range function: {linked[:3]}"
