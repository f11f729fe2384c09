"""Parallel loops that call a compiled range function by address (diskjet.core.ranges)."""
import os
import subprocess
import sys

import numpy as np
import pytest
from numba import njit, prange

from diskjet.core.ranges import RangeFunction, compile_ranges, run_ranges

CHUNK = 7


@njit(nogil=True)
def _scaled_cumulative(first, last, values, scale, out, calls):
    # out[i] = scale * (sum of values[first..i]) within each range: the result shows where the ranges begin
    total = 0.0
    for i in range(first, last):
        total += values[i]
        out[i] = scale * total
    calls[first // CHUNK] += 1


@njit(parallel=True)
def _over_chunks(range_function, values, scale, out, calls):
    n_chunks = (values.size + CHUNK - 1) // CHUNK
    for chunk in prange(n_chunks):
        first = np.int64(chunk) * CHUNK
        range_function(first, min(first + CHUNK, values.size), values, scale, out, calls)


def _expected(values, scale):
    out = np.empty(values.size)
    for first in range(0, values.size, CHUNK):
        out[first:first + CHUNK] = scale * np.cumsum(values[first:first + CHUNK])
    return out


@pytest.mark.parametrize("n", [0, 1, CHUNK, 100])
def test_the_loop_calls_the_function_once_per_range(n):
    values = np.arange(1.0, n + 1.0)
    out = np.zeros(n)
    calls = np.zeros((n + CHUNK - 1) // CHUNK, dtype=np.int64)
    run_ranges(_over_chunks, _scaled_cumulative, (values, 2.0, out, calls))
    np.testing.assert_array_equal(out, _expected(values, 2.0))
    assert np.all(calls == 1)


def test_other_argument_types_get_their_own_compiled_version():
    # a strided view is another Numba type (layout 'A'): handed the C-contiguous version it would be read wrong
    base = np.arange(1.0, 201.0)
    calls = np.zeros(15, dtype=np.int64)
    contiguous, strided = base[:100].copy(), base[::2]
    out_c, out_s = np.zeros(100), np.zeros(100)
    run_ranges(_over_chunks, _scaled_cumulative, (contiguous, 1.0, out_c, calls))
    run_ranges(_over_chunks, _scaled_cumulative, (strided, 1.0, out_s, calls))
    np.testing.assert_array_equal(out_c, _expected(contiguous, 1.0))
    np.testing.assert_array_equal(out_s, _expected(strided, 1.0))
    layouts = {sig[2].layout for sig in _scaled_cumulative.signatures}  # (first, last, values, ...)
    assert layouts == {"C", "A"}


def test_the_loop_does_not_compile_the_function_into_itself():
    from numba import typeof

    values, out, calls = np.ones(10), np.zeros(10), np.zeros(2, dtype=np.int64)
    args = (values, 3.0, out, calls)
    entry, range_function = compile_ranges(_over_chunks, _scaled_cumulative, tuple(typeof(a) for a in args))
    assert isinstance(range_function, RangeFunction) and range_function.__wrapper_address__() > 0
    entry(range_function, *args)
    np.testing.assert_array_equal(out, _expected(values, 3.0))
    ir = _over_chunks.inspect_llvm(_over_chunks.signatures[-1])
    defined = [line for line in ir.splitlines() if line.startswith("define")]
    assert defined and not [line for line in defined if "_scaled_cumulative" in line]


def test_without_the_compiler_the_loop_calls_the_python_function():
    # NUMBA_DISABLE_JIT=1 (debugging, coverage): the same results from the plain functions
    script = ("import numpy as np\n"
              "from diskjet.core.ranges import run_ranges\n"
              "import test_core_ranges as t\n"
              "values = np.arange(1.0, 31.0); out = np.zeros(30); calls = np.zeros(5, dtype=np.int64)\n"
              "run_ranges(t._over_chunks, t._scaled_cumulative, (values, 2.0, out, calls))\n"
              "assert np.array_equal(out, t._expected(values, 2.0)) and np.all(calls == 1)\n"
              "print('ok')\n")
    done = subprocess.run([sys.executable, "-c", script], cwd=os.path.dirname(os.path.abspath(__file__)), capture_output=True, text=True, timeout=300,
                          env=dict(os.environ, NUMBA_DISABLE_JIT="1"))
    assert done.returncode == 0 and done.stdout.strip().endswith("ok"), done.stderr[-2000:]
