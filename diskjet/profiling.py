"""Wall-clock time per pass of a run: where a simulation spends its time.

A :class:`PassTimer` adds up ``time.perf_counter()`` differences around whole
passes (tree, density, forces ...), never inside a per-particle loop, so it
costs a few hundred nanoseconds per pass and step.  ``Simulation.profile``
holds one; ``diskjet run`` prints it at the end and writes it into the
attributes of ``diagnostics.nc``.  A piece may time its hooks under a pass
name of its own (``PhysicsPiece.profile_name``): the timer learns it when it
first meets it.
"""
import time

#: the built-in passes -> what each covers (pieces may add their own names)
PASSES = {
    "compile": "Numba compilation before a first run, shared with a helper process (diskjet.compile_ahead)",
    "tree": "Morton sort, tree build or refit, support radii",
    "density": "smoothing lengths and densities",
    "forces": "equation of state, viscosity switch, hydrodynamic forces",
    "gravity": "sink and self-gravity forces, accretion (with the Morton sort of the particles left)",
    "magnetic": "Lorentz push (rotation half kicks) and gyration vectors",
    "boundary": "open boundary (escaping particles, with the Morton sort of those left)",
    "kicks": "plain half kicks of velocities and energies",
    "drift": "drifts and predictions",
    "timesteps": "time-step criteria, bins and the block-step limiter",
    "guards": "checks for non-finite values and collapsed steps, copies of the last good state",
    "io": "snapshots, diagnostics rows and checkpoints",
}


class PassTimer:
    """Seconds of wall-clock time spent in each pass (see :data:`PASSES`).

    Examples
    --------
    >>> timer = PassTimer()
    >>> t = time.perf_counter()
    >>> t = timer.lap("density", t)       # adds the time since t, returns the new clock reading
    >>> timer.seconds["density"] >= 0.0
    True
    """

    def __init__(self, seconds=None):
        self.seconds = dict.fromkeys(PASSES, 0.0)
        for name, value in (seconds or {}).items():
            self.seconds[name] = float(value)
        #: seconds already counted when this timer was made (earlier sessions of a restarted run)
        self.session_start = sum(self.seconds.values())

    def lap(self, name, since):
        """Add ``perf_counter() - since`` to pass ``name``; return the current ``perf_counter()``."""
        now = time.perf_counter()
        self.seconds[name] = self.seconds.get(name, 0.0) + (now - since)
        return now

    def add(self, name, seconds):
        """Add ``seconds`` to pass ``name``."""
        self.seconds[name] = self.seconds.get(name, 0.0) + seconds

    def to_dict(self):
        """Seconds per pass (plain floats, for checkpoints)."""
        return dict(self.seconds)

    def table(self, total=None):
        """A text table: seconds and share of ``total`` (default: the sum over the passes) per pass.

        Parameters
        ----------
        total : float, optional
            Wall-clock seconds of the whole run [s]; the rest is listed as "other".
        """
        timed = sum(self.seconds.values())
        total = timed if total is None else max(float(total), timed)
        rows = [(name, value) for name, value in self.seconds.items() if value >= 5e-4]
        rows.sort(key=lambda row: -row[1])
        if total > timed:
            rows.append(("other", total - timed))
        width = max([len(name) for name, _ in rows] + [5])
        lines = [f"{'pass':<{width}}  {'seconds':>10}  {'share':>6}"]
        for name, value in rows:
            share = 100.0 * value / total if total > 0 else 0.0
            lines.append(f"{name:<{width}}  {value:10.3f}  {share:5.1f}%")
        lines.append(f"{'total':<{width}}  {total:10.3f}  {100.0 if total > 0 else 0.0:5.1f}%")
        return "\n".join(lines)

    def attributes(self, total=None):
        """netCDF global attributes: ``profile`` (the table) and ``profile_<pass>_seconds`` per pass."""
        out = {"profile": self.table(total)}
        for name, value in self.seconds.items():
            out[f"profile_{name}_seconds"] = float(value)
        if total is not None:
            out["profile_total_seconds"] = float(max(float(total), sum(self.seconds.values())))
        return out
