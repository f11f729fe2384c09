"""The C allocator of a run: freed large arrays go back to the system.

A run allocates and frees arrays of N values again and again (set-up, tree
builds, snapshots, figures).  glibc's ``malloc`` serves blocks above its *mmap
threshold* with mappings of their own, which ``free`` returns to the system at
once, and the others from its heaps, whose freed space is reused but stays
resident.  By default the threshold starts at 128 KiB and rises (up to 32
MiB) to the size of each mapped block freed, so after the set-up of a disk of
1e6 particles its freed temporaries (arrays of 8 and 24 MB) stayed in the heap:
about 115 MiB resident through the whole run, and 56 MiB more at the peak of
a run to 0.16 yr (599 MiB against 543 MiB).

:func:`return_freed_memory` fixes the threshold at :data:`MMAP_THRESHOLD`
(and the heaps' trim threshold at twice that, the relation glibc keeps).  The
price is that a substep's large work arrays are mapped afresh each time, and
their pages faulted in: 1.2 million page faults in those 30 substeps instead
of 0.13 million, 3.4 s more system time in a run of 90 s of user time
(within the noise of the wall time on the shared two cores).  :func:`trim`
returns the free pages inside the heaps (``malloc_trim``), e.g. once a run's
simulation is freed.  Elsewhere than glibc (macOS, musl) both do nothing.
"""
import ctypes
import ctypes.util
import sys

__all__ = ["MMAP_THRESHOLD", "return_freed_memory", "trim"]

#: blocks from this size on get mappings of their own [bytes] (glibc's default before it adjusts: 128 KiB); the
#: small work arrays below it (masks of 1e5 particles) are reused from the heap
MMAP_THRESHOLD = 1 << 20

_M_TRIM_THRESHOLD, _M_MMAP_THRESHOLD = -1, -3  # mallopt parameters of glibc's malloc.h


def _libc():
    if not sys.platform.startswith("linux"):
        return None
    try:
        return ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
    except OSError:
        return None


def return_freed_memory():
    """Map every block from :data:`MMAP_THRESHOLD` on, so that freed large arrays leave the resident set.

    A fixed mmap threshold also fixes the trim threshold (the free space at the
    top of a heap kept for reuse), which glibc otherwise keeps at twice the
    mmap threshold: it is set to that.

    Returns
    -------
    bool
        Whether the thresholds were set (False where the C library is not glibc).
    """
    mallopt = getattr(_libc(), "mallopt", None)
    if mallopt is None:
        return False
    mallopt.argtypes = (ctypes.c_int, ctypes.c_int)
    mallopt.restype = ctypes.c_int
    return mallopt(_M_MMAP_THRESHOLD, MMAP_THRESHOLD) == 1 and mallopt(_M_TRIM_THRESHOLD, 2 * MMAP_THRESHOLD) == 1


def trim():
    """Return the free pages inside glibc's heaps to the system (``malloc_trim(0)``).

    Returns
    -------
    bool
        Whether any memory was returned (False where the C library is not glibc).
    """
    malloc_trim = getattr(_libc(), "malloc_trim", None)
    if malloc_trim is None:
        return False
    malloc_trim.argtypes = (ctypes.c_size_t,)
    malloc_trim.restype = ctypes.c_int
    return malloc_trim(0) == 1
