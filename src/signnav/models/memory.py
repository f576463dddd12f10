"""Keep freed memory in the process for reuse: CPU training without the kernel's page-zeroing.

A training update of ``small`` at 1,024 frames allocates activations of hundreds of MB. glibc's malloc
serves any request over 32 MB with a fresh ``mmap`` and gives it back with ``munmap`` when freed, so every
update the kernel maps and zero-fills gigabytes of pages again: a quarter of the training process's CPU time
was system time on the machine this was measured on (benchmarks/README.md "Memory allocator"). With mmap off
and the heap never trimmed, freed blocks are reused from the heap: few page faults after the first update,
for more resident memory: the heap keeps the holes that blocks of other sizes leave, and grows (a training
process of 5.7 GB grew to 11.4 GB at once and to 15.9 GB over 35 minutes). :func:`release_freed_memory`,
which ``signnav train`` calls every 10 updates, hands the free pages back to the kernel (``malloc_trim``)
while keeping the heap's layout, so the resident memory stays near what ten updates need, and only the
first update after it faults its pages in again.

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

_libc = None  # glibc, once keep_freed_memory has set it up


def keep_freed_memory() -> bool:
    """Ask glibc's malloc to reuse freed memory (no mmap for large blocks, no heap trimming).

    Returns whether it is in effect. ``SIGNNAV_MALLOC=system`` leaves the allocator as it is."""
    global _libc
    if _libc is not None:
        return True
    if os.environ.get("SIGNNAV_MALLOC", "") == "system" or not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        libc.mallopt.argtypes = [ctypes.c_int, ctypes.c_int]
        libc.malloc_trim.argtypes = [ctypes.c_size_t]
    except (OSError, AttributeError):  # not glibc
        return False
    if libc.mallopt(M_MMAP_MAX, 0) and libc.mallopt(M_TRIM_THRESHOLD, _NEVER_TRIM):
        _libc = libc
    return _libc is not None


def release_freed_memory() -> bool:
    """Give the pages of freed heap memory back to the kernel (glibc's ``malloc_trim(0)``), when
    :func:`keep_freed_memory` is in effect; returns whether it ran."""
    if _libc is None:
        return False
    _libc.malloc_trim(0)
    return True
