"""The C allocator of a ``diskjet`` process: large blocks go back to the system when they are freed.

A run allocates and frees arrays of N values again and again (set-up, tree
builds, snapshots, figures).  glibc's ``malloc`` serves blocks above its mmap
threshold with their own mappings, which ``free`` returns to the system; but it
raises that threshold (up to 32 MiB) each time such a block is freed, after
which arrays of up to 32 MiB (4 million float64) come from the heap, whose
freed space stays resident while anything above it is alive.  At N = 1e6 that
kept about 115 MiB of freed set-up arrays resident through the whole run.
Fixing the threshold keeps the mappings (and stops the adjustment);
:func:`trim` hands back the free pages that smaller blocks leave inside the
heap (``malloc_trim``), e.g. once a run's simulation is freed.
"""
import ctypes
import ctypes.util
import sys

__all__ = ["MMAP_THRESHOLD", "return_freed_memory", "trim"]

#: blocks from this size on get their own mapping [bytes] (glibc's default before it adjusts: 128 KiB); small
#: per-step arrays below it (masks of 1e5 particles) are reused from the heap
MMAP_THRESHOLD = 1 << 20

_M_MMAP_THRESHOLD = -3  # mallopt parameter of glibc's malloc.h


def _libc():
    if not sys.platform.startswith("linux"):
        return None
    try:
        return ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
    except OSError:
        return None


def return_freed_memory():
    """Fix glibc's mmap threshold at :data:`MMAP_THRESHOLD`, so that freed large arrays leave the resident set.

    Does nothing (and returns False) where the C library is not glibc.

    Returns
    -------
    bool
        Whether the threshold was set.
    """
    mallopt = getattr(_libc(), "mallopt", None)
    if mallopt is None:
        return False
    mallopt.argtypes = (ctypes.c_int, ctypes.c_int)
    mallopt.restype = ctypes.c_int
    return mallopt(_M_MMAP_THRESHOLD, MMAP_THRESHOLD) == 1


def trim():
    """Return the free pages inside glibc's heaps to the system (``malloc_trim(0)``; nothing elsewhere).

    Returns
    -------
    bool
        Whether any memory was returned.
    """
    malloc_trim = getattr(_libc(), "malloc_trim", None)
    if malloc_trim is None:
        return False
    malloc_trim.argtypes = (ctypes.c_size_t,)
    malloc_trim.restype = ctypes.c_int
    return malloc_trim(0) == 1
