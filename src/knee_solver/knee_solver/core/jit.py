"""The two numba decorators of the explicit increment's hot path.

numba counts references to every array a compiled function holds: a call to a
function that is not inlined increfs and decrefs each array argument, and a
named tuple of arrays counts as all of its arrays (the rig model has 29, the
workspace 36). Each count is an atomic operation of a few nanoseconds. Before
this module the increment spent about a fifth of its time in them
(``perf`` on ``bench_increment.py``: ``NRT_incref`` and ``NRT_decref`` took
20 % of the samples).

``noalloc`` compiles a function without numba's runtime (NRT): no reference
counting at all. Such a function must not allocate (no ``np.empty``, no
array-valued expression, no ``.copy()``) and every function it calls that is
not itself decorated inherits that. It is safe because the arrays it is
passed are owned by its caller for the whole call. ``allocates`` marks a
function of the hot path that does allocate: it keeps the NRT when it is
called from a ``noalloc`` one (numba would otherwise inherit the caller's
setting and refuse to compile it), at the cost of counting its arguments.

Both cache their machine code across runs (``cache=True``), like every other
kernel here. numba keys a function's compiled versions by argument types only,
not by these flags: a plain ``njit`` callee takes the setting of whichever caller
compiles it first, so every function on the hot path carries one of the two
decorators. As with any numba cache, changing the flags here does not invalidate
the cached code of the modules that use them: clear their ``__pycache__/*.nb*``.
"""

from __future__ import annotations

from numba import njit

__all__ = ["allocates", "noalloc"]


def noalloc(fn=None, **options):
    """``njit(cache=True)`` without the NRT: for functions that never allocate.

    ``@noalloc`` or ``@noalloc(error_model="numpy", ...)`` (other ``njit`` options)."""
    def decorate(f):
        return njit(cache=True, _nrt=False, **options)(f)
    return decorate if fn is None else decorate(fn)


def allocates(fn):
    """``njit(cache=True)`` keeping the NRT, for an allocating function called from a ``noalloc`` one."""
    return njit(cache=True, _nrt=True)(fn)
