"""Particle snapshot files (netCDF4) for diskjet runs.

A run writes its particle snapshots to ``OUTDIR/snapshots.nc`` on a
``(snapshot, particle)`` grid, where ``particle`` is a stable particle id
``0 .. n_particles-1``. Snapshots are appended as the run goes and the file is
synced after every write, so a crash (even SIGKILL) leaves a readable file that
holds every snapshot written before it.

Layout
------
Dimensions: ``snapshot`` (unlimited), ``particle`` (n_particles), ``axis`` (3).

Coordinates: ``time(snapshot)`` float64 (``units``, ``long_name``,
``standard_name``), ``particle(particle)`` int64 ids, ``axis(axis)`` strings
``"x", "y", "z"``.

Data variables: SCALAR variables are ``(snapshot, particle)``, VECTOR variables
``(snapshot, particle, axis)``, float64 (``"f8"``), float32 (``"f4"``) or
int64 (``"i8"``). Each has ``units`` (an astropy-parsable string)
and ``long_name`` (and ``coordinates = "time"``, so that xarray shows
``time`` as a coordinate along ``snapshot``). Float variables use ``_FillValue = NaN``, integer variables
``_FillValue = -1``; a particle absent from a snapshot (e.g. accreted) keeps fill values in its column. A
variable whose spec says ``compress`` (the default for SCALAR ones) is zlib-compressed (level 1), the others
stored as they are; all are chunked by one snapshot and at most :data:`CHUNK_PARTICLES` particles.

Writing
-------
:meth:`SnapshotWriter.write` goes through the file one chunk of particle ids
at a time: each chunk's values are gathered from the caller's arrays (rows in
the order of its ids), scaled to the file's units and cast to the variable's
type there, so a snapshot of N particles needs memory for one chunk, not for
copies of the arrays.

Reading
-------
:func:`open_snapshots` returns an in-memory :class:`xarray.Dataset` (times stay
plain float64 with their ``units`` attribute, fill values stay visible as NaN /
-1). :func:`quantity` turns a DataArray into an :class:`astropy.units.Quantity`
(float64, also for float32 variables) and :func:`read_snapshot` returns one
snapshot as a dict of Quantities, reading only that snapshot.

The readers open the file itself, which HDF5's file locking allows only while
no process writes it; while one does (a running simulation) they take a copy
of the file's bytes and decode that copy, so they neither wait for nor lock
out the writer.
"""

from __future__ import annotations

import os
import time as _time
from pathlib import Path
from typing import Any, Mapping

import numpy as np
import netCDF4
import astropy.units as u
from astropy.units.utils import is_effectively_unity

__all__ = [
    "SCALAR",
    "VECTOR",
    "SnapshotWriter",
    "open_snapshots",
    "quantity",
    "read_snapshot",
    "snapshot_times",
]

SCALAR, VECTOR = "scalar", "vector"

CONVENTIONS = "CF-1.10"
AXIS_LABELS = ("x", "y", "z")

_SNAPSHOT_DIM, _PARTICLE_DIM, _AXIS_DIM = "snapshot", "particle", "axis"
_TIME_VAR = "time"
_RESERVED_NAMES = frozenset({_SNAPSHOT_DIM, _PARTICLE_DIM, _AXIS_DIM, _TIME_VAR})

_DTYPES = {"f8": np.dtype("f8"), "f4": np.dtype("f4"), "i8": np.dtype("i8")}
_FILL_VALUES = {"f8": np.nan, "f4": np.nan, "i8": -1}

#: most particles in one chunk of a variable: a chunk is compressed and written as a whole (a vector of float64 is
#: 1.5 MiB), so the writer's and the HDF5 chunk cache's buffers stay small whatever the number of particles
CHUNK_PARTICLES = 65536

#: HDF5 chunk cache of each variable [bytes]: one chunk (a chunk is written, or read, whole and once); netCDF's
#: default of 64 MiB per variable kept about 50 MB per snapshot of 1e6 particles resident until the file was closed
CHUNK_CACHE_BYTES = 2 << 20


def _small_chunk_caches(ds):
    """Give every variable of an open netCDF file a chunk cache of :data:`CHUNK_CACHE_BYTES`."""
    for var in ds.variables.values():
        var.set_var_chunk_cache(size=CHUNK_CACHE_BYTES, nelems=61, preemption=1.0)
_SPEC_KEYS = frozenset({"kind", "units", "long_name", "dtype", "compress"})

#: the filters of a variable that asks for compression (zlib shrank position and velocity by a sixth, a density
#: or a smoothing length by a fifth, at thirty times the cost of writing them; repeated values such as equal masses
#: or ids to a hundredth), and of one that does not
_COMPRESSION = {True: dict(zlib=True, complevel=1, shuffle=True), False: dict(zlib=False)}

# Default netCDF fill value of a float64 variable without its own _FillValue (the time coordinate); a trailing
# snapshot whose time still holds it was never completed.
_DEFAULT_F8_FILL = netCDF4.default_fillvals["f8"]


# ----------------------------------------------------------------------------
# validation helpers
# ----------------------------------------------------------------------------

def _parse_unit(units: Any, what: str) -> u.UnitBase:
    if not isinstance(units, str):
        raise TypeError(f"units of {what} must be a string, got {type(units).__name__}")
    try:
        return u.Unit(units, parse_strict="raise")
    except (ValueError, TypeError) as exc:
        raise ValueError(f"units {units!r} of {what} cannot be parsed by astropy.units.Unit: {exc}") from None


def _dtype_code(dtype: Any, name: str) -> str:
    try:
        dt = np.dtype(dtype)
    except TypeError:
        dt = None
    for code, ref in _DTYPES.items():
        if dt == ref:
            return code
    raise ValueError(f"variable {name!r}: dtype must be 'f8', 'f4' or 'i8', got {dtype!r}")


def _normalise_spec(name: Any, spec: Any) -> dict:
    if not isinstance(name, str) or not name:
        raise ValueError(f"variable names must be non-empty strings, got {name!r}")
    if "/" in name or name.startswith("_"):
        raise ValueError(f"variable name {name!r} is not a valid netCDF variable name")
    if name in _RESERVED_NAMES:
        raise ValueError(
            f"variable name {name!r} is reserved for a dimension or coordinate "
            f"(reserved: {sorted(_RESERVED_NAMES)})"
        )
    if not isinstance(spec, Mapping):
        raise TypeError(f"variable {name!r}: specification must be a dict, got {type(spec).__name__}")
    unknown = set(spec) - _SPEC_KEYS
    if unknown:
        raise ValueError(
            f"variable {name!r}: unknown specification keys {sorted(unknown)} "
            f"(allowed: {sorted(_SPEC_KEYS)})"
        )
    for key in ("kind", "units", "long_name"):
        if key not in spec:
            raise ValueError(f"variable {name!r}: specification is missing {key!r}")
    kind = spec["kind"]
    if kind not in (SCALAR, VECTOR):
        raise ValueError(f"variable {name!r}: kind must be {SCALAR!r} or {VECTOR!r}, got {kind!r}")
    units = spec["units"]
    _parse_unit(units, f"variable {name!r}")
    long_name = spec["long_name"]
    if not isinstance(long_name, str):
        raise TypeError(f"variable {name!r}: long_name must be a string")
    dtype = _dtype_code(spec.get("dtype", "f8"), name)
    compress = spec.get("compress", kind == SCALAR)
    if not isinstance(compress, (bool, np.bool_)):
        raise TypeError(f"variable {name!r}: compress must be True or False, got {compress!r}")
    return {"kind": kind, "units": units, "long_name": long_name, "dtype": dtype, "compress": bool(compress)}


def _check_global_attrs(attrs: Mapping | None) -> dict:
    if attrs is None:
        return {}
    if not isinstance(attrs, Mapping):
        raise TypeError(f"attrs must be a dict, got {type(attrs).__name__}")
    out = {}
    for key, value in attrs.items():
        if not isinstance(key, str) or not key or key.startswith("_"):
            raise ValueError(f"invalid global attribute name {key!r}")
        if isinstance(value, (bool, np.bool_)) or not isinstance(
            value, (str, int, float, np.integer, np.floating)
        ):
            raise TypeError(
                f"global attribute {key!r} must be a str, int or float, "
                f"got {type(value).__name__}"
            )
        out[key] = value
    return out


# ----------------------------------------------------------------------------
# writer
# ----------------------------------------------------------------------------

class SnapshotWriter:
    """Append particle snapshots to a netCDF4 file, syncing after each write.

    Parameters
    ----------
    path : str or Path
        The ``.nc`` file. Its directory is created if needed.
    n_particles : int
        Size of the ``particle`` dimension (particle ids ``0 .. n_particles-1``).
    variables : dict
        ``name -> dict(kind=SCALAR|VECTOR, units=str, long_name=str, dtype="f8"|"f4"|"i8")``
        (``dtype`` defaults to ``"f8"``; ``"f4"`` halves the file of values that are only output). SCALAR variables are
        ``(snapshot, particle)``, VECTOR variables ``(snapshot, particle, axis)``.
    time_units : str
        astropy-parsable unit of the time coordinate (``"s"``, ``"yr"``, ...).
    attrs : dict
        Global attributes (str / int / float values). ``Conventions = "CF-1.10"``
        is added unless given.
    overwrite : bool
        If False and ``path`` exists, raise :class:`FileExistsError` without
        touching anything on disk.

    The file is written in place (no temporary file) and synced after the
    header and after every snapshot, so it is readable at any time. Close it
    explicitly with :meth:`close` or use the writer as a context manager.
    """

    def __init__(self, path, n_particles, variables, time_units, attrs, overwrite=False):
        path = Path(path)
        # --- validate everything before anything touches the disk ---------
        if isinstance(n_particles, (bool, np.bool_)) or not isinstance(
            n_particles, (int, np.integer)
        ):
            raise TypeError(f"n_particles must be an int, got {type(n_particles).__name__}")
        n_particles = int(n_particles)
        if n_particles < 1:
            raise ValueError(f"n_particles must be >= 1, got {n_particles}")
        if not isinstance(variables, Mapping) or not variables:
            raise ValueError("variables must be a non-empty dict name -> specification")
        specs = {name: _normalise_spec(name, spec) for name, spec in variables.items()}
        _parse_unit(time_units, "the time coordinate")
        global_attrs = _check_global_attrs(attrs)

        if path.exists() and not overwrite:
            raise FileExistsError(
                f"snapshot file {str(path)!r} already exists; pass overwrite=True "
                f"to replace it or choose another output directory"
            )
        if path.is_dir():
            raise IsADirectoryError(f"snapshot path {str(path)!r} is a directory")

        path.parent.mkdir(parents=True, exist_ok=True)
        try:
            ds = netCDF4.Dataset(path, mode="w" if overwrite else "x", format="NETCDF4")
        except OSError as exc:
            if not overwrite and path.exists():
                raise FileExistsError(
                    f"snapshot file {str(path)!r} already exists; pass overwrite=True "
                    f"to replace it or choose another output directory"
                ) from None
            raise OSError(
                f"cannot create snapshot file {str(path)!r} ({exc}); "
                f"is another process holding it open?"
            ) from exc

        try:
            self._create_header(ds, n_particles, specs, time_units, global_attrs)
            ds.sync()
        except BaseException:
            ds.close()
            try:
                path.unlink()
            except OSError:
                pass
            raise

        self._setup(ds, path, n_particles, specs, time_units, n_written=0)

    # -- construction helpers ------------------------------------------------

    def _setup(self, ds, path, n_particles, specs, time_units, n_written):
        _small_chunk_caches(ds)
        self._ds = ds
        self._path = path
        self._n_particles = n_particles
        self._specs = specs
        self._time_units = time_units
        self._time_unit = u.Unit(time_units)
        self._units = {name: u.Unit(s["units"]) for name, s in specs.items()}
        self._n_written = n_written

    @staticmethod
    def _create_header(ds, n_particles, specs, time_units, global_attrs):
        attrs = {"Conventions": CONVENTIONS}
        attrs.update(global_attrs)
        ds.setncatts(attrs)

        ds.createDimension(_SNAPSHOT_DIM, None)
        ds.createDimension(_PARTICLE_DIM, n_particles)
        ds.createDimension(_AXIS_DIM, len(AXIS_LABELS))

        t = ds.createVariable(_TIME_VAR, "f8", (_SNAPSHOT_DIM,))
        t.setncatts({"units": time_units, "long_name": "simulation time", "standard_name": "time"})

        p = ds.createVariable(_PARTICLE_DIM, "i8", (_PARTICLE_DIM,))
        p.long_name = "particle id"
        p[:] = np.arange(n_particles, dtype=np.int64)

        a = ds.createVariable(_AXIS_DIM, str, (_AXIS_DIM,))
        a.long_name = "cartesian axis"
        a[:] = np.array(AXIS_LABELS, dtype=object)

        block = min(n_particles, CHUNK_PARTICLES)
        for name, spec in specs.items():
            if spec["kind"] == SCALAR:
                dims = (_SNAPSHOT_DIM, _PARTICLE_DIM)
                chunks = (1, block)
            else:
                dims = (_SNAPSHOT_DIM, _PARTICLE_DIM, _AXIS_DIM)
                chunks = (1, block, len(AXIS_LABELS))
            var = ds.createVariable(
                name,
                spec["dtype"],
                dims,
                fill_value=_FILL_VALUES[spec["dtype"]],
                chunksizes=chunks,
                **_COMPRESSION[spec.get("compress", spec["kind"] == SCALAR)],
            )
            # CF auxiliary coordinate: makes ``time`` a coordinate in xarray
            var.setncatts(
                {"units": spec["units"], "long_name": spec["long_name"], "coordinates": _TIME_VAR}
            )

    @classmethod
    def append_to(cls, path) -> "SnapshotWriter":
        """Reopen an existing snapshot file for appending (e.g. on restart).

        The variable list, particle count and time units are read from the
        file; writing continues at the next snapshot index. A trailing snapshot
        whose time was never written (a crash in the middle of a write) is not
        counted and is overwritten by the next :meth:`write`.
        """
        path = Path(path)
        if not path.is_file():
            raise FileNotFoundError(f"snapshot file {str(path)!r} does not exist")
        try:
            ds = netCDF4.Dataset(path, mode="a")
        except OSError as exc:
            raise OSError(
                f"cannot open snapshot file {str(path)!r} for appending ({exc}); "
                f"is another process holding it open?"
            ) from exc
        try:
            n_particles, specs, time_units, n_written = cls._read_header(ds, path)
        except RuntimeError as exc:  # the netCDF library's own errors
            ds.close()
            raise OSError(f"snapshot file {str(path)!r} cannot be read back for appending ({exc}); "
                          f"it may have been torn by a crash in a write") from exc
        except BaseException:
            ds.close()
            raise
        self = cls.__new__(cls)
        self._setup(ds, path, n_particles, specs, time_units, n_written)
        return self

    @staticmethod
    def _read_header(ds, path):
        dims = ds.dimensions
        for dim in (_SNAPSHOT_DIM, _PARTICLE_DIM, _AXIS_DIM):
            if dim not in dims:
                raise ValueError(f"{str(path)!r} is not a snapshot file: no {dim!r} dimension")
        if not dims[_SNAPSHOT_DIM].isunlimited():
            raise ValueError(f"{str(path)!r} is not a snapshot file: {_SNAPSHOT_DIM!r} is not unlimited")
        if _TIME_VAR not in ds.variables or "units" not in ds.variables[_TIME_VAR].ncattrs():
            raise ValueError(f"{str(path)!r} is not a snapshot file: no time coordinate with units")
        n_particles = len(dims[_PARTICLE_DIM])
        time_units = ds.variables[_TIME_VAR].getncattr("units")

        specs = {}
        for name, var in ds.variables.items():
            if name in _RESERVED_NAMES:
                continue
            if var.dimensions == (_SNAPSHOT_DIM, _PARTICLE_DIM):
                kind = SCALAR
            elif var.dimensions == (_SNAPSHOT_DIM, _PARTICLE_DIM, _AXIS_DIM):
                kind = VECTOR
            else:
                continue
            attrs = {k: var.getncattr(k) for k in var.ncattrs()}
            if "units" not in attrs:
                raise ValueError(f"variable {name!r} in {str(path)!r} has no 'units' attribute")
            specs[name] = _normalise_spec(
                name,
                {
                    "kind": kind,
                    "units": attrs["units"],
                    "long_name": attrs.get("long_name", name),
                    "dtype": var.dtype,
                },
            )
        if not specs:
            raise ValueError(f"{str(path)!r} holds no snapshot variables")

        tvar = ds.variables[_TIME_VAR]
        n_written = len(dims[_SNAPSHOT_DIM])
        if n_written:
            tvar.set_auto_mask(False)
            times = np.asarray(tvar[:], dtype=np.float64)
            tvar.set_auto_mask(True)
            while n_written and times[n_written - 1] == _DEFAULT_F8_FILL:
                n_written -= 1
        return n_particles, specs, time_units, n_written

    # -- properties -----------------------------------------------------------

    @property
    def path(self) -> Path:
        """The snapshot file being written."""
        return self._path

    @property
    def n_particles(self) -> int:
        """Length of the ``particle`` dimension (highest stable id + 1)."""
        return self._n_particles

    @property
    def variables(self) -> dict:
        """Normalised variable specifications (a copy)."""
        return {name: dict(spec) for name, spec in self._specs.items()}

    @property
    def time_units(self) -> str:
        """Units of the ``time`` coordinate (an astropy-parsable string, e.g. ``"yr"``)."""
        return self._time_units

    @property
    def n_written(self) -> int:
        """Number of snapshots in the file (the index the next write goes to)."""
        return self._n_written

    @property
    def closed(self) -> bool:
        """Whether the file has been closed."""
        return self._ds is None

    # -- writing --------------------------------------------------------------

    def write(self, time, ids, data, scale=None) -> int:
        """Append one snapshot and sync the file.

        Parameters
        ----------
        time : float or Quantity
            Simulation time, in ``time_units`` if a plain number.
        ids : int array (n,)
            Ids of the particles present, ``0 <= id < n_particles``, unique.
            Absent particles keep fill values in this snapshot.
        data : dict
            Every declared variable: ``(n,)`` for SCALAR, ``(n, 3)`` for VECTOR,
            rows in the order of ``ids``. Plain arrays are taken to be in the
            declared units (after the factor ``scale[name]`` where given);
            Quantities are converted to them.
        scale : dict, optional
            ``name -> float``: factors that turn plain arrays into the declared
            units (e.g. from code units); applied chunk by chunk, so no
            converted copy of an array is made.

        Returns the index of the snapshot written. Nothing is written if any
        argument is invalid.  A float32 variable with finite values beyond
        float32's range (3.4e38 in its units) raises ValueError naming it; that
        snapshot is then not counted (its time is never set).
        """
        if self._ds is None:
            raise ValueError(f"cannot write to closed snapshot file {str(self._path)!r}")

        t = self._as_time(time)
        row_of_id = self._rows_of_ids(ids)
        columns = self._as_columns(row_of_id, data, dict(scale or {}))

        index = self._n_written
        ds = self._ds
        for name, (values, factor) in columns.items():
            self._write_variable(ds.variables[name], name, index, row_of_id, values, factor)
        # time last: a snapshot whose time is set was written completely
        ds.variables[_TIME_VAR][index] = t
        ds.sync()
        self._n_written = index + 1
        return index

    def _write_variable(self, var, name, index, row_of_id, values, factor):
        """One variable of snapshot ``index``, one chunk of particle ids at a time."""
        spec = self._specs[name]
        dtype = _DTYPES[spec["dtype"]]
        tail = () if spec["kind"] == SCALAR else (len(AXIS_LABELS),)
        block = min(self._n_particles, CHUNK_PARTICLES)
        buffer = np.empty((block,) + tail, dtype=dtype)
        for first in range(0, self._n_particles, block):
            rows = row_of_id[first:first + block]
            present = rows >= 0
            out = buffer[:rows.size]
            out[...] = _FILL_VALUES[spec["dtype"]]
            chunk = values[rows[present]]
            if factor is not None:
                chunk = chunk * factor
            if dtype == np.float32 and chunk.dtype != np.float32:
                with np.errstate(over="ignore"):
                    narrow = chunk.astype(np.float32)
                if np.count_nonzero(np.isfinite(narrow)) != np.count_nonzero(np.isfinite(chunk)):
                    raise ValueError(f"variable {name!r} holds values beyond the float32 range (|x| > 3.4e38 "
                                     f"{spec['units']}); declare it 'f8' or write it in a larger unit")
                chunk = narrow
            out[present] = chunk
            var[index, first:first + rows.size, ...] = out

    def _as_time(self, time) -> float:
        if isinstance(time, u.Quantity):
            try:
                time = time.to_value(self._time_unit)
            except u.UnitConversionError as exc:
                raise ValueError(f"time: {exc}") from None
        arr = np.asarray(time)
        if arr.ndim != 0 or not (np.issubdtype(arr.dtype, np.integer) or np.issubdtype(arr.dtype, np.floating)):
            raise ValueError(f"time must be a real scalar, got {time!r}")
        t = float(arr)
        if not np.isfinite(t):
            raise ValueError(f"time must be finite, got {t}")
        return t

    def _rows_of_ids(self, ids) -> np.ndarray:
        """Row of ``ids`` that holds each particle id of the file, -1 for the ids absent (int64, n_particles)."""
        arr = np.asarray(ids)
        if arr.ndim != 1:
            raise ValueError(f"ids must be a 1-D array, got shape {arr.shape}")
        row_of_id = np.full(self._n_particles, -1, dtype=np.int64)
        if arr.size == 0:
            return row_of_id
        if not np.issubdtype(arr.dtype, np.integer):
            raise ValueError(f"ids must be integers, got dtype {arr.dtype}")
        if arr.size > self._n_particles:
            raise ValueError(f"{arr.size} ids given but the file has only {self._n_particles} particles")
        lo, hi = arr.min(), arr.max()
        if lo < 0 or hi >= self._n_particles:
            raise ValueError(
                f"particle ids must lie in [0, {self._n_particles - 1}], got range [{lo}, {hi}]"
            )
        row_of_id[arr] = np.arange(arr.size, dtype=np.int64)
        if np.count_nonzero(row_of_id >= 0) != arr.size:
            raise ValueError("particle ids must be unique")
        return row_of_id

    def _as_columns(self, row_of_id, data, scale) -> dict:
        """``name -> (array, factor or None)`` of every declared variable, checked; nothing is copied."""
        if not isinstance(data, Mapping):
            raise TypeError(f"data must be a dict name -> array, got {type(data).__name__}")
        missing = [name for name in self._specs if name not in data]
        unknown = [name for name in data if name not in self._specs]
        unknown += [name for name in scale if name not in self._specs and name not in unknown]
        if missing or unknown:
            parts = []
            if missing:
                parts.append(f"missing variables {missing}")
            if unknown:
                parts.append(f"unknown variables {unknown} (declared: {list(self._specs)})")
            raise KeyError("; ".join(parts))

        n = int(np.count_nonzero(row_of_id >= 0))
        columns = {}
        for name, spec in self._specs.items():
            value = data[name]
            factor = scale.get(name)
            if isinstance(value, u.Quantity):
                if factor is not None:
                    raise ValueError(f"variable {name!r}: a scale applies to plain arrays, got a Quantity")
                try:
                    factor = value.unit.to(self._units[name])
                except u.UnitConversionError as exc:
                    raise ValueError(f"variable {name!r}: {exc}") from None
                if is_effectively_unity(factor):
                    factor = None  # as Quantity.to_value: the values as they are
                value = value.value
            arr = np.asarray(value)
            expected = (n,) if spec["kind"] == SCALAR else (n, len(AXIS_LABELS))
            if arr.shape != expected:
                raise ValueError(
                    f"variable {name!r} ({spec['kind']}) must have shape {expected} "
                    f"for {n} particle ids, got {arr.shape}"
                )
            if spec["dtype"] == "i8":
                if not (np.issubdtype(arr.dtype, np.integer) or arr.dtype == np.bool_):
                    if arr.size:
                        raise ValueError(
                            f"variable {name!r} is an integer variable, got dtype {arr.dtype}"
                        )
                if factor is not None and factor != 1:
                    raise ValueError(f"variable {name!r} is an integer variable: it takes no scale")
                factor = None
            elif not (np.issubdtype(arr.dtype, np.floating) or np.issubdtype(arr.dtype, np.integer)):
                if arr.size:
                    raise ValueError(f"variable {name!r} must be real-valued, got dtype {arr.dtype}")
            columns[name] = (arr, None if factor is None else float(factor))
        return columns

    # -- closing --------------------------------------------------------------

    def close(self) -> None:
        """Close the file (idempotent)."""
        ds, self._ds = self._ds, None
        if ds is not None:
            ds.close()

    def __enter__(self) -> "SnapshotWriter":
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        self.close()

    def __repr__(self) -> str:
        state = "closed" if self._ds is None else "open"
        return (
            f"<SnapshotWriter {str(self._path)!r} ({state}): {self._n_written} snapshots, "
            f"{self._n_particles} particles, variables {list(self._specs)}>"
        )


# ----------------------------------------------------------------------------
# readers
# ----------------------------------------------------------------------------

_READ_ATTEMPTS = 10
_READ_RETRY_DELAY_S = 0.1


def _read_consistent_bytes(path: Path) -> bytes:
    """The file's bytes, taken while its size and mtime did not change."""
    for _ in range(_READ_ATTEMPTS):
        before = os.stat(path)
        buf = path.read_bytes()
        after = os.stat(path)
        if (
            before.st_size == after.st_size == len(buf)
            and before.st_mtime_ns == after.st_mtime_ns
        ):
            return buf
        _time.sleep(_READ_RETRY_DELAY_S)
    return buf


def _decode(nc, select):
    """The Dataset of an open netCDF file, raw (``select`` applied), loaded into memory."""
    import xarray as xr  # only readers need it (and pandas): a run writes with netCDF4 alone

    _small_chunk_caches(nc)
    store = xr.backends.NetCDF4DataStore(nc)
    with xr.open_dataset(
        store,
        decode_times=False,
        decode_timedelta=False,
        mask_and_scale=False,
    ) as ds:
        if select is not None:
            ds = select(ds)
        return ds.load()


def load_dataset(path, select=None) -> xr.Dataset:
    """A netCDF file read into memory as an xarray Dataset, raw (fill values kept, no unit handling).

    The file is opened directly, so only what ``select`` keeps is read, unless
    a process is writing it (HDF5's file locking then refuses the open): its
    bytes are then read until two reads agree, so that a file a running
    simulation is appending to is never seen half-written, and decoded from
    memory.

    Parameters
    ----------
    path : str or Path
        ``snapshots.nc`` or ``diagnostics.nc``.
    select : optional
        Snapshot selection passed on to the reader.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"snapshot file {str(path)!r} does not exist")
    try:
        nc = netCDF4.Dataset(str(path), mode="r")
    except OSError:
        pass  # most likely a writer holds the file
    else:
        try:
            return _decode(nc, select)
        finally:
            if nc.isopen():
                nc.close()
    last_exc: Exception | None = None
    for _ in range(_READ_ATTEMPTS):
        buf = _read_consistent_bytes(path)
        try:
            nc = netCDF4.Dataset(str(path), mode="r", memory=buf)
        except OSError as exc:
            # most likely caught the writer in the middle of a write
            last_exc = exc
            _time.sleep(_READ_RETRY_DELAY_S)
            continue
        try:
            return _decode(nc, select)
        finally:
            if nc.isopen():
                nc.close()
    raise OSError(f"cannot read snapshot file {str(path)!r}: {last_exc}") from last_exc


def open_snapshots(path) -> xr.Dataset:
    """Open a snapshot file as an in-memory :class:`xarray.Dataset`.

    ``time`` stays float64 with its ``units`` attribute (not decoded to dates
    or timedeltas), and fill values stay as stored (NaN for float variables, -1
    for integer variables, with ``_FillValue`` kept in ``attrs``). Everything is
    loaded into memory and the file is released, so this can be called on the
    file of a running simulation without blocking its writer.
    """
    return load_dataset(path)


def quantity(data_array) -> u.Quantity:
    """The values of a DataArray as an astropy Quantity in its ``units`` attribute.

    Integer arrays keep their integer dtype; float arrays are float64 (a
    float32 variable's values exactly, widened). Raises ValueError naming the
    variable if it has no (parsable) ``units`` attribute.
    """
    name = getattr(data_array, "name", None)
    attrs = getattr(data_array, "attrs", {})
    if "units" not in attrs:
        raise ValueError(f"variable {name!r} has no 'units' attribute")
    unit = _parse_unit(attrs["units"], f"variable {name!r}")
    values = np.asarray(data_array.values)
    if np.issubdtype(values.dtype, np.integer):
        return u.Quantity(values, unit, dtype=values.dtype)
    return u.Quantity(values, unit, dtype=np.float64)


def _present_mask(snap: xr.Dataset, names: list[str]) -> np.ndarray:
    """Particles present in one snapshot: a non-fill ``id`` if the file has an
    integer ``id`` variable, else any non-fill value in any variable."""
    def non_fill(da):
        vals = da.values
        fill = da.attrs.get("_FillValue", np.nan if vals.dtype.kind == "f" else -1)
        if vals.dtype.kind == "f" and np.isnan(fill):
            ok = ~np.isnan(vals)
        else:
            ok = vals != fill
        return ok if ok.ndim == 1 else ok.any(axis=tuple(range(1, ok.ndim)))

    if "id" in names and snap["id"].dtype.kind in "iu" and snap["id"].ndim == 1:
        return non_fill(snap["id"])
    mask = np.zeros(snap.sizes[_PARTICLE_DIM], dtype=bool)
    for name in names:
        mask |= non_fill(snap[name])
    return mask


def snapshot_times(path) -> u.Quantity:
    """The times of the snapshots in a snapshot file (a Quantity, one per snapshot), reading nothing else."""
    return quantity(load_dataset(path, lambda ds: ds[[_TIME_VAR]])[_TIME_VAR])


def read_snapshot(path, index=-1, variables=None) -> dict:
    """One snapshot as ``{name: Quantity}`` for every particle variable (or those named), plus ``"time"``.

    Only the particles present in that snapshot are returned (rows in particle
    id order); VECTOR variables have shape ``(n_present, 3)``.

    Parameters
    ----------
    path : str or Path
        A snapshot file.
    index : int
        Snapshot index (negative from the end).
    variables : sequence of str, optional
        Read only those of these that the file holds (and ``id``, which says
        which particles are present): a figure that needs positions, masses
        and smoothing lengths reads no more of the file than those.
    """
    if isinstance(index, (bool, np.bool_)) or not isinstance(index, (int, np.integer)):
        raise TypeError(f"index must be an int, got {type(index).__name__}")
    index = int(index)

    def select(ds):
        n = ds.sizes.get(_SNAPSHOT_DIM, 0)
        if not -n <= index < n:
            raise IndexError(f"snapshot index {index} out of range for {str(path)!r} with {n} snapshots")
        if variables is not None:
            keep = set(variables) | {"id"}
            ds = ds.drop_vars([name for name in ds.data_vars if name not in keep])
        return ds.isel({_SNAPSHOT_DIM: index})

    snap = load_dataset(path, select)
    names = [
        name
        for name, da in snap.data_vars.items()
        if da.dims[:1] == (_PARTICLE_DIM,) and name not in _RESERVED_NAMES
    ]
    mask = _present_mask(snap, names)
    out = {}
    for name in names:
        # one variable at a time, the file's copy dropped once converted
        out[name] = quantity(snap[name].isel({_PARTICLE_DIM: mask}))
        snap = snap.drop_vars(name)
    out["time"] = quantity(snap[_TIME_VAR])
    return out
