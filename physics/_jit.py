"""One place that decides how physics functions are compiled.

Component functions are scalar and written so numba can compile them
(``njit``); the powertrains' step loops inline them.  Pure equations stay
callable from Python with plain floats for tests and exploration; functions
that read or write records take numpy record arrays' elements.

Compiled code is cached on disk.  numba invalidates a cached function only
when its *own* file changes, not when a component it inlines from another
file does, so the cache lives in a folder named after a hash of the physics
modules with compiled code (and of the glossary, which shapes the records): any edit
to them gets a fresh cache.  The folder is
``$NUMBA_CACHE_DIR/dray-<hash>`` or ``~/.cache/dray/numba-<hash>``.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

import numba
from numba import njit as _njit


def _source_hash() -> str:
    """Hash of every physics module with compiled code (and of the glossary, which shapes
    the records)."""
    h = hashlib.sha256()
    for f in sorted(Path(__file__).parent.glob("*.py")):
        text = f.read_bytes()
        if f.name != "glossary.py" and b"@jit" not in text and b"@njit" not in text:
            continue
        h.update(f.name.encode())
        h.update(text)
    h.update(numba.__version__.encode())
    return h.hexdigest()[:12]


def _cache_dir() -> str:
    base = os.environ.get("NUMBA_CACHE_DIR")
    if base:
        return str(Path(base) / f"dray-{_source_hash()}")
    root = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache"))
    return str(root / "dray" / f"numba-{_source_hash()}")


numba.config.CACHE_DIR = _cache_dir()


def jit(fn):
    return _njit(cache=True, nogil=True)(fn)


def jit_inline(fn):
    """``jit`` inlined into its callers at numba's IR level.

    For functions that take tuples of arrays (a component's tables, the route
    grid): a call boundary would count references to every array of the tuple
    on each call, which costs more than the function's own work in the step loop.
    """
    return _njit(cache=True, nogil=True, inline="always")(fn)
