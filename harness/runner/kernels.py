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
from collections.abc import Sequence
from importlib import metadata
from typing import Any

from metrics.records import RouteResult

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

SIMD_FLAGS = ("sse4_2", "avx", "avx2", "fma", "avx_vnni", "avx512f", "avx512bw", "avx512vl",
              "avx512dq", "avx512_vnni", "avx512_bf16", "amx_tile")
"""The CPU flags by which torch, oneDNN, MKL, numpy and OpenCV pick their kernels
(torch's ATen, for one, runs its AVX512 kernels where avx512f, bw, vl and dq are all there)."""


@functools.lru_cache(maxsize=1)
def cpu_info() -> tuple[str, tuple[str, ...]]:
    """(model name, the :data:`SIMD_FLAGS` it has) from ``/proc/cpuinfo``; elsewhere
    ``platform.processor()`` and no flags."""
    model, flags = "", set()
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as f:
            for line in f:
                key, _, value = line.partition(":")
                if key.strip() == "model name" and not model:
                    model = value.strip()
                elif key.strip() == "flags" and not flags:
                    flags = set(value.split())
    except OSError:
        pass
    return model or platform.processor(), tuple(f for f in SIMD_FLAGS if f in flags)


def simd_level(flags: tuple[str, ...] | list[str]) -> str:
    """The widest vector unit of ``flags``: ``AVX512``, ``AVX2``, ``AVX`` or ``SSE``."""
    if {"avx512f", "avx512bw", "avx512vl", "avx512dq"} <= set(flags):
        return "AVX512"
    return "AVX2" if "avx2" in flags else "AVX" if "avx" in flags else "SSE"


@functools.cache
def _version(package: str) -> str | None:
    try:
        return metadata.version(package)
    except metadata.PackageNotFoundError:
        return None


def kernel_fingerprint() -> dict[str, Any]:
    """This machine's CPU and the libraries that pick kernels by it, JSON-safe.

    Keys: ``cpu`` (model name), ``machine`` (``platform.machine()``), ``simd`` (the
    :data:`SIMD_FLAGS` present), ``numpy``, ``torch`` and ``opencv`` (installed versions,
    None where missing) and ``env`` (the :data:`KERNEL_ENV` variables that are set). Read
    without importing torch, so a record's fingerprint does not depend on what its
    process happened to load.
    """
    cpu, simd = cpu_info()
    return {
        "cpu": cpu,
        "machine": platform.machine(),
        "simd": list(simd),
        "numpy": _version("numpy"),
        "torch": _version("torch"),
        "opencv": _version("opencv-python-headless"),
        "env": {k: os.environ[k] for k in KERNEL_ENV if k in os.environ},
    }


def describe(fingerprint: dict[str, Any]) -> str:
    """A :func:`kernel_fingerprint` in a few words: CPU, vector level, library versions and
    the kernel variables set (the full flags and the OpenCV version are left out)."""
    env = "".join(f", {k}={v}" for k, v in sorted(fingerprint.get("env", {}).items()))
    cpu = fingerprint.get("cpu") or fingerprint.get("machine", "?")
    return (f"{cpu} {simd_level(fingerprint.get('simd', []))}, numpy "
            f"{fingerprint.get('numpy')}, torch {fingerprint.get('torch')}{env}")


def mixed_kernels_note(results: Sequence[RouteResult]) -> str | None:
    """A one-line note when the records that drove (game time > 0) do not all name this
    machine's kernels, as a resume on another machine leaves them; None when they do."""
    here = kernel_fingerprint()
    driven = [r.extras for r in results if r.duration_game_s > 0]
    other = sum(e.get("kernels") != here for e in driven)
    if other == 0:
        return None
    unnamed = sum("kernels" not in e for e in driven)
    return (f"{other} of {len(driven)} driven records are not known to come from this "
            f"machine's CPU kernels ({other - unnamed} name others, {unnamed} name none); a "
            "sensor agent's records differ across kernels, so this run may mix machines "
            "(docs/results.md, 'Determinism')")
