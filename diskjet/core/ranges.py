"""Parallel loops that call a compiled range function through its address (Numba first-class functions).

A ``prange`` loop that calls a compiled function links that function's
code into its own, and Numba optimises and compiles the linked code again:
for the loop's generated function and once more for the function around it.
The density and force passes call a large function per chunk of leaves, and
that recompilation took 2.3 s of each pass's compilation.  A loop that
receives the function as an argument (a :class:`RangeFunction`) calls it
through its address instead, so the function is compiled once, on its own:
:func:`run_ranges` compiles both for the types of the arguments and calls
the loop.

The call goes through Numba's C wrapper of the function, which cannot pass
an exception back: a range function raises none, and reports what went
wrong through its outputs (as the density pass's ``status`` does).
"""
import numba
from numba import typeof, types

try:  # private: the dispatcher's own key of argument types (0.5 us for a pass's arguments, 10 us in Python)
    from numba._dispatcher import compute_fingerprint as _fingerprint
except ImportError:  # pragma: no cover - other Numba versions
    def _fingerprint(value):
        if isinstance(value, tuple):
            return tuple(_fingerprint(item) for item in value)
        flags = getattr(value, "flags", None)
        return (value.dtype.str, value.ndim, flags.num) if flags is not None else type(value)

__all__ = ["RangeFunction", "compile_ranges", "run_ranges"]


class RangeFunction(types.WrapperAddressProtocol):
    """The compiled ``function(first, last, *args)`` of one set of argument types, as a first-class function.

    ``address`` is that of Numba's C wrapper of the compiled function and
    ``signature`` its Numba signature.
    """

    def __init__(self, address, signature):
        self._address = address
        self._signature = signature

    def __wrapper_address__(self):
        return self._address

    def signature(self):
        """The Numba signature of the compiled function (``none(int64, int64, ...)``)."""
        return self._signature

    def __repr__(self):
        return f"<RangeFunction {self._signature}>"


#: (loop, function, fingerprint of the arguments) -> (the loop's compiled entry point, the RangeFunction)
_compiled = {}


def compile_ranges(loop, function, argtypes):
    """Compile ``function(first, last, *args)`` and ``loop(range_function, *args)`` for Numba types ``argtypes``.

    Returns the loop's compiled entry point and the :class:`RangeFunction`
    to call it with (both from Numba's cache when it holds them).
    """
    arguments = (types.int64, types.int64) + tuple(argtypes)
    function.compile(arguments)  # by the argument types alone, the key of Numba's cache (a full signature is not)
    result = function.overloads[arguments]
    address = result.library.get_pointer_to_function(result.fndesc.llvm_cfunc_wrapper_name)
    range_function = RangeFunction(address, result.signature)
    return loop.compile((types.FunctionType(result.signature),) + tuple(argtypes)), range_function


def run_ranges(loop, function, args):
    """``loop(range_function, *args)``, where ``range_function(first, last, *args)`` calls the Numba ``function``.

    ``loop`` is a Numba function (a ``prange`` over ranges) that calls its
    first argument; both are compiled for the types of ``args`` the first
    time they are seen.  Returns what ``loop`` returns.
    """
    if numba.config.DISABLE_JIT:  # plain Python functions: the loop calls the function itself
        return loop(function, *args)
    key = (loop, function, _fingerprint(args))
    found = _compiled.get(key)
    if found is None:
        found = _compiled[key] = compile_ranges(loop, function, tuple(typeof(value) for value in args))
    entry, range_function = found
    return entry(range_function, *args)
