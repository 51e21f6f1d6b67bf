"""The kernel fingerprint a record carries: what it names, whatever the process loaded."""

from __future__ import annotations

import json
import os
import sys
from importlib import metadata

import numpy as np
import torch

from harness.runner.kernels import KERNEL_ENV, SIMD_FLAGS, kernel_fingerprint, simd_level


def test_fingerprint_names_the_libraries_the_cpu_and_the_kernel_variables_set(monkeypatch):
    for key in KERNEL_ENV:
        monkeypatch.delenv(key, raising=False)
    monkeypatch.setenv("ATEN_CPU_CAPABILITY", "avx2")
    fp = kernel_fingerprint()
    assert fp["numpy"] == np.__version__
    assert fp["torch"] == metadata.version("torch")
    assert isinstance(fp["cpu"], str) and fp["machine"]
    assert set(fp["simd"]) <= set(SIMD_FLAGS)
    assert fp["env"] == {"ATEN_CPU_CAPABILITY": "avx2"}
    assert json.loads(json.dumps(fp)) == fp  # JSON-safe, as results.json stores it


def test_fingerprint_does_not_depend_on_whether_torch_is_loaded(monkeypatch):
    loaded = kernel_fingerprint()
    monkeypatch.delitem(sys.modules, "torch")  # as in a privileged agent's worker
    assert kernel_fingerprint() == loaded


def test_simd_level_matches_atens_choice_on_this_cpu():
    assert simd_level(["avx", "avx2", "avx512f", "avx512bw", "avx512vl", "avx512dq"]) == "AVX512"
    assert simd_level(["avx", "avx2", "avx512f"]) == "AVX2"  # AVX512 needs all four
    assert simd_level(["sse4_2"]) == "SSE"
    aten = torch.backends.cpu.get_cpu_capability()  # ATen's own pick, without overrides
    if aten in ("AVX512", "AVX2") and "ATEN_CPU_CAPABILITY" not in os.environ:
        assert simd_level(kernel_fingerprint()["simd"]) == aten
