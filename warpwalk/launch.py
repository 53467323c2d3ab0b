"""Kernel launching over CPU threads.

Warp runs a CPU launch on one core and releases the GIL while it runs, so the
N candidates are cut into contiguous slices launched from a thread pool.
Every kernel's last argument is ``cid_offset``: its threads handle candidates
``cid_offset + tid``. Each candidate's result is independent of the slicing.
There are SLICES_PER_THREAD slices per thread, taken by whichever thread is
free: on a machine shared with other jobs a core that gets less time does
fewer slices instead of holding up the whole launch.
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor

import warp as wp

from .errors import UserError
from .runtime import DEVICE, prepare

_pools: dict[int, ThreadPoolExecutor] = {}  # by thread count
SLICES_PER_THREAD = 4


def default_threads() -> int:
    """Threads per launch: $WARPWALK_THREADS, else the number of CPU cores."""
    text = os.environ.get("WARPWALK_THREADS", str(os.cpu_count() or 1))
    if not text.strip().isdigit() or int(text) < 1:
        raise UserError(f"WARPWALK_THREADS: must be a positive integer, got {text!r}")
    return int(text)


def launch(kernel, n: int, args: list, threads: int | None = None) -> None:
    """Run ``kernel`` for candidates 0..n-1 (``args`` without the trailing cid_offset)."""
    prepare(kernel)
    t = max(1, min(threads or default_threads(), n))
    if t == 1:
        wp.launch(kernel, dim=n, inputs=[*args, 0], device=DEVICE)
        return
    pool = _pools.get(t)
    if pool is None:
        pool = _pools[t] = ThreadPoolExecutor(max_workers=t, thread_name_prefix="warpwalk")
    slices = min(n, SLICES_PER_THREAD * t)
    bounds = [n * k // slices for k in range(slices + 1)]

    def run(k):
        wp.launch(kernel, dim=bounds[k + 1] - bounds[k], inputs=[*args, bounds[k]], device=DEVICE)

    for f in [pool.submit(run, k) for k in range(slices)]:
        f.result()
