"""Sizes, repeats and switches of a benchmark run: the full suite, ``--quick``, and anything in between.

Every field can be changed on the command line (``python -m diskjet.bench
--help``); :data:`FULL` is the default, :data:`QUICK` (``--quick``) runs in a
few minutes on two cores.
"""
import dataclasses
from dataclasses import dataclass

__all__ = ["BenchConfig", "FULL", "QUICK", "FAMILIES"]

#: benchmark families in the order they run
FAMILIES = ("shock_tube", "orbits", "gravity", "disk", "scaling", "startup", "phantom_disc")


@dataclass(frozen=True)
class BenchConfig:
    """What a benchmark run measures.

    Parameters
    ----------
    families : tuple of str
        Families to run (see :data:`FAMILIES`).
    repeats : int
        Timings per point of the cheap measurements (one step, one force
        evaluation, one orbit integration); the fastest is kept.
    run_repeats : int
        Timings per point of the whole runs (shock tube, disk); the fastest is kept.
    threads : tuple of int
        Numba thread counts of the scaling and gravity timings.
    sod_sizes : tuple of int
        Shock-tube resolutions ``n_x`` (spacings across one half of the tube on the dense side).
    sod_t_end : float
        End time of the shock tube [s] (Sod: 0.2 s).
    pysph_sizes : tuple of int
        Resolutions ``n_x`` also run with PySPH (empty: no PySPH).
    pysph_python : str or None
        Python interpreter that has PySPH (None: this one).
    pysph_timeout : float
        Longest a PySPH run may take [s] before it is stopped and reported as such.
    kepler_orbits : float
        Length of the Kepler integration [orbits].
    kepler_steps : tuple of int
        Fixed steps per orbit of the Kepler work-precision diagram.
    three_body_periods : float
        Length of the three-body integration [periods of the figure-eight orbit].
    three_body_steps : tuple of int
        Fixed steps per period of the three-body diagram.
    gravity_sizes : tuple of int
        Particle numbers of the tree-gravity comparison.
    thetas : tuple of float
        Opening angles of the tree-gravity comparison.
    rebound_max_n : int
        Largest N also run with REBOUND's tree.
    direct_max_n : int
        Largest N also timed with direct summation (diskjet and REBOUND).
    disk_sizes : tuple of int
        Particle numbers of the disk-equilibrium diagram.
    disk_orbits : float
        Length of the disk runs [orbits at 1 au].
    scaling_sizes : tuple of int
        Particle numbers of the step-time and memory scaling (disk, hydro + sink).
    self_gravity_sizes : tuple of int
        Particle numbers at which the step with tree self-gravity is timed too.
    startup_scene : str
        Scene of the time-to-first-step measurement.
    cold_cache : bool
        Start the time-to-first-step pair with an empty Numba cache (first
        run compiles, second loads the cache); otherwise use the existing cache.
    phantom_sizes : tuple of int
        Particle numbers of the whole runs of Phantom's default disc (``phantom_disc``).
    phantom_t_end : tuple of float
        Their simulated times [yr] (one per size, or one for all): 15.92 yr is Phantom's t = 100.
    phantom_repeats : int
        Runs per size; the median is reported.
    phantom_threads : int
        ``NUMBA_NUM_THREADS`` of those runs (Phantom's anchors ran on 2).
    phantom_large_sizes : tuple of int
        Particle numbers of single large runs of the disc (time and memory; none by default: N = 1e7 takes
        hours on two shared cores).
    phantom_large_t_end : float
        Their simulated time [yr].
    phantom_large_timeout : float
        Longest a large run may take [s] before it is stopped (and reported as such).
    """

    families: tuple = FAMILIES
    repeats: int = 3
    run_repeats: int = 2
    threads: tuple = (1, 2)
    sod_sizes: tuple = (32, 48, 64, 96, 128, 256)
    sod_t_end: float = 0.2
    pysph_sizes: tuple = (32, 64)
    pysph_python: str = None
    pysph_timeout: float = 900.0
    kepler_orbits: float = 10.0
    kepler_steps: tuple = (100, 200, 400, 800, 1600, 3200)
    three_body_periods: float = 3.0
    three_body_steps: tuple = (100, 200, 400, 800, 1600)
    gravity_sizes: tuple = (10_000, 100_000)
    thetas: tuple = (0.3, 0.5, 0.7, 0.9)
    rebound_max_n: int = 100_000
    direct_max_n: int = 20_000
    disk_sizes: tuple = (2500, 5000, 10_000)
    disk_orbits: float = 4.0
    scaling_sizes: tuple = (10_000, 30_000, 100_000, 300_000, 1_000_000)
    self_gravity_sizes: tuple = (100_000,)
    startup_scene: str = "accretion_disk"
    cold_cache: bool = True
    phantom_sizes: tuple = (100_000, 1_000_000)
    phantom_t_end: tuple = (15.92, 1.592)
    phantom_repeats: int = 3
    phantom_threads: int = 2
    phantom_large_sizes: tuple = ()
    phantom_large_t_end: float = 0.1
    phantom_large_timeout: float = 14400.0

    def replace(self, **changes):
        """A copy with some fields changed (None values are ignored).

        Returns
        -------
        BenchConfig
        """
        return dataclasses.replace(self, **{k: v for k, v in changes.items() if v is not None})


#: the default: moderate sizes up to N = 1e6 (an hour or more on two shared cores)
FULL = BenchConfig()

#: ``--quick``: a few minutes on two cores
QUICK = BenchConfig(repeats=2, run_repeats=1, sod_sizes=(32, 64), pysph_sizes=(32,), pysph_timeout=300.0,
                    kepler_orbits=3.0, kepler_steps=(100, 400, 1600), three_body_periods=1.0,
                    three_body_steps=(100, 200, 400), gravity_sizes=(10_000,), thetas=(0.3, 0.5, 0.7),
                    rebound_max_n=10_000, direct_max_n=10_000, disk_sizes=(1000, 2000), disk_orbits=1.0,
                    scaling_sizes=(10_000, 30_000, 100_000), self_gravity_sizes=(30_000,), cold_cache=False,
                    phantom_sizes=(100_000,), phantom_t_end=(1.592,), phantom_repeats=1)
