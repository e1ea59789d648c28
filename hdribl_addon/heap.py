"""Frame-sized buffers reused from the heap instead of fresh pages each frame (Linux, glibc).

A final render hands its image to Blender through two frame-sized float buffers that Blender
allocates per frame: the engine's result (``begin_result``, filled by ``foreach_set``) and the
render result it is merged into (``end_result``). A 1920 x 1080 RGBA float buffer is 33.2 MB.
glibc serves an allocation of that size with ``mmap`` (its dynamic mmap threshold only rises
to the size of a freed block, and an equal request still takes ``mmap``) and gives the pages
back when it is freed, so every frame pays a page fault for each 4 KiB page it writes, about
16 000 faults: measured on llvmpipe's 2-core machine, 1080p, ``foreach_set`` 17 -> 5 ms and
``end_result`` 17 -> 7.5 ms once the buffers come from the heap (docs/REPORT.md).

:func:`keep_frame_buffers` sets glibc's mmap threshold to its largest value (32 MiB, so a
frame of up to 2 097 152 pixels, e.g. 1920 x 1080, is served from the heap) and its trim
threshold to 128 MiB (freed heap memory up to that size stays with the process for the next
frame instead of being returned to the system). Both are glibc's own tunables, the ones
``MALLOC_MMAP_THRESHOLD_`` / ``MALLOC_TRIM_THRESHOLD_`` set at start-up; larger frames keep
glibc's ``mmap`` path. Called once per process by the first final render; nothing is done on
other systems or C libraries, or when ``HDRIBL_HEAP_TUNING=0`` is in the environment. The
bpy module allocates with glibc's malloc (its ``__init__.so`` imports ``malloc`` / ``calloc`` /
``posix_memalign`` from GLIBC); a Blender build linked with jemalloc does not use these
tunables, and the call then changes nothing.
"""
from __future__ import annotations

import ctypes
import functools
import os
import platform
import sys

M_TRIM_THRESHOLD = -1  # glibc <malloc.h>
M_MMAP_THRESHOLD = -3
MMAP_THRESHOLD = 32 << 20  # glibc's upper bound (HEAP_MAX_SIZE / 2 on 64-bit): larger is refused
TRIM_THRESHOLD = 128 << 20  # two freed 1080p buffers (66 MB) stay in the heap
ENV = "HDRIBL_HEAP_TUNING"


@functools.cache
def keep_frame_buffers() -> bool:
    """Apply the heap tuning once per process; True if it is in effect (see the module doc)."""
    if os.environ.get(ENV, "1").strip() == "0":
        return False
    if not sys.platform.startswith("linux") or platform.libc_ver()[0] != "glibc":
        return False
    try:
        mallopt = ctypes.CDLL(None).mallopt  # the process's own C library
    except (OSError, AttributeError):
        return False
    mallopt.argtypes, mallopt.restype = (ctypes.c_int, ctypes.c_int), ctypes.c_int
    # mallopt returns 1 on success; the first call also stops glibc's dynamic adjustment
    return bool(mallopt(M_MMAP_THRESHOLD, MMAP_THRESHOLD)) and bool(mallopt(M_TRIM_THRESHOLD, TRIM_THRESHOLD))
