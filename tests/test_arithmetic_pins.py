"""The settings that change a run's arithmetic are pinned at package import (issue 14 §6).

Each check runs a fresh interpreter: the pins only work if they are set before
NumPy loads, and this test process has loaded it long ago.
"""

import os
import platform
import subprocess
import sys

import pytest

from beobot_drake.arithmetic_pins import (
    NUMPY_AVX512_GROUPS,
    OPENBLAS_CORE,
    arithmetic_pins,
    cpu_flags,
)

PINNED = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_CORETYPE",
          "NPY_DISABLE_CPU_FEATURES")
FLAGS = cpu_flags()
AVX2 = platform.machine() == "x86_64" and {"avx2", "fma"} <= FLAGS

# Prints the OpenBLAS kernel in use and a fingerprint of NumPy's float64 exp/log/arctan.
PROBE = """
import ctypes, glob, hashlib, os, sys
if sys.argv[1] == "package":
    import beobot_drake
import numpy as np
lib = glob.glob(os.path.join(os.path.dirname(np.__file__), "..", "numpy.libs", "*openblas*"))
name = "?"
if lib:
    f = getattr(ctypes.CDLL(lib[0]), "scipy_openblas_get_corename64_", None)
    if f is not None:
        f.restype = ctypes.c_char_p
        name = f().decode()
x = np.linspace(-30.0, 30.0, 4001)
y = np.concatenate([np.exp(x / 3), np.log(np.abs(x) + 1e-3), np.arctan(x)])
print(name, hashlib.sha256(y.tobytes()).hexdigest()[:16])
"""


def _probe(mode: str, **env: str) -> tuple[str, str]:
    clean = {k: v for k, v in os.environ.items() if k not in PINNED}
    out = subprocess.run([sys.executable, "-c", PROBE, mode], env={**clean, **env},
                         capture_output=True, text=True, check=True, timeout=120).stdout
    core, digest = out.split()
    return core, digest


@pytest.mark.skipif(not AVX2, reason="the kernels are pinned on x86-64 with AVX2 and FMA")
def test_importing_the_package_first_pins_the_kernels():
    core, digest = _probe("package")
    assert core == OPENBLAS_CORE
    if "avx512f" in FLAGS:
        assert digest == _probe("numpy", NPY_DISABLE_CPU_FEATURES=NUMPY_AVX512_GROUPS)[1]
        # Unpinned, this machine's AVX-512 loops give other last bits: the pin matters.
        assert digest != _probe("numpy")[1]


@pytest.mark.skipif(not AVX2, reason="the kernels are pinned on x86-64 with AVX2 and FMA")
def test_a_value_the_user_set_wins():
    core, digest = _probe("package", OPENBLAS_CORETYPE="Nehalem", NPY_DISABLE_CPU_FEATURES="")
    assert core == "Nehalem"
    assert digest == _probe("numpy", NPY_DISABLE_CPU_FEATURES="")[1]


def test_pins_by_machine():
    avx512 = frozenset({"avx2", "fma", "avx512f"})
    assert arithmetic_pins("x86_64", avx512, "2.4.6") == {
        "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "OPENBLAS_CORETYPE": "Haswell",
        "NPY_DISABLE_CPU_FEATURES": NUMPY_AVX512_GROUPS}
    # NumPy before 2.4 names its AVX-512 loops otherwise: not pinned (README).
    assert "NPY_DISABLE_CPU_FEATURES" not in arithmetic_pins("x86_64", avx512, "2.3.1")
    assert "NPY_DISABLE_CPU_FEATURES" not in arithmetic_pins("x86_64", avx512 - {"avx512f"},
                                                             "2.4.6")
    for machine, flags in (("x86_64", frozenset({"sse4_2"})), ("aarch64", avx512)):
        assert arithmetic_pins(machine, flags, "2.4.6") == {"OPENBLAS_NUM_THREADS": "1",
                                                            "OMP_NUM_THREADS": "1"}
