"""Warp runtime set-up: CPU device, quiet logging, one compile notice per kernel.

warpwalk is a CPU product: every kernel runs on Warp's "cpu" device, one thread
per candidate. Compiled kernels are cached by Warp (``wp.config.kernel_cache_dir``);
the first run compiles them and says so once on stderr.
"""

from __future__ import annotations

import os
import sys
import threading

import warp as wp

DEVICE = "cpu"
# first compile of one kernel module [s] from a cold cache on 2 cores of an AMD EPYC (family 26, Zen 5),
# warp-lang 1.20.1: the kinematics module 4 s, the walk module 16-17 s (10.5 s before its controller
# functions were inlined); a walk compiles those two, the whole test suite four
COMPILE_SECONDS = (4, 17)


def _init_quietly() -> None:
    """wp.init() without its banner, and without the native "no CUDA driver" line that
    every CPU-only machine would print (warpwalk never uses CUDA)."""
    wp.config.log_level = wp.LOG_WARNING
    saved = os.dup(2)
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        sys.stderr.flush()
        os.dup2(devnull, 2)
        wp.init()
    finally:
        os.dup2(saved, 2)
        os.close(saved)
        os.close(devnull)


_init_quietly()


def zeros(shape, dtype) -> wp.array:
    """Zero-filled Warp array on the simulation device."""
    return wp.zeros(shape, dtype=dtype, device=DEVICE)


def make_struct(cls, **fields):
    """Warp struct ``cls`` with the given fields set: the one way the host assembles kernel structs."""
    s = cls()
    for name, value in fields.items():
        setattr(s, name, value)
    return s


def copy_struct(cls, s):
    """A shallow copy of struct ``s`` of type ``cls`` (the same arrays, its own scalars)."""
    return make_struct(cls, **{name: getattr(s, name) for name in cls.vars})


def clone_struct(cls, s):
    """A deep copy of struct ``s`` of type ``cls``: its own copies of the arrays, its own scalars."""
    return make_struct(cls, **{name: wp.clone(v) if isinstance(v, wp.array) else v
                               for name, v in ((name, getattr(s, name)) for name in cls.vars)})  # fmt: skip


_ready: set[int] = set()
_lock = threading.Lock()


def prepare(kernel) -> None:
    """Load (compiling if not cached) the module of ``kernel``; tell the user if it takes a while."""
    key = id(kernel)
    if key in _ready:
        return
    with _lock:
        if key in _ready:
            return
        notice = threading.Timer(
            1.0,
            lambda: print(
                f"warpwalk: compiling Warp kernels ({kernel.key}), about {COMPILE_SECONDS[0]}-{COMPILE_SECONDS[1]} s "
                "on 2 cores; first run only, cached afterwards...",
                file=sys.stderr,
                flush=True,
            ),
        )
        notice.daemon = True
        notice.start()
        try:
            wp.load_module(kernel.module, device=DEVICE)
        finally:
            notice.cancel()
        _ready.add(key)
