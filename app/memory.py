"""Hand freed heap memory back to the operating system in a long-running server.

glibc's malloc keeps memory that Python, numpy and CasADi have freed in its per-thread arenas
for reuse; with the runner thread, viser's threads and many short-lived arrays per replan, the
resident size of ``agv serve`` crept up by about 3 MB a minute although nothing leaked (a
10-minute soak without a browser: +8.6 % in 4 minutes, flat when the heap is trimmed every
10 s; bench/serve_soak.py). ``malloc_trim(0)`` returns the free pages. Elsewhere than glibc it
does nothing.
"""

from __future__ import annotations

import ctypes
import ctypes.util


def _malloc_trim() -> ctypes._CFuncPtr | None:
    name = ctypes.util.find_library("c")
    try:
        trim = ctypes.CDLL(name).malloc_trim if name else None
    except (OSError, AttributeError):
        return None
    if trim is not None:
        trim.argtypes, trim.restype = [ctypes.c_size_t], ctypes.c_int
    return trim


_TRIM = _malloc_trim()


def release_freed_memory() -> None:
    """Return the heap's free pages to the operating system (glibc ``malloc_trim(0)``)."""
    if _TRIM is not None:
        _TRIM(0)
