"""Keep freed memory in the process for reuse: CPU training without the kernel's page-zeroing.

A training update of ``small`` at 1,024 frames allocates activations of hundreds of MB. glibc's malloc
serves any request over 32 MB with a fresh ``mmap`` and gives it back with ``munmap`` when freed, so every
update the kernel maps and zero-fills gigabytes of pages again: a quarter of the training process's CPU time
was system time on the machine this was measured on (benchmarks/README.md "Memory allocator"). With mmap off
and the heap never trimmed, freed blocks are reused from the heap: no page faults after the first update,
for some 10-15 % more resident memory.

This changes how memory is found, never what is computed. It is set by ``signnav train`` and
``signnav bench policy`` on Linux with glibc; elsewhere (macOS, musl) it does nothing.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os
import sys

M_TRIM_THRESHOLD = -1
M_MMAP_MAX = -4
_NEVER_TRIM = 2**31 - 1  # mallopt takes an int: 2 GB of free heap top before glibc gives any back

_kept = False


def keep_freed_memory() -> bool:
    """Ask glibc's malloc to reuse freed memory (no mmap for large blocks, no heap trimming).

    Returns whether it is in effect. ``SIGNNAV_MALLOC=system`` leaves the allocator as it is."""
    global _kept
    if _kept:
        return True
    if os.environ.get("SIGNNAV_MALLOC", "") == "system" or not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        mallopt = libc.mallopt
    except (OSError, AttributeError):  # not glibc
        return False
    mallopt.argtypes = [ctypes.c_int, ctypes.c_int]
    mallopt.restype = ctypes.c_int
    _kept = bool(mallopt(M_MMAP_MAX, 0)) and bool(mallopt(M_TRIM_THRESHOLD, _NEVER_TRIM))
    return _kept
