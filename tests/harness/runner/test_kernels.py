"""The kernel fingerprint a record carries, and the portable kernel mode: what it pins, what it
refuses, and that its model outputs do not move when another CPU is emulated."""

from __future__ import annotations

import functools
import json
import os
import platform
import subprocess
import sys
import textwrap
from importlib import metadata
from pathlib import Path

import numpy as np
import pytest
import torch

from harness.runner import kernels
from harness.runner.kernels import (
    KERNEL_ENV,
    PORTABLE_ENV,
    SIMD_FLAGS,
    KernelMode,
    KernelModeError,
    describe,
    kernel_fingerprint,
    kernel_key,
    mixed_kernels_note,
    portable_problem,
    select_kernels,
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


ROOT = Path(__file__).resolve().parents[3]
NO_PORTABLE = portable_problem()

EMULATED_AVX2_CPU = {
    "ONEDNN_MAX_CPU_ISA": "AVX2",
    "MKL_ENABLE_INSTRUCTIONS": "AVX2",
    "GLIBC_TUNABLES": "glibc.cpu.hwcaps=-AVX512F,-AVX512BW,-AVX512VL,-AVX512DQ,-AVX512CD",
    "NPY_DISABLE_CPU_FEATURES": "X86_V4,AVX512_ICL,AVX512_SPR",
    "OPENCV_CPU_DISABLE": "AVX512F",
}
"""What an x86-64 CPU with AVX2 and no AVX-512 would change in the libraries' own choices
(ATen's is pinned by the portable mode, or left to the machine by the native one)."""


def _fresh(code: str, env: dict[str, str] | None = None) -> str:
    """stdout of ``code`` run in a fresh interpreter at the repository root."""
    full = {k: v for k, v in os.environ.items() if k not in PORTABLE_ENV}
    out = subprocess.run([sys.executable, "-c", textwrap.dedent(code)], cwd=ROOT,
                         env={**full, **(env or {}), "PYTHONPATH": str(ROOT)},
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    return out.stdout.strip().splitlines()[-1]


MODEL_DIGEST = """
    import hashlib, sys
    from harness.runner.kernels import KernelMode, enter_kernels, select_kernels
    mode = KernelMode(sys.argv[1] if len(sys.argv) > 1 else "{mode}")
    select_kernels(mode)
    enter_kernels(mode)
    import torch
    from agents.interactionnet.checkpoint import load_model
    from agents.interactionnet.synthetic import synthetic_batch
    torch.set_num_threads(1)
    model, _ = load_model("agents/interactionnet/checkpoints/cpu.pt")
    torch.manual_seed(0)
    batch, _ = synthetic_batch(model.config, batch_size=1, num_points=4000)
    with torch.inference_mode():
        o, _ = model.eval()(batch, run_bev_seg=False)
    h = hashlib.sha256()
    for t in (o.image_seg_logits, o.jpp.ego_plan, o.jpp.others_future):
        h.update(t.numpy().tobytes())
    print(h.hexdigest())
"""


def test_portable_problem_names_what_the_machine_lacks(monkeypatch):
    monkeypatch.setattr(kernels, "cpu_info", lambda: ("Old CPU", ("sse4_2", "avx")))
    monkeypatch.setattr(kernels.platform, "machine", lambda: "x86_64")
    assert portable_problem() == ("portable kernels need a CPU with avx2 and fma; this one "
                                  "(Old CPU) lacks avx2, fma")
    monkeypatch.setattr(kernels.platform, "machine", lambda: "arm64")
    assert portable_problem() == ("portable kernels are defined for x86-64 CPUs, and this is "
                                  "arm64")
    with pytest.raises(KernelModeError, match="this is arm64; use --kernels native$"):
        select_kernels(KernelMode.PORTABLE)


def test_select_kernels_refuses_a_conflicting_variable_and_leaves_the_process_as_it_was(
        monkeypatch):
    monkeypatch.setattr(kernels, "portable_problem", lambda: None)
    monkeypatch.setenv("MKL_CBWR", "AUTO")
    monkeypatch.delenv("ATEN_CPU_CAPABILITY", raising=False)
    with pytest.raises(KernelModeError, match="MKL_CBWR=AUTO is set; unset it"):
        select_kernels(KernelMode.PORTABLE)
    assert "ATEN_CPU_CAPABILITY" not in os.environ and kernels._mode is KernelMode.NATIVE


def test_select_kernels_refuses_once_torch_runs_other_kernels(monkeypatch):
    monkeypatch.setattr(kernels, "portable_problem", lambda: None)
    for key in PORTABLE_ENV:
        monkeypatch.delenv(key, raising=False)
    torch.ones(3).sum()  # this process's torch has chosen its kernels
    if torch.backends.cpu.get_cpu_capability() == "AVX2":
        pytest.skip("this CPU's own kernels are the AVX2 ones")
    mkldnn = torch.backends.mkldnn.enabled
    with pytest.raises(KernelModeError, match="kernels in this process; choose --kernels "
                                              "portable before torch runs"):
        select_kernels(KernelMode.PORTABLE)
    assert not set(PORTABLE_ENV) & set(os.environ) and kernels._mode is KernelMode.NATIVE
    assert torch.backends.mkldnn.enabled == mkldnn


def test_native_after_portable_in_one_process_is_refused(monkeypatch):
    monkeypatch.setattr(kernels, "_mode", KernelMode.PORTABLE)
    with pytest.raises(KernelModeError, match="hold for its life"):
        select_kernels(KernelMode.NATIVE)


def test_portable_records_compare_without_the_cpu_native_ones_with_it(monkeypatch):
    fp = {"cpu": "EPYC", "machine": "x86_64", "simd": ["avx2", "fma", "avx512f"],
          "numpy": "2.4.6", "torch": "2.13.0", "opencv": "4.12",
          "env": {**PORTABLE_ENV, "OPENBLAS_CORETYPE": "Haswell"}, "mode": "portable"}
    other = {**fp, "cpu": "Xeon", "simd": ["avx2", "fma"], "env": dict(PORTABLE_ENV)}
    assert kernel_key(fp) == kernel_key(other)
    assert kernel_key(fp) != kernel_key({**other, "torch": "2.14.0"})
    native = {k: v for k, v in fp.items() if k != "mode"}
    assert kernel_key(native) != kernel_key({**native, "cpu": "Xeon"})
    assert describe(fp) == "portable kernels on x86_64, numpy 2.4.6, torch 2.13.0"
    monkeypatch.setattr(kernels, "_mode", KernelMode.PORTABLE)
    for key, value in PORTABLE_ENV.items():
        monkeypatch.setenv(key, value)
    elsewhere = {**kernel_fingerprint(), "cpu": "another CPU", "simd": []}
    assert mixed_kernels_note([_result(5.0, {"kernels": elsewhere})]) is None


@pytest.mark.skipif(NO_PORTABLE is not None, reason=str(NO_PORTABLE))
def test_a_portable_run_pins_torch_in_its_workers_and_its_records_say_so():
    got = json.loads(_fresh("""
        import json, os
        from harness.runner.episode import EpisodeConfig, EpisodeTask
        from harness.runner.kernels import KernelMode, kernel_fingerprint, select_kernels
        from harness.runner.pool import PoolConfig, run_tasks
        from metrics.records import RouteResult, RouteStatus
        from routes.spec import RouteSpec

        def work(task, config, report):
            import torch
            from harness.runner.kernels import _mkl_branch
            x = torch.randn(64, 64)
            (x @ x).sum()
            return RouteResult("0", 0, RouteStatus.COMPLETED, (), 1.0, 1.0, 1.0, 0.0,
                               "town01", "Clear", "Noon", extras={
                "capability": torch.backends.cpu.get_cpu_capability(),
                "mkldnn": torch.backends.mkldnn.enabled, "mkl": _mkl_branch(torch),
                "kernels": kernel_fingerprint()})

        select_kernels(KernelMode.PORTABLE)
        got = []
        task = EpisodeTask(0, 0, RouteSpec(route_id="0", town="town01",
                                           keypoints=((0.0, 0.0), (1.0, 0.0))))
        run_tasks([task], EpisodeConfig(agent="unused", kernels=KernelMode.PORTABLE),
                  PoolConfig(workers=1), lambda t, r: got.append(r), work_fn=work)
        print(json.dumps(got[0].extras))
    """))
    assert got["capability"] == "AVX2" and got["mkldnn"] is False
    assert got["mkl"] in (None, 0x10003)  # MKL's COMPATIBLE,STRICT, where torch has MKL
    assert got["kernels"]["mode"] == "portable"
    assert {k: got["kernels"]["env"][k] for k in PORTABLE_ENV} == PORTABLE_ENV


@pytest.mark.skipif(NO_PORTABLE is not None, reason=str(NO_PORTABLE))
def test_portable_model_outputs_do_not_move_when_an_avx2_cpu_is_emulated():
    code = MODEL_DIGEST.format(mode="portable")
    assert _fresh(code) == _fresh(code, EMULATED_AVX2_CPU)


@pytest.mark.skipif(simd_level(kernels.cpu_info()[1]) != "AVX512",
                    reason="the emulation changes the native kernels only on an AVX-512 CPU")
def test_native_model_outputs_move_when_an_avx2_cpu_is_emulated():
    """The control of the test above: the emulation is a real change of kernels."""
    code = MODEL_DIGEST.format(mode="native")
    assert _fresh(code) != _fresh(code, {**EMULATED_AVX2_CPU, "ATEN_CPU_CAPABILITY": "avx2"})


CLOSED_LOOP_DIGEST = """
    import hashlib, json
    from harness.runner.episode import EpisodeConfig, EpisodeTask, run_episode
    from harness.runner.kernels import KernelMode, enter_kernels, select_kernels
    from metrics.io.leaderboard_json import result_to_json
    from routes import load_suite
    select_kernels(KernelMode.PORTABLE)
    enter_kernels(KernelMode.PORTABLE)
    route = load_suite("smoke").routes[0]
    config = EpisodeConfig(agent="interactionnet", profile="lb1", max_game_s=7.0,
                           kernels=KernelMode.PORTABLE)
    r = run_episode(EpisodeTask(0, 0, route), config)
    assert r.extras["summary"]["n_predictions"] > 0, r.extras
    text = json.dumps(result_to_json(r.reproducible_part()), sort_keys=True)
    print(hashlib.sha256(text.encode()).hexdigest())
"""


@functools.cache
def _closed_loop_digest() -> str:
    return _fresh(CLOSED_LOOP_DIGEST)


@pytest.mark.skipif(NO_PORTABLE is not None, reason=str(NO_PORTABLE))
def test_portable_closed_loop_record_does_not_move_when_an_avx2_cpu_is_emulated():
    """The shipped sensor agent's first 7 s of smoke route 0 (world, sensors, model and
    controller, with traffic): the same record under the emulation."""
    assert _closed_loop_digest() == _fresh(CLOSED_LOOP_DIGEST, EMULATED_AVX2_CPU)


RECORDED = {"digest": "69917ceb3e3d03f3d99aa82ae87ec00615cfa347f92cb5c23d3af78f65fbd7a8",
            "numpy": "2.4.6", "torch": "2.13.0+cpu", "opencv-python-headless": "5.1.0.95",
            "glibc": "2.36", "on": "AMD EPYC (AVX-512), 2026-12-25"}
"""The digest above as it was on the machine named in ``on``, with these library versions.
On another CPU with the same versions it must be the same: that is the portable mode's
claim, and this test checks it wherever it runs (CI included). If the code changed what the
agent or the world does, the digest changes everywhere: put the new one here."""


@pytest.mark.skipif(NO_PORTABLE is not None, reason=str(NO_PORTABLE))
def test_portable_closed_loop_record_is_the_one_recorded_on_another_machine():
    here = {"numpy": metadata.version("numpy"), "torch": metadata.version("torch"),
            "opencv-python-headless": metadata.version("opencv-python-headless"),
            "glibc": platform.libc_ver()[1]}
    other = {k: (v, RECORDED[k]) for k, v in here.items() if v != RECORDED[k]}
    if other:
        pytest.skip(f"the recorded digest is of other versions (here, recorded): {other}")
    cpu, flags = kernels.cpu_info()
    assert _closed_loop_digest() == RECORDED["digest"], (
        f"portable kernels on {cpu} ({simd_level(flags)}) drove another record than on "
        f"{RECORDED['on']}, with the same library versions")
