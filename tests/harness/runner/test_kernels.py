"""The kernel fingerprint a record carries: what it names, and torch only where loaded."""

from __future__ import annotations

import json
import sys

import numpy as np
import torch

from harness.runner.kernels import KERNEL_ENV, kernel_fingerprint


def test_fingerprint_names_numpy_the_cpu_and_the_kernel_variables_that_are_set(monkeypatch):
    for key in KERNEL_ENV:
        monkeypatch.delenv(key, raising=False)
    monkeypatch.setenv("ATEN_CPU_CAPABILITY", "avx2")
    fp = kernel_fingerprint()
    assert fp["numpy"] == np.__version__
    assert isinstance(fp["cpu"], str) and fp["machine"]
    assert fp["env"] == {"ATEN_CPU_CAPABILITY": "avx2"}
    assert json.loads(json.dumps(fp)) == fp  # JSON-safe, as results.json stores it


def test_torch_fields_only_where_torch_is_loaded(monkeypatch):
    fp = kernel_fingerprint()
    assert fp["torch"] == torch.__version__
    assert fp["torch_cpu"] == torch.backends.cpu.get_cpu_capability()
    assert fp["torch_threads"] == torch.get_num_threads()
    monkeypatch.delitem(sys.modules, "torch")  # as in a privileged agent's worker
    assert not {"torch", "torch_cpu", "torch_threads"} & set(kernel_fingerprint())
