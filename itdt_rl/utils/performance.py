"""Process-wide performance settings for entry points and benchmarks (never at import).

Large batched environments allocate tens of MB per step (the UAV observation alone is
B x N x (3 + 7R) floats, 46 MB at B = 8192, N = 5, R = 40). glibc serves allocations
above ``M_MMAP_THRESHOLD`` (128 KiB, adapting up to 32 MiB) with fresh ``mmap`` pages
and trims freed heap memory above ``M_TRIM_THRESHOLD``, so each step pays the kernel to
zero and fault in new pages: on a 2-core machine this took about two thirds of the step
time. :func:`keep_freed_memory` raises both thresholds, so big buffers are recycled from
the heap instead. It changes the whole process's allocator, so the library itself never
calls it: a training entry point or a benchmark opts in.
"""
from __future__ import annotations

import ctypes
import ctypes.util
import logging

logger = logging.getLogger(__name__)

_M_TRIM_THRESHOLD = -1
_M_MMAP_THRESHOLD = -3
_INT_MAX = 2**31 - 1  # mallopt takes a C int


def keep_freed_memory(mmap_threshold: int = 1 << 30, trim_threshold: int = _INT_MAX) -> bool:
    """Makes glibc keep and reuse big freed buffers instead of returning them to the OS.

    Args:
        mmap_threshold: allocations at least this large (bytes) still get their own
            ``mmap``; below it they come from the heap (glibc caps it at 32 MiB on some
            versions, in which case the call reports failure).
        trim_threshold: free heap memory above this many bytes is returned to the OS.

    Returns:
        Whether both settings were applied (False off glibc, e.g. on macOS).

    Examples:
        >>> keep_freed_memory() in (True, False)
        True
    """
    name = ctypes.util.find_library("c")
    try:
        libc = ctypes.CDLL(name or "libc.so.6")
        mallopt = libc.mallopt
    except (OSError, AttributeError):
        logger.info("mallopt is not available: allocator settings left alone")
        return False
    mallopt.argtypes, mallopt.restype = [ctypes.c_int, ctypes.c_int], ctypes.c_int
    ok = bool(mallopt(_M_MMAP_THRESHOLD, min(int(mmap_threshold), _INT_MAX)))
    ok = bool(mallopt(_M_TRIM_THRESHOLD, min(int(trim_threshold), _INT_MAX))) and ok
    logger.info("allocator: mmap threshold %d, trim threshold %d (%s)", mmap_threshold,
                trim_threshold, "applied" if ok else "refused")
    return ok
