"""Where a figure was measured: the software versions and the CPU that every reported figure
carries (``warpwalk walk --json``, a sweep's summary.json, ``warpwalk bench``), so that a figure
can be rerun on the same versions or told apart from one measured on others."""

from __future__ import annotations

import os
import platform
from importlib import metadata


def warp_version() -> str:
    """The installed warp-lang version, read from its package metadata (without importing Warp)."""
    return metadata.version("warp-lang")


def cpu_name() -> str:
    """The CPU model (Linux /proc/cpuinfo, else what the platform module reports)."""
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


VECTOR_FLAG_PREFIXES = ("sse", "ssse", "avx", "fma", "f16c", "amx", "asimd", "sve", "neon")  # SIMD families


def cpu_vector_extensions() -> list[str]:
    """The CPU's vector (SIMD) extensions as /proc/cpuinfo names them (x86 ``flags``: sse2, avx2, fma,
    avx512f, ...; ARM ``Features``: asimd, sve, ...), in its order; empty where there is no /proc/cpuinfo."""
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                key, _, value = line.partition(":")
                if key.strip() in ("flags", "Features"):
                    return [x for x in value.split() if x.startswith(VECTOR_FLAG_PREFIXES)]
    except OSError:
        pass
    return []


def measured_on() -> dict:
    """JSON-ready versions (warpwalk, warp-lang) and CPU (model, logical core count) of this run."""
    from . import __version__

    return {"warpwalk_version": __version__, "warp_version": warp_version(), "cpu": cpu_name(),
            "cpu_count": os.cpu_count()}  # fmt: skip
