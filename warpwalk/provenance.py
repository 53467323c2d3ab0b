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


def cpu_name(cpuinfo: str = "/proc/cpuinfo") -> str:
    """The CPU model (Linux /proc/cpuinfo, else what the platform module reports), with the x86 family
    and model numbers where /proc/cpuinfo has them ("AMD EPYC (family 26, model 2)": a virtual machine's
    model name often omits the generation, which the family tells: AMD 23 Zen 1-2, 25 Zen 3-4, 26 Zen 5)."""
    fields = {}
    try:
        with open(cpuinfo) as f:
            for line in f:
                key, _, value = line.partition(":")
                if not key.strip():
                    break  # the first processor's block only
                fields.setdefault(key.strip(), value.strip())
    except OSError:
        pass
    name = fields.get("model name") or platform.processor() or platform.machine()
    if "cpu family" in fields and "model" in fields:
        return f"{name} (family {fields['cpu family']}, model {fields['model']})"
    return name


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
