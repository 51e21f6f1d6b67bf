"""``ib-collect``: record training data by driving an agent (the expert) over a suite.

    ib-collect --suite training --agent expert --out data/training
    ib-collect --suite training --out data/training --workers 2
    ib-collect --suite smoke --out data/smoke --route-ids 0 --max-frames 40
    ib-collect --suite training --out data/recovery --recovery   # perturbed expert
    ib-collect --suite training --out data/augmented --augment   # shifted twins

One sample per frame at ``--frames-per-second`` (4 Hz, LAV), with ``--horizon`` future
steps (20 = 5 s). Re-running the same command on the same ``--out`` resumes: routes
already complete in its manifest are skipped, failed or interrupted ones are collected
again. Exit codes: 0 every route collected; 1 some routes failed (the rest is kept; run
again to retry them); 2 bad input, one line, before any work; 130 interrupted.
"""

from __future__ import annotations

import argparse
import dataclasses
import functools
import json
import shutil
import signal
import sys
import tempfile
import time
from pathlib import Path
from typing import NoReturn

from agents.registry import AgentNotFoundError, agent_label, canonical_spec, resolve_agent
from harness.collect.augment import AUGMENT
from harness.collect.collector import (
    CollectSettings,
    collect_episode,
    recorded_sensors,
    ticks_per_frame,
)
from harness.collect.manifest import (
    check_resumable,
    complete_routes,
    new_manifest,
    record_route,
)
from harness.collect.perturb import RECOVERY
from harness.collect.storage import (
    StorageError,
    read_manifest,
    rebuild_index,
    write_json_atomic,
)
from harness.runner.episode import EpisodeConfig, EpisodeTask
from harness.runner.pool import Backend, PoolConfig, run_tasks
from harness.runner.progress import ProgressBar
from harness.world.config import WORLD_VERSIONS
from routes import list_suites, load_suite
from routes.load import SuiteError, load_suite_file

PROG = "ib-collect"


class InputError(Exception):
    """Bad command-line input: one line, exit code 2."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:
        raise InputError(f"{message} (see {PROG} --help)")


def _positive(kind):
    def parse(text: str):
        value = kind(text)
        if not value > 0:
            raise argparse.ArgumentTypeError(f"must be > 0, got {text}")
        return value
    return parse


def build_parser() -> argparse.ArgumentParser:
    """The ``ib-collect`` argument parser."""
    p = _Parser(prog=PROG, description="Record driving data (sensors, BEV, boxes, futures).")
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--suite", help="a shipped suite: " + ", ".join(list_suites()))
    src.add_argument("--routes", metavar="FILE", help="a suite file of your own (JSON)")
    p.add_argument("--agent", default="expert", help="the driving agent (default: expert)")
    p.add_argument("--agent-config", metavar="F", help="passed to the agent's setup()")
    p.add_argument("--out", required=True, metavar="DIR", help="the collection directory")
    p.add_argument("--workers", type=_positive(int), default=1, metavar="N")
    p.add_argument("--backend", choices=[b.value for b in Backend], default="process")
    p.add_argument("--ray-address", metavar="ADDR", help="an existing Ray cluster")
    p.add_argument("--frames-per-second", type=_positive(float), default=4.0, metavar="HZ")
    p.add_argument("--horizon", type=_positive(int), default=20, metavar="T",
                   help="future steps per sample at the recording rate (default 20 = 5 s)")
    p.add_argument("--route-ids", nargs="+", metavar="ID", help="only these routes")
    p.add_argument("--max-frames", type=_positive(int), metavar="N",
                   help="stop each route after N frame times")
    p.add_argument("--frames-per-shard", type=_positive(int), default=64, metavar="N")
    p.add_argument("--jpeg-quality", type=int, default=90, choices=range(1, 101),
                   metavar="Q", help="1..100 (default 90)")
    p.add_argument("--seed", type=int, default=0, metavar="S", help="added to route seeds")
    p.add_argument("--world", choices=list(WORLD_VERSIONS), default="v1",
                   help="the world's behaviour version, as in ib-eval (default v1)")
    p.add_argument("--recovery", action="store_true",
                   help="perturb the agent's steering now and then and keep only the frames "
                        "whose horizon is unperturbed (recovery data; harness/collect/perturb.py)")
    p.add_argument("--recovery-every", type=_positive(float), metavar="S",
                   help=f"mean gap between perturbations, s (default {RECOVERY.every_s:g}; "
                        "needs --recovery)")
    p.add_argument("--augment", action="store_true",
                   help="give some frames a twin rendered with the ego shifted sideways and "
                        "turned, whose future rejoins the expert's path (harness/collect/"
                        "augment.py)")
    p.add_argument("--hold-turns", action="store_true",
                   help="label frames with the navigator's hold_turns rule: a junction's "
                        "command also on the segment into it and inside it "
                        "(agents/interactionnet/navigation.py); a model trained on it must "
                        "drive with the same rule")
    p.add_argument("--telephoto", action="store_true",
                   help="also record LAV's telephoto camera (tel_rgb: 480x288 px, FOV 40), the "
                        "traffic-light classifier's input (agents/interactionnet/light.py)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    return p


def _writable(out: Path) -> None:
    if out.exists() and not out.is_dir():
        raise InputError(f"--out {out} is a file, not a directory")
    missing = [p for p in (out, *out.parents) if not p.exists()]
    try:
        out.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=out, prefix=".ib-probe-"):
            pass
    except OSError as e:
        for p in missing:
            try:
                p.rmdir()
            except OSError:
                pass
        raise InputError(f"--out {out} is not writable ({e.strerror or e})") from None


def _as_json(config) -> dict:
    """A config dataclass as the manifest stores it (tuples as lists)."""
    return json.loads(json.dumps(dataclasses.asdict(config)))


def _prepare(argv: list[str] | None):
    args = build_parser().parse_args(argv)
    try:
        suite = load_suite(args.suite) if args.suite else load_suite_file(args.routes)
        if args.route_ids:
            suite = suite.subset([i for w in args.route_ids for i in w.split(",") if i])
        agent = canonical_spec(args.agent)
        resolve_agent(agent)
    except (SuiteError, AgentNotFoundError) as e:
        raise InputError(str(e)) from None
    world = WORLD_VERSIONS[args.world]
    try:
        ticks_per_frame(args.frames_per_second, world.dt)
    except ValueError as e:
        raise InputError(str(e)) from None
    if args.agent_config is not None and not Path(args.agent_config).exists():
        raise InputError(f"--agent-config {args.agent_config} does not exist")
    if args.ray_address and args.backend != Backend.RAY.value:
        raise InputError("--ray-address needs --backend ray")
    if args.recovery_every is not None and not args.recovery:
        raise InputError("--recovery-every needs --recovery")
    perturb = None
    if args.recovery:
        perturb = (RECOVERY if args.recovery_every is None
                   else dataclasses.replace(RECOVERY, every_s=args.recovery_every))
    augment = AUGMENT if args.augment else None
    out = Path(args.out)
    settings = CollectSettings(out_dir=str(out.resolve()), frames_per_second=args.frames_per_second,
                               horizon=args.horizon, frames_per_shard=args.frames_per_shard,
                               jpeg_quality=args.jpeg_quality, max_frames=args.max_frames,
                               perturb=perturb, augment=augment, hold_turns=args.hold_turns,
                               sensors=tuple(recorded_sensors(args.telephoto)))
    manifest = new_manifest(suite.name, agent_label(args.agent), args.frames_per_second,
                            args.horizon, 1.0 / world.dt, list(settings.sensors),
                            args.frames_per_shard, args.jpeg_quality,
                            None if perturb is None else _as_json(perturb),
                            None if augment is None else _as_json(augment),
                            {"hold_turns": True} if args.hold_turns else None,
                            world=None if args.world == "v1" else args.world)
    if (out / "manifest.json").exists():
        try:
            old = read_manifest(out)
            check_resumable(old, manifest, out)
        except StorageError as e:
            raise InputError(str(e)) from None
        old["code_version"] = manifest["code_version"]
        manifest = old
    _writable(out)
    episode = EpisodeConfig(agent=agent, agent_config=args.agent_config, seed_offset=args.seed,
                            world=world)
    pool = PoolConfig(workers=args.workers, backend=Backend(args.backend),
                      ray_address=args.ray_address)
    return args, suite, settings, manifest, episode, pool


def _run(args, suite, settings, manifest, episode, pool) -> int:
    out = Path(settings.out_dir)
    routes_dir = out / "routes"
    for stale in routes_dir.glob(".*.partial") if routes_dir.exists() else ():
        shutil.rmtree(stale, ignore_errors=True)
    done = set(complete_routes(manifest))
    tasks = [EpisodeTask(i, 0, r) for i, r in enumerate(suite.routes) if r.route_id not in done]
    kept = len(suite.routes) - len(tasks)
    if kept and not args.quiet:
        print(f"{PROG}: resuming {out}: {kept} route(s) already complete", file=sys.stderr)
    write_json_atomic(out / "manifest.json", manifest)
    bar = ProgressBar(tasks, kept, len(suite.routes), enabled=not args.quiet)
    failed: list[str] = []
    t0 = time.perf_counter()

    def on_result(task: EpisodeTask, result) -> None:
        seed = task.route.seed + episode.seed_offset + task.repetition
        entry = record_route(manifest, result, seed)
        if entry["status"] != "complete":
            failed.append(f"{task.route.route_id} ({entry['failure']})")
        write_json_atomic(out / "manifest.json", manifest)
        rebuild_index(out, complete_routes(manifest))
        bar.finished(task, result)

    previous = signal.signal(signal.SIGTERM, _interrupt)
    try:
        run_tasks(tasks, episode, pool, on_result, on_progress=bar.update,
                  work_fn=functools.partial(collect_episode, settings))
    except KeyboardInterrupt:
        bar.close()
        print(f"{PROG}: interrupted; {manifest['counts']['routes']} route(s) kept. Run the "
              "same command again to continue.", file=sys.stderr)
        return 130
    finally:
        signal.signal(signal.SIGTERM, previous)
    bar.close()
    wall = time.perf_counter() - t0
    c = manifest["counts"]
    new_frames = sum(manifest["routes"][t.route.route_id].get("frames", 0) for t in tasks)
    rate = f", {wall / new_frames * 1000:.0f} s per 1000 frames" if new_frames else ""
    size = f", {c['bytes'] / c['frames'] * 1000 / 2**20:.0f} MiB per 1000" if c["frames"] else ""
    done = len(set(complete_routes(manifest)) & {r.route_id for r in suite.routes})
    print(f"{PROG}: {suite.name} -> {out}: {done}/{len(suite.routes)} routes of this run "
          f"complete; the collection holds {c['routes']} routes, {c['frames']} frames, "
          f"{c['bytes'] / 2**20:.1f} MiB{size}; this run {new_frames} frames in {wall:.1f} s"
          f"{rate}")
    if failed:
        print(f"{PROG}: {len(failed)} route(s) failed: {'; '.join(failed)[:500]} (logs in "
              f"{out / 'logs'}); run again to retry them", file=sys.stderr)
        return 1
    return 0


def _interrupt(signum, frame) -> None:
    raise KeyboardInterrupt


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``ib-collect``; returns (and exits with) the exit code."""
    try:
        code = _run(*_prepare(argv))
    except InputError as e:
        print(f"{PROG}: error: {e}", file=sys.stderr)
        code = 2
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted before the collection started", file=sys.stderr)
        code = 130
    sys.exit(code)
