"""One place that decides how physics functions are compiled.

All component functions are scalar, side-effect free and written so numba can
compile them (``njit``); the simulation kernel inlines them into one loop.
They stay callable from Python with plain floats for tests and exploration.
"""

from numba import njit as _njit


def jit(fn):
    return _njit(cache=True, nogil=True)(fn)
