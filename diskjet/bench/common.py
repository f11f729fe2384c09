"""Pieces every benchmark family shares: timing, thread counts, the machine, Markdown tables and figures.

Timings are the *minimum* over repeats: on a shared machine other processes
only ever add time, so the fastest run is the best estimate of the code's own
cost.  Errors are deterministic (the same run gives the same error), so they
are measured once.
"""
import contextlib
import dataclasses
import math
import os
import platform
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

__all__ = ["min_time", "load_average", "machine_line", "numba_threads", "Table", "Section", "loglog_slope",
           "new_figure", "save_figure", "fastest_within", "format_seconds", "positive", "loglog", "legend", "family"]


def min_time(function, repeats):
    """Fastest of ``repeats`` calls of ``function()`` (wall clock).

    Parameters
    ----------
    function : callable
        Called with no arguments.
    repeats : int
        Number of calls (at least 1).

    Returns
    -------
    float
        The smallest wall time [s].
    """
    best = math.inf
    for _ in range(max(1, int(repeats))):
        started = time.perf_counter()
        function()
        best = min(best, time.perf_counter() - started)
    return best


def load_average():
    """The 1-minute load average of the machine (NaN where the system does not report one).

    Returns
    -------
    float
        Average number of runnable processes over the last minute [1].
    """
    try:
        return float(os.getloadavg()[0])
    except (AttributeError, OSError):
        return float("nan")


def machine_line():
    """One line describing the machine, Python and Numba (for the report header).

    Returns
    -------
    str
        Processor, core count, Python and Numba versions, Numba's threading
        layer and ``OMP_WAIT_POLICY`` (with the OpenMP layer on a loaded
        machine, spinning threads make parallel regions much slower than with
        ``PASSIVE``).
    """
    import numba

    try:
        layer = numba.threading_layer()
    except ValueError:  # no parallel region has run in this process yet (the families ran in children)
        from ..core.integrate import kick

        kick(np.zeros(1, dtype=np.int64), np.zeros((1, 3)), np.zeros((1, 3)), 0.0)  # makes Numba choose
        try:
            layer = numba.threading_layer()
        except ValueError:
            layer = "not chosen"
    wait = os.environ.get("OMP_WAIT_POLICY", "unset")
    return (f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, Python "
            f"{platform.python_version()}, numba {numba.__version__} (up to {numba.config.NUMBA_NUM_THREADS} "
            f"threads, threading layer {layer}, OMP_WAIT_POLICY {wait})")


@contextlib.contextmanager
def numba_threads(threads):
    """Run the block on ``threads`` Numba threads (at most the number Numba was started with).

    Parameters
    ----------
    threads : int
        Requested thread count.

    Yields
    ------
    int
        The thread count actually in use.
    """
    import numba

    previous = numba.get_num_threads()
    use = max(1, min(int(threads), numba.config.NUMBA_NUM_THREADS))
    numba.set_num_threads(use)
    try:
        yield use
    finally:
        numba.set_num_threads(previous)


_FAMILY_SECTIONS = """

Parameters
----------
config : BenchConfig
    Sizes, repeats and choices of the suite.
outdir : pathlib.Path
    Folder of the figures.
log : callable
    Progress messages.

Returns
-------
Section
    Tables, figures and the numbers the targets are checked against (the
    suite adds the load averages, the wall time, the command and the date).
"""


def family(function):
    """Mark ``function(config, outdir, log=print) -> Section`` as a benchmark family.

    Every family has the same signature; this appends its parameters and
    return value to the family's one-line docstring.

    Parameters
    ----------
    function : callable

    Returns
    -------
    callable
        ``function`` itself, with the completed docstring.
    """
    function.__doc__ = (function.__doc__ or "").strip() + _FAMILY_SECTIONS.replace("\n", "\n    ")
    return function


def _cell(value):
    text = str(value)
    return text.replace("|", "\\|").replace("\n", " ")


@dataclass
class Table:
    """A Markdown table: a title, column headers (with units) and rows of already formatted cells.

    Parameters
    ----------
    title : str
        Heading of the table (a level-3 heading in the report).
    columns : list of str
        Column headers; units in brackets, e.g. ``"wall time [s]"``.
    rows : list of list
        Cells (converted with ``str``), one list per row, as many as columns.
    notes : list of str
        Sentences printed under the table.
    """

    title: str
    columns: list
    rows: list = field(default_factory=list)
    notes: list = field(default_factory=list)

    def add(self, *cells):
        """Append a row; raises ValueError when the number of cells does not match the columns."""
        if len(cells) != len(self.columns):
            raise ValueError(f"table {self.title!r} has {len(self.columns)} columns, got a row of {len(cells)}")
        self.rows.append([_cell(c) for c in cells])

    def to_markdown(self):
        """The table as Markdown (heading, header, separator, rows, notes).

        Returns
        -------
        str
        """
        lines = [f"### {self.title}", "", "| " + " | ".join(_cell(c) for c in self.columns) + " |",
                 "|" + "---|" * len(self.columns)]
        lines += ["| " + " | ".join(row) + " |" for row in self.rows]
        if self.notes:
            lines += [""] + [f"- {note}" for note in self.notes]
        return "\n".join(lines) + "\n"


@dataclass
class Section:
    """What one benchmark family produced: tables, figures and the numbers the targets are checked against.

    Parameters
    ----------
    name : str
        Family name (``shock_tube``, ``orbits`` ...).
    title : str
        Heading of the section.
    text : str
        Paragraph describing the problem and how it is measured.
    tables : list of Table
    figures : list of pathlib.Path
        PNG files written (shown in the report under the tables).
    results : dict
        Key numbers for the target summary (family specific; plain floats in the units the keys name).
    load : tuple of float
        1-minute load average at the start and at the end of the family [1].
    seconds : float
        Wall time of the whole family [s].
    command : str
        The command that measured it.
    date : str
        When it was measured (ISO date and time).
    """

    name: str
    title: str
    text: str = ""
    tables: list = field(default_factory=list)
    figures: list = field(default_factory=list)
    results: dict = field(default_factory=dict)
    load: tuple = (float("nan"), float("nan"))
    seconds: float = 0.0
    command: str = ""
    date: str = ""

    def to_dict(self):
        """The section as plain values for JSON (figures by file name).

        Returns
        -------
        dict
        """
        out = dataclasses.asdict(self)
        out["figures"] = [Path(f).name for f in self.figures]
        return out

    @classmethod
    def from_dict(cls, values, folder):
        """A section from :meth:`to_dict`'s values; figures are looked for in ``folder``.

        Parameters
        ----------
        values : dict
        folder : pathlib.Path

        Returns
        -------
        Section
        """
        values = dict(values)
        values["tables"] = [Table(**t) for t in values.get("tables", [])]
        values["figures"] = [Path(folder) / name for name in values.get("figures", [])]
        values["load"] = tuple(values.get("load", (float("nan"), float("nan"))))
        return cls(**values)


def loglog_slope(x, y):
    """Least-squares slope of ``log y`` against ``log x`` (NaN with fewer than two points).

    Parameters
    ----------
    x, y : array_like
        Positive values.

    Returns
    -------
    float
        d log y / d log x [1].
    """
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    good = (x > 0) & (y > 0) & np.isfinite(x) & np.isfinite(y)
    if good.sum() < 2:
        return float("nan")
    return float(np.polyfit(np.log(x[good]), np.log(y[good]), 1)[0])


def fastest_within(points, error):
    """The fastest of ``points`` whose error is at most ``error`` (None when none is).

    Parameters
    ----------
    points : sequence of dict
        Each with ``"error"`` [any, same as ``error``] and ``"seconds"`` [s].
    error : float
        Largest error allowed.

    Returns
    -------
    dict or None
    """
    within = [p for p in points if np.isfinite(p["error"]) and p["error"] <= error]
    return min(within, key=lambda p: p["seconds"]) if within else None


def positive(x, y):
    """The pairs of ``x`` and ``y`` where both are positive and finite (what a log-log plot can show).

    Parameters
    ----------
    x, y : sequence of float

    Returns
    -------
    (list, list)
    """
    pairs = [(a, b) for a, b in zip(x, y) if a > 0 and b > 0 and math.isfinite(a) and math.isfinite(b)]
    return [a for a, _ in pairs], [b for _, b in pairs]


def loglog(ax, x, y, *args, **kwargs):
    """``ax.loglog(x, y, ...)`` on the positive, finite pairs only (both axes logarithmic even when none is).

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    x, y : sequence of float
    *args, **kwargs
        Passed on to :meth:`matplotlib.axes.Axes.plot`.
    """
    ax.set_xscale("log")
    ax.set_yscale("log")
    xs, ys = positive(x, y)
    if xs:
        ax.plot(xs, ys, *args, **kwargs)


def legend(ax, **kwargs):
    """``ax.legend(**kwargs)`` when something in ``ax`` has a label (nothing otherwise)."""
    if ax.get_legend_handles_labels()[0]:
        ax.legend(**kwargs)


def new_figure(n_panels=1, width=5.0, height=4.0):
    """A matplotlib figure (non-interactive Agg canvas) with ``n_panels`` side by side.

    Parameters
    ----------
    n_panels : int
    width, height : float
        Size of one panel [inch].

    Returns
    -------
    matplotlib.figure.Figure, list of matplotlib.axes.Axes
    """
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width * n_panels, height), layout="constrained")
    axes = [fig.add_subplot(1, n_panels, k + 1) for k in range(n_panels)]
    return fig, axes


def save_figure(fig, path):
    """Write ``fig`` as a PNG to ``path`` (parent folders are created) and return the path.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
    path : pathlib.Path

    Returns
    -------
    pathlib.Path
    """
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    return path


def format_seconds(seconds):
    """Wall time with three significant figures, e.g. ``0.0123`` or ``41.2`` [s]."""
    return f"{seconds:.3g}"
