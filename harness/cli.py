"""``ib-eval``: evaluate an agent on a route suite, CARLA-leaderboard style.

    ib-eval --suite smoke --agent expert
    ib-eval --suite longest6-like --agent interactionnet --workers 2 --repetitions 3
    ib-eval --routes my_routes.json --agent path/to/my_agent.py:MyAgent --junit junit.xml
    ib-eval --suite smoke --agent expert --record          # + <out>/videos/<id>_rep<k>.mp4

Exit codes: 0 the suite ran (route failures are records, not process failures); 1
``--fail-under`` was not met (after every file was written); 2 bad input, reported in one
line before any work starts; 130 interrupted (finished records are kept; ``--resume``).
"""

from __future__ import annotations

import argparse
import datetime as dt
import signal
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import NoReturn

from agents.registry import AgentNotFoundError, agent_label, canonical_spec, resolve_agent
from harness.runner.episode import EpisodeConfig
from harness.runner.junit import FailOnError, parse_fail_on, write_junit
from harness.runner.kernels import KernelMode, KernelModeError, mixed_kernels_note, select_kernels
from harness.runner.pool import Backend, PoolConfig
from harness.runner.progress import ProgressBar, summary_table
from harness.runner.suite_runner import (
    RERUN_STATUSES,
    ResumeError,
    RunOutcome,
    RunSpec,
    run_suite,
)
from harness.world.config import WORLD_VERSIONS
from metrics.aggregate import global_scores
from metrics.profiles import PROFILE_NAMES, UnknownProfileError, get_profile
from metrics.records import EventKind, RouteStatus
from metrics.scoring import score_result
from routes import list_suites, load_suite
from routes.load import Suite, SuiteError, load_suite_file

PROG = "ib-eval"


class InputError(Exception):
    """Bad command-line input: reported as one line, exit code 2."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:
        raise InputError(f"{message} (see {PROG} --help)")


def _positive_int(text: str) -> int:
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {value}")
    return value


def _nonnegative_int(text: str) -> int:
    value = int(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {value}")
    return value


def _positive_float(text: str) -> float:
    value = float(text)
    if not value > 0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {text}")
    return value


def _ds(text: str) -> float:
    value = float(text)
    if not 0.0 <= value <= 100.0:
        raise argparse.ArgumentTypeError(f"must be in [0, 100], got {text}")
    return value


def build_parser() -> argparse.ArgumentParser:
    """The ``ib-eval`` argument parser."""
    p = _Parser(prog=PROG, description="Evaluate a driving agent on a route suite.")
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--suite", help="a shipped suite: " + ", ".join(list_suites()))
    src.add_argument("--routes", metavar="FILE", help="a suite file of your own (JSON)")
    p.add_argument("--agent", required=True,
                   help="expert, rule-based, interactionnet, path/to/file.py:Class or "
                        "package.module:Class")
    p.add_argument("--agent-config", metavar="F", help="passed to the agent's setup()")
    p.add_argument("--repetitions", type=_positive_int, default=1, metavar="N")
    p.add_argument("--workers", type=_positive_int, default=1, metavar="N",
                   help="parallel worker processes (or local Ray CPUs)")
    p.add_argument("--backend", choices=[b.value for b in Backend], default="process")
    p.add_argument("--ray-address", metavar="ADDR", help="an existing Ray cluster")
    p.add_argument("--out", metavar="DIR",
                   help="run directory (default results/<suite>/<agent>/<timestamp>/)")
    p.add_argument("--resume", action="store_true",
                   help="continue the run in --out DIR from its results.json (with the same "
                        "options; --repetitions may grow and --route-ids may add routes: "
                        "only the new records are driven)")
    p.add_argument("--rerun-crashed", action="store_true",
                   help="with --resume: drive again the records that ended 'Failed - "
                        "Simulation crashed' (the harness's failures, not the agent's)")
    p.add_argument("--seed", type=_nonnegative_int, default=0, metavar="S",
                   help="added to every route seed (repetition k: route seed + S + k)")
    p.add_argument("--route-ids", nargs="+", metavar="ID",
                   help="only these routes (space- or comma-separated)")
    p.add_argument("--profile", metavar="P",
                   help="scoring profile (default: the suite's): " + ", ".join(PROFILE_NAMES))
    p.add_argument("--step-timeout", type=_positive_float, default=10.0, metavar="S",
                   help="wall-time limit of one run_step, s (default 10)")
    p.add_argument("--kernels", choices=[m.value for m in KernelMode], default="native",
                   help="torch's kernels: native (this CPU's fastest; records repeat on this "
                        "machine) or portable (meant to be the same on any x86-64 CPU with "
                        "AVX2; slower; docs/results.md, 'Determinism')")
    p.add_argument("--world", choices=list(WORLD_VERSIONS), default="v1",
                   help="the world's behaviour version: v1 (default) drove every committed "
                        "row; v2 fixes two junction deadlocks of the background cars, v3 also "
                        "lets them see an ego standing across their lane, v4 also removes a "
                        "car stuck for 90 s, as CARLA's Traffic Manager does; none is ready to "
                        "score with yet (docs/results.md, 'World versions')")
    p.add_argument("--fail-under", type=_ds, metavar="DS",
                   help="exit 1 when the mean DS is below DS")
    p.add_argument("--junit", metavar="FILE", help="write JUnit XML, one case per record")
    p.add_argument("--fail-on", metavar="KINDS",
                   help="JUnit: also fail records with these infractions "
                        "(comma-separated keys, or all)")
    p.add_argument("--record", action="store_true",
                   help="write one video per route record to <out>/videos/")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    return p


@dataclass(frozen=True)
class _Plan:
    spec: RunSpec
    junit: Path | None
    fail_on: frozenset[EventKind]
    fail_under: float | None
    quiet: bool


def _load_routes(args: argparse.Namespace) -> Suite:
    suite = load_suite(args.suite) if args.suite else load_suite_file(args.routes)
    if args.route_ids:
        ids = [i for word in args.route_ids for i in word.split(",") if i]
        suite = suite.subset(ids)
    return suite


def _writable_dir(path: Path, what: str) -> None:
    """Create ``path`` if needed and prove it writable; undo what was created on failure."""
    missing = [p for p in (path, *path.parents) if not p.exists()]
    try:
        path.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=path, prefix=".ib-probe-"):
            pass
    except OSError as e:
        for p in missing:  # innermost first
            try:
                p.rmdir()
            except OSError:
                pass
        raise InputError(f"{what} {path} is not writable ({e.strerror or e}); "
                         "pass a writable --out / --junit location") from None


def _out_dir(args: argparse.Namespace, suite: Suite, label: str) -> Path:
    if args.out is None:
        if args.resume:
            raise InputError("--resume needs --out DIR, the run directory to continue")
        stamp = dt.datetime.now().strftime("%Y%m%d-%H%M%S")
        return Path("results") / suite.name / label / stamp
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise InputError(f"--out {out} is a file, not a directory")
    if not args.resume and (out / "results.json").exists():
        raise InputError(f"--out {out} already holds a run (results.json); pass --resume to "
                         "continue it or choose another --out")
    return out


def _validate_agent_setup(agent: str, agent_config: str | None) -> None:
    """The agent's own up-front check (``AutonomousAgent.validate_setup``), as bad input."""
    check = getattr(resolve_agent(agent), "validate_setup", None)
    if check is None:
        return
    try:
        check(agent_config)
    except ValueError as e:
        raise InputError(f"agent {agent} cannot be set up: {e}") from None


def _plan(argv: list[str] | None) -> _Plan:
    args = build_parser().parse_args(argv)
    try:
        select_kernels(KernelMode(args.kernels))  # before anything runs torch
        suite = _load_routes(args)
        profile = get_profile(args.profile or suite.default_profile).name
        agent = canonical_spec(args.agent)
        resolve_agent(agent)
        fail_on = parse_fail_on(args.fail_on)
    except (KernelModeError, SuiteError, UnknownProfileError, AgentNotFoundError,
            FailOnError) as e:
        raise InputError(str(e)) from None
    if args.agent_config is not None and not Path(args.agent_config).exists():
        raise InputError(f"--agent-config {args.agent_config} does not exist")
    if args.rerun_crashed and not args.resume:
        raise InputError("--rerun-crashed needs --resume --out DIR, the run to mend")
    if args.ray_address and args.backend != Backend.RAY.value:
        raise InputError("--ray-address needs --backend ray")
    _validate_agent_setup(agent, args.agent_config)
    label = agent_label(args.agent)
    out = _out_dir(args, suite, label)
    junit = Path(args.junit) if args.junit else None
    if junit is not None:
        _writable_dir(junit.resolve().parent, "--junit folder")
    _writable_dir(out, "--out")
    episode = EpisodeConfig(agent=agent, agent_config=args.agent_config,
                            step_timeout_s=args.step_timeout, profile=profile,
                            seed_offset=args.seed, log_dir=str(out / "logs"),
                            video_dir=str(out / "videos") if args.record else None,
                            kernels=KernelMode(args.kernels), world=WORLD_VERSIONS[args.world])
    pool = PoolConfig(workers=args.workers, backend=Backend(args.backend),
                      ray_address=args.ray_address)
    spec = RunSpec(suite=suite, agent_name=label, out_dir=out, profile=profile,
                   repetitions=args.repetitions, resume=args.resume, episode=episode,
                   pool=pool, rerun_crashed=args.rerun_crashed)
    return _Plan(spec, junit, fail_on, args.fail_under, args.quiet)


def _raise_interrupt(signum, frame) -> None:
    raise KeyboardInterrupt


def _run(plan: _Plan) -> int:
    spec = plan.spec
    bar: list[ProgressBar] = []

    def on_start(todo, kept):
        bar.append(ProgressBar(todo, kept, spec.total, enabled=not plan.quiet))

    previous = signal.signal(signal.SIGTERM, _raise_interrupt)
    try:
        outcome = run_suite(spec, on_start=on_start,
                            on_progress=lambda p: bar[0].update(p),
                            on_result=lambda t, r: bar[0].finished(t, r))
    finally:
        signal.signal(signal.SIGTERM, previous)
        if bar:
            bar[0].close()
    if plan.junit is not None:
        write_junit(plan.junit, outcome.results, spec.suite.name, spec.profile, plan.fail_on)
    print(f"{PROG}: {spec.suite.name} x{spec.repetitions}, agent {spec.agent_name}, "
          f"profile {spec.profile} -> {spec.out_dir}")
    print(summary_table(outcome.results, spec.profile, spec.total, len(spec.suite.routes)))
    if outcome.kept and (note := mixed_kernels_note(outcome.results)):
        print(f"{PROG}: note: {note}", file=sys.stderr)
    _crash_notes(outcome, spec)
    if outcome.interrupted:
        print(f"{PROG}: interrupted; {len(outcome.results)}/{spec.total} records kept. "
              f"Continue with: --resume --out {spec.out_dir}", file=sys.stderr)
        return 130
    if plan.fail_under is not None:
        ds = global_scores([score_result(r, spec.profile) for r in outcome.results],
                           spec.total, keys=()).ds_mean
        if ds < plan.fail_under:
            print(f"{PROG}: mean DS {ds:.3f} is below --fail-under {plan.fail_under:g}",
                  file=sys.stderr)
            return 1
    return 0


def _crash_notes(outcome: RunOutcome, spec: RunSpec) -> None:
    """Say which records were driven again, and how to mend those that crashed."""
    out = spec.out_dir
    if outcome.rerun:
        print(f"{PROG}: drove again {len(outcome.rerun)} crashed record(s): "
              + ", ".join(outcome.rerun), file=sys.stderr)
    elif spec.rerun_crashed:
        print(f"{PROG}: --rerun-crashed: no kept record had crashed", file=sys.stderr)
    crashed = [r.record_name for r in outcome.results if r.status in RERUN_STATUSES]
    if crashed:
        print(f"{PROG}: note: {len(crashed)} record(s) ended '"
              f"{RouteStatus.SIMULATION_CRASHED.value}', a harness failure (each one's reason is "
              f"its 'failure' in {out / 'results.json'}): {', '.join(crashed)}. To drive "
              f"them again: --resume --rerun-crashed --out {out}", file=sys.stderr)


def eval_main(argv: list[str] | None = None) -> int:
    """Entry point of ``ib-eval``; returns (and exits with) the exit code."""
    try:
        plan = _plan(argv)
        code = _run(plan)
    except (InputError, ResumeError) as e:
        print(f"{PROG}: error: {e}", file=sys.stderr)
        code = 2
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted before the run started", file=sys.stderr)
        code = 130
    sys.exit(code)
