"""Which CPU kernels drove a record: what its code and seed do not fix.

On one machine a record is a function of its route, seed, agent and code (docs/results.md,
"Determinism"). Across machines a sensor agent's records can differ: torch picks its
vectorised kernels by the CPU (ATen's CPU capability, oneDNN's instruction set, MKL's code
path), the last bits of the model's outputs move, and a closed loop amplifies them. The
privileged agents, numpy alone, have repeated to every digit across machines. So every
record carries :func:`kernel_fingerprint` in ``extras["kernels"]``, and records whose
fingerprints differ are not expected to match bit for bit (``scripts/paired_comparison.py``
says so when it pairs them). Measured with ``scripts/kernel_probe.py``.
"""

from __future__ import annotations

import functools
import os
import platform
import sys
from typing import Any

import numpy as np

KERNEL_ENV = (
    "ATEN_CPU_CAPABILITY",
    "ONEDNN_MAX_CPU_ISA",
    "MKL_CBWR",
    "MKL_ENABLE_INSTRUCTIONS",
    "NPY_DISABLE_CPU_FEATURES",
    "OPENBLAS_CORETYPE",
    "OPENCV_CPU_DISABLE",
)
"""Environment variables that choose the libraries' kernels; those set are recorded."""


@functools.lru_cache(maxsize=1)
def cpu_model() -> str:
    """The CPU's model name (``/proc/cpuinfo``, else ``platform.processor()``), or ''."""
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor()


def kernel_fingerprint() -> dict[str, Any]:
    """This process's CPU and kernel choices, JSON-safe.

    Keys: ``cpu`` (model name), ``machine`` (``platform.machine()``), ``numpy`` (version),
    ``env`` (the :data:`KERNEL_ENV` variables that are set), and where torch is loaded (the
    harness never imports it; a sensor agent does) ``torch`` (version), ``torch_cpu``
    (ATen's CPU capability, e.g. ``AVX512``) and ``torch_threads``.
    """
    out: dict[str, Any] = {
        "cpu": cpu_model(),
        "machine": platform.machine(),
        "numpy": np.__version__,
        "env": {k: os.environ[k] for k in KERNEL_ENV if k in os.environ},
    }
    torch = sys.modules.get("torch")
    if torch is not None:
        out["torch"] = torch.__version__
        out["torch_cpu"] = torch.backends.cpu.get_cpu_capability()
        out["torch_threads"] = torch.get_num_threads()
    return out
