"""The settings that change a run's arithmetic, pinned before NumPy and VTK load (issue 14 §6).

Measured on an AVX-512 machine (README "Reproducibility"): the same seed gives the
same run with any number of OpenBLAS or llvmpipe threads, but OpenBLAS's kernel
(picked per CPU: SkylakeX here, Haswell on an AVX2 machine) and NumPy's AVX-512
loops (``exp``, ``log``, ``tan``, ``arctan`` in float64 differ in the last bits
from the AVX2 ones) do change the numbers, and a long run amplifies them into a
different path. So on x86-64 with AVX2 and FMA OpenBLAS takes its Haswell kernels
and NumPy leaves its AVX-512 loops, which makes every such machine compute alike.
Only unset variables are set: a value the user gives wins. This module must not
import NumPy (it runs before it).
"""

from __future__ import annotations

import os
import platform
from collections.abc import MutableMapping
from importlib import metadata
from pathlib import Path

# Threads (issue 13): OpenBLAS's workers spin on the brain's small matrices for ~16 ms
# of CPU per simulated second, and a run's parallelism is its modules' own.
THREADS = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}
# An OpenBLAS kernel every x86-64 machine with AVX2 and FMA runs.
OPENBLAS_CORE = "Haswell"
# NumPy >= 2.4's dispatch groups above x86-64-v3 (AVX2, FMA).
NUMPY_AVX512_GROUPS = "X86_V4 AVX512_ICL AVX512_SPR"


def cpu_flags(cpuinfo: Path = Path("/proc/cpuinfo")) -> frozenset[str]:
    """The CPU's feature flags (Linux x86), empty where they cannot be read."""
    try:
        for line in cpuinfo.read_text().splitlines():
            if line.startswith("flags"):
                return frozenset(line.partition(":")[2].split())
    except OSError:
        pass
    return frozenset()


def arithmetic_pins(machine: str, flags: frozenset[str], numpy_version: str) -> dict[str, str]:
    """The environment variables that make this machine compute as every AVX2 machine."""
    pins = dict(THREADS)
    if machine not in ("x86_64", "AMD64") or not {"avx2", "fma"} <= flags:
        return pins
    pins["OPENBLAS_CORETYPE"] = OPENBLAS_CORE
    major_minor = tuple(int(p) for p in numpy_version.split(".")[:2] if p.isdigit())
    if "avx512f" in flags and major_minor >= (2, 4):
        pins["NPY_DISABLE_CPU_FEATURES"] = NUMPY_AVX512_GROUPS
    return pins


def pin_arithmetic(environ: MutableMapping[str, str] = os.environ) -> dict[str, str]:
    """Set the unset ``arithmetic_pins`` in ``environ``; returns those now in force."""
    try:
        numpy_version = metadata.version("numpy")
    except metadata.PackageNotFoundError:
        numpy_version = "0"
    pins = arithmetic_pins(platform.machine(), cpu_flags(), numpy_version)
    for name, value in pins.items():
        environ.setdefault(name, value)
    return {name: environ[name] for name in pins}
