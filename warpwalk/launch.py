"""Kernel launching over CPU threads.

Warp runs a CPU launch on one core and releases the GIL while it runs, so the
N candidates are cut into contiguous slices launched from a thread pool.
Every kernel's last argument is ``cid_offset``: its threads handle candidates
``cid_offset + tid``. Each candidate's result is independent of the slicing.
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor

import warp as wp

from .runtime import DEVICE, prepare

_pool: ThreadPoolExecutor | None = None


def default_threads() -> int:
    """Threads per launch: $WARPWALK_THREADS, else the number of CPU cores."""
    return max(1, int(os.environ.get("WARPWALK_THREADS", os.cpu_count() or 1)))


def launch(kernel, n: int, args: list, threads: int | None = None) -> None:
    """Run ``kernel`` for candidates 0..n-1 (``args`` without the trailing cid_offset)."""
    global _pool
    prepare(kernel)
    t = max(1, min(threads or default_threads(), n))
    if t == 1:
        wp.launch(kernel, dim=n, inputs=[*args, 0], device=DEVICE)
        return
    if _pool is None or _pool._max_workers < t:
        _pool = ThreadPoolExecutor(max_workers=t, thread_name_prefix="warpwalk")
    bounds = [n * k // t for k in range(t + 1)]

    def run(k):
        wp.launch(kernel, dim=bounds[k + 1] - bounds[k], inputs=[*args, bounds[k]], device=DEVICE)

    for f in [_pool.submit(run, k) for k in range(t)]:
        f.result()
