"""The kernel fingerprint a record carries: what it names, whatever the process loaded."""

from __future__ import annotations

import json
import os
import sys
from importlib import metadata

import numpy as np
import torch

from harness.runner.kernels import (
    KERNEL_ENV,
    SIMD_FLAGS,
    describe,
    kernel_fingerprint,
    mixed_kernels_note,
    simd_level,
)
from metrics.records import RouteResult, RouteStatus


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


def _result(game_s: float, extras: dict) -> RouteResult:
    return RouteResult("0", 0, RouteStatus.AGENT_TIMED_OUT, (), 10.0, 100.0, game_s, 1.0,
                       "town05", "Clear", "Noon", extras=extras)


def test_mixed_kernels_note_counts_driven_records_from_elsewhere():
    here = {"kernels": kernel_fingerprint()}
    elsewhere = {"kernels": {**kernel_fingerprint(), "cpu": "another CPU"}}
    assert mixed_kernels_note([_result(5.0, here), _result(0.0, {"failure": "x"})]) is None
    note = mixed_kernels_note([_result(5.0, here), _result(5.0, elsewhere), _result(5.0, {})])
    assert note.startswith("2 of 3 driven records are not known to come from this machine's")
    assert "(1 name others, 1 name none);" in note


def test_describe_names_cpu_level_versions_and_variables():
    fp = {"cpu": "EPYC", "simd": ["avx", "avx2"], "numpy": "2.4.6", "torch": "2.13.0",
          "env": {"MKL_CBWR": "AVX2"}}
    assert describe(fp) == "EPYC AVX2, numpy 2.4.6, torch 2.13.0, MKL_CBWR=AVX2"
