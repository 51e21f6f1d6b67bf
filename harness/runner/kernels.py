"""Which CPU kernels drove a record: what its code and seed do not fix.

On one machine a record is a function of its route, seed, agent and code (docs/results.md,
"Determinism"). Across machines a sensor agent's records can differ: torch picks its
vectorised kernels by the CPU (ATen's CPU capability, oneDNN's instruction set, MKL's code
path), the last bits of the model's outputs move, and a closed loop amplifies them. The
privileged agents, numpy alone, have repeated to every digit across machines. So every
record carries :func:`kernel_fingerprint` in ``extras["kernels"]``, and records whose
fingerprints differ are not expected to match bit for bit (``scripts/paired_comparison.py``
says so when it pairs them). Measured with ``scripts/kernel_probe.py``.

``--kernels portable`` (:class:`KernelMode`) pins torch's kernels instead of letting the CPU
choose them: ATen's AVX2 kernels, MKL's COMPATIBLE branch in strict mode, and no oneDNN. A
run chooses it in its parent before torch runs (:func:`select_kernels`), and every worker
checks it before its first record (:func:`enter_kernels`). Records driven so carry ``"mode":
"portable"``, and the tools compare them without the CPU's name and flags
(:func:`kernel_key`). What was verified, and on what, is in docs/results.md
("Determinism").
"""

from __future__ import annotations

import enum
import functools
import importlib.util
import os
import platform
import sys
from collections.abc import Sequence
from importlib import metadata
from pathlib import Path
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
    "GLIBC_TUNABLES",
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
        **({"mode": _mode.value} if _mode is not KernelMode.NATIVE else {}),
    }


class KernelMode(enum.Enum):
    """Which kernels torch runs (``--kernels``)."""

    NATIVE = "native"
    """The ones torch, MKL and oneDNN pick for this CPU: the fastest; records repeat on this
    machine's kernels only."""
    PORTABLE = "portable"
    """:data:`PORTABLE_ENV` and oneDNN off, meant to be the same on every x86-64 CPU with
    AVX2 and FMA (checked on one machine against an emulated AVX2 CPU); slower
    (docs/performance.md)."""


PORTABLE_ENV = {"ATEN_CPU_CAPABILITY": "avx2", "MKL_CBWR": "COMPATIBLE,STRICT"}
"""What the portable mode sets before torch runs. ``ATEN_CPU_CAPABILITY`` caps the
vectorised kernels torch dispatches to (its docs, "CPU capability"); ``avx2`` is the same
code on Intel and AMD. ``MKL_CBWR`` is MKL's Conditional Numerical Reproducibility (Intel's
developer reference, "Obtaining Numerically Reproducible Results"): COMPATIBLE is the one
branch MKL runs on Intel and non-Intel CPUs alike (``AVX2`` falls back to ``AUTO`` on this
project's AMD machine, read back with MKL's ``cbwr_get``), and STRICT keeps it independent
of memory alignment. oneDNN has no such mode, so the portable mode turns it off
(``torch.backends.mkldnn``), and convolutions run on ATen and MKL."""

PORTABLE_CPU_FLAGS = ("avx2", "fma")
"""The CPU flags the portable kernels need (ATen's AVX2 kernels are built with FMA)."""

_MKL_BRANCH = 0x10003
"""MKL's ``cbwr_get(MKL_CBWR_ALL)`` under COMPATIBLE,STRICT (MKL_CBWR_COMPATIBLE = 3,
MKL_CBWR_STRICT = 0x10000 in ``mkl_service.h``)."""

_mode = KernelMode.NATIVE


class KernelModeError(RuntimeError):
    """The kernel mode cannot be set up here (one line: what, and what to do)."""


def portable_problem() -> str | None:
    """Why this machine cannot run the portable kernels, or None when it can."""
    if platform.machine().lower() not in ("x86_64", "amd64"):
        return f"portable kernels are defined for x86-64 CPUs, and this is {platform.machine()}"
    missing = [f for f in PORTABLE_CPU_FLAGS if f not in cpu_info()[1]]
    if missing:
        return f"portable kernels need a CPU with {' and '.join(PORTABLE_CPU_FLAGS)}; this " \
               f"one ({cpu_info()[0] or 'unknown'}) lacks {', '.join(missing)}"
    return None


def _torch_problem() -> str | None:
    """Why the loaded torch cannot run the portable kernels, or None when it can (then
    oneDNN is turned off). Reads back ATen's capability and MKL's branch."""
    import torch

    capability = torch.backends.cpu.get_cpu_capability()
    if capability != "AVX2":
        return f"torch already runs its {capability} kernels in this process"
    branch = _mkl_branch(torch)
    if branch is not None and branch != _MKL_BRANCH:
        return f"MKL already runs CNR branch {branch:#x} (not COMPATIBLE,STRICT)"
    torch.backends.mkldnn.enabled = False
    return None


def _mkl_branch(torch) -> int | None:
    """MKL's CNR branch as ``cbwr_get`` reads it, or None where torch has no MKL symbol."""
    import ctypes

    try:
        lib = ctypes.CDLL(str(Path(torch.__file__).parent / "lib" / "libtorch_cpu.so"))
        get = lib.mkl_serv_cbwr_get
    except (OSError, AttributeError):
        return None
    get.restype, get.argtypes = ctypes.c_int, [ctypes.c_int]
    return get(-1) & 0xFFFFFFFF


def select_kernels(mode: KernelMode) -> None:
    """Choose the kernels of this process and of the workers it starts, for the life of the
    process: call it before torch runs (``ib-eval`` does it first). The portable mode sets
    :data:`PORTABLE_ENV`; a process that runs torch itself then calls :func:`enter_kernels`.

    Raises:
        KernelModeError: the CPU cannot run them (:func:`portable_problem`), a variable of
            :data:`PORTABLE_ENV` is set to another value, or torch already runs others here.
    """
    global _mode
    if mode is KernelMode.NATIVE:
        if _mode is KernelMode.PORTABLE:
            raise KernelModeError("portable kernels were chosen in this process and hold for "
                                  "its life; start a new process for native ones")
        return
    if (problem := portable_problem()) is not None:
        raise KernelModeError(f"{problem}; use --kernels native")
    for key, value in PORTABLE_ENV.items():
        if os.environ.get(key, value) != value:
            raise KernelModeError(f"--kernels portable sets {key}={value}, but {key}="
                                  f"{os.environ[key]} is set; unset it")
    before = {k: os.environ.get(k) for k in PORTABLE_ENV}
    os.environ.update(PORTABLE_ENV)
    if "torch" in sys.modules and (problem := _torch_problem()) is not None:
        for key, value in before.items():  # leave the process as it was
            if value is None:
                os.environ.pop(key, None)
        raise KernelModeError(f"{problem}; choose --kernels portable before torch runs "
                              "(start a new process)")
    _mode = mode


def enter_kernels(mode: KernelMode) -> None:
    """In a worker, before its first record: check that ``mode``'s kernels are the ones
    that run, and turn oneDNN off for the portable mode (importing torch where installed).

    Raises:
        KernelModeError: they are not (the worker did not inherit :data:`PORTABLE_ENV`).
    """
    global _mode
    if mode is KernelMode.PORTABLE:
        unset = [k for k, v in PORTABLE_ENV.items() if os.environ.get(k) != v]
        if unset:
            raise KernelModeError(f"portable kernels: this worker lacks {', '.join(unset)} "
                                  "(start it from select_kernels' process)")
        if importlib.util.find_spec("torch") is not None and \
                (problem := _torch_problem()) is not None:
            raise KernelModeError(f"portable kernels: {problem}")
    _mode = mode


def kernel_key(fingerprint: dict[str, Any]) -> dict[str, Any]:
    """The part of a :func:`kernel_fingerprint` by which records may differ: all of it for
    native kernels; for portable ones, all but the CPU's name and flags and the kernel
    variables other than :data:`PORTABLE_ENV` (portable records did not change under those
    in the checks of docs/results.md, "Determinism")."""
    if fingerprint.get("mode") != KernelMode.PORTABLE.value:
        return dict(fingerprint)
    key = {k: v for k, v in fingerprint.items() if k not in ("cpu", "simd")}
    key["env"] = {k: v for k, v in fingerprint.get("env", {}).items() if k in PORTABLE_ENV}
    return key


def describe(fingerprint: dict[str, Any]) -> str:
    """A :func:`kernel_fingerprint` in a few words: CPU, vector level, library versions and
    the kernel variables set (the full flags and the OpenCV version are left out)."""
    env = "".join(f", {k}={v}" for k, v in sorted(fingerprint.get("env", {}).items()))
    if fingerprint.get("mode") == KernelMode.PORTABLE.value:
        return (f"portable kernels on {fingerprint.get('machine', '?')}, numpy "
                f"{fingerprint.get('numpy')}, torch {fingerprint.get('torch')}")
    cpu = fingerprint.get("cpu") or fingerprint.get("machine", "?")
    return (f"{cpu} {simd_level(fingerprint.get('simd', []))}, numpy "
            f"{fingerprint.get('numpy')}, torch {fingerprint.get('torch')}{env}")


def mixed_kernels_note(results: Sequence[RouteResult]) -> str | None:
    """A one-line note when the records that drove (game time > 0) do not all name this
    machine's kernels, as a resume on another machine leaves them; None when they do."""
    here = kernel_key(kernel_fingerprint())
    driven = [r.extras for r in results if r.duration_game_s > 0]
    other = sum(not isinstance(e.get("kernels"), dict) or kernel_key(e["kernels"]) != here
                for e in driven)
    if other == 0:
        return None
    unnamed = sum("kernels" not in e for e in driven)
    return (f"{other} of {len(driven)} driven records are not known to come from this "
            f"machine's CPU kernels ({other - unnamed} name others, {unnamed} name none); a "
            "sensor agent's records differ across kernels, so this run may mix machines "
            "(docs/results.md, 'Determinism')")
