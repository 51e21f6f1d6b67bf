"""Make the paper's Figs. 4 and 5 from a recorded route, driven by the InteractionNet agent.

The agent (:class:`agents.interactionnet.agent.InteractionNetAgent`) drives one route of a
suite through the same World + SensorRig + RouteCriteria loop as ``ib-eval`` (seed
``route.seed``, repetition 0). At the chosen model tick the script keeps what the agent saw
and what the model produced, and writes into ``--out``:

* ``fig4_attention.png`` (paper Fig. 4): left, the predicted BEV segmentation (road / lane
  line / unavailable, the model's sigmoid > 0.5) resampled over the ego crop, with the ego
  (green), the detected vehicles (yellow outlines) and red dashed boxes on the three
  tokens with the highest score; right, the first local-transformer layer's attention over
  the 6 x 6 tokens of the ego crop, **averaged over heads and summed over all queries**
  (:func:`agents.interactionnet.local_transformer.token_attention_map`; every query's
  weights sum to 1, so the 36 scores sum to 36 and a uniform map is 1 everywhere),
  bilinearly upsampled over the crop, with each token's score printed.
* ``fig5_views.png`` (paper Fig. 5): the recorder's frame
  (:func:`harness.runner.recorder.compose_frame`): the left, front and right cameras over
  the BEV with the ego, the other vehicles, the planned trajectory and the predicted ones.

Which tick: ``--at-seconds S`` takes the first model tick at or after S s of simulation
time; without it, the first model tick after ``--min-seconds`` at which a moving true
vehicle (>= 1 m/s) lies in the ego crop and the model predicts at least one vehicle.

    .venv/bin/python scripts/interactionnet_figures.py [--checkpoint PT] [--at-seconds S]

(default checkpoint: the shipped ``agents/interactionnet/checkpoints/cpu.pt``).

Errors (bad arguments, checkpoint, suite, route, no suitable tick) are one line on stderr
and exit code 2; no PNG is written unless both figures were made.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NoReturn

import cv2
import numpy as np
import torch

from agents.interactionnet.agent import InteractionNetAgent
from agents.interactionnet.checkpoint import CheckpointError
from agents.interactionnet.config import InteractionNetConfig
from agents.interactionnet.fig4 import crop_extent, fig4_image
from agents.interactionnet.local_transformer import token_attention_map
from agents.interactionnet.records import InteractionNetInput, InteractionNetOutput
from harness.collect.sample import world_to_ego_xy
from harness.criteria import RouteCriteria
from harness.runner.plan import gps_plan, world_plan
from harness.runner.recorder import FIG5_LAYOUT, FrameLayout, camera_images, compose_frame
from harness.sensors.gnss import world_to_gnss
from harness.sensors.rig import SensorRig
from harness.world.scenarios import install_scenarios
from harness.world.state import ActorClass, WorldState
from harness.world.world import World
from metrics.io.atomic import atomic_write_bytes
from metrics.records import Event
from routes import load_suite
from routes.load import SuiteError

PROG = "interactionnet_figures"
REPO = Path(__file__).resolve().parents[1]
DEFAULT_OUT = REPO / "docs" / "img" / "interactionnet"
FIG4_NAME, FIG5_NAME = "fig4_attention.png", "fig5_views.png"
MOVING_MPS = 1.0
"""Automatic tick: a true vehicle at least this fast (m/s) must be in the ego crop."""
_VEHICLES = (int(ActorClass.VEHICLE), int(ActorClass.PARKED), int(ActorClass.BICYCLE))


class FigureError(ValueError):
    """The figures cannot be made (one-line message: what, where, what to do)."""


@dataclass(frozen=True)
class FigureOptions:
    """What to drive and where to write.

    Attributes:
        checkpoint: the agent's ``.pt`` checkpoint (or its JSON agent config).
        suite: a shipped suite name. route_id: the route's id in that suite.
        at_seconds: the figure tick, simulation s (first model tick at or after it);
            None picks the first tick with a moving vehicle in the ego crop (module doc).
        min_seconds: automatic choice: not before this time, s.
        max_seconds: give up after this much simulation time, s.
        out: output folder of the two PNGs.
        panel_px: side of each Fig. 4 panel, px (a multiple of the 6 tokens).
        layout: the Fig. 5 frame layout.
    """

    checkpoint: str
    suite: str = "smoke"
    route_id: str = "0"
    at_seconds: float | None = None
    min_seconds: float = 2.0
    max_seconds: float = 60.0
    out: Path = DEFAULT_OUT
    panel_px: int = 288
    layout: FrameLayout = FIG5_LAYOUT


@dataclass
class Capture:
    """The model tick the figures show (the state the agent sensed before acting).

    Attributes:
        state: the world the sensors rendered. input_data: the agent's sensor data.
        batch / output: the model's input and output on this tick (attention filled).
        plan: (T, 2) planned world positions, m. predictions: the agent's published
            predictions (key -> (times s, (T, 2) world m)).
        events: the route's events so far. route_completion: RC, %.
        town_map: the town's static map.
    """

    state: WorldState
    input_data: dict[str, Any]
    batch: InteractionNetInput
    output: InteractionNetOutput
    plan: np.ndarray
    predictions: dict[int, Any]
    events: list[Event] = field(default_factory=list)
    route_completion: float = 0.0
    town_map: Any = None


@dataclass
class FigureResult:
    """What :func:`make_figures` made: the tick, the (6, 6) attention map, the two BGR
    images, their paths, and :func:`checkpoint_summary` of the checkpoint."""

    capture: Capture
    config: InteractionNetConfig
    attention: np.ndarray
    fig4: np.ndarray
    fig5: np.ndarray
    paths: tuple[Path, Path]
    checkpoint_meta: dict[str, Any]


class ModelTap:
    """Stands in for ``agent.model``: runs it with the first-layer attention and the BEV
    map switched on (same weights, same outputs) and keeps the last input and output."""

    def __init__(self, model: torch.nn.Module) -> None:
        self.model, self.calls = model, 0
        self.last: tuple[InteractionNetInput, InteractionNetOutput] | None = None

    def __call__(self, batch: InteractionNetInput, *args: Any, **kwargs: Any):
        """Forward with ``return_attention=True, run_bev_seg=True``; keep (batch, output)."""
        kwargs.update(return_attention=True, run_bev_seg=True)
        out, losses = self.model(batch, *args, **kwargs)
        self.calls += 1
        self.last = (batch, out)
        return out, losses

    def __getattr__(self, name: str) -> Any:
        """Everything else (``config``, ``eval``, ...) is the wrapped model's."""
        return getattr(self.model, name)


def vehicles_in_crop(state: WorldState, config: InteractionNetConfig,
                     min_speed: float = 0.0) -> int:
    """How many true vehicles (cars, parked cars, bicycles) at ``min_speed`` m/s or faster
    have their centre in the ego crop."""
    a, e = state.actors, state.ego
    k = np.isin(a.cls, _VEHICLES) & (a.speed >= min_speed)
    fr = world_to_ego_xy(np.stack([a.x[k], a.y[k]], -1), np.array([e.x, e.y, e.yaw]))
    rear, front, half = crop_extent(config)
    return int(np.sum((fr[:, 0] >= rear) & (fr[:, 0] < front) & (np.abs(fr[:, 1]) < half)))


def _wanted(opts: FigureOptions, state: WorldState, out: InteractionNetOutput,
            config: InteractionNetConfig) -> bool:
    if opts.at_seconds is not None:
        return state.t >= opts.at_seconds - 1e-9
    return (state.t >= opts.min_seconds and int(out.jpp.others_valid.sum()) > 0
            and vehicles_in_crop(state, config, MOVING_MPS) > 0)


def drive(opts: FigureOptions) -> tuple[Capture, InteractionNetConfig, dict[str, Any]]:
    """Drive the route up to the figure tick, as ``ib-eval`` does (World, the agent's
    SensorRig, RouteCriteria; seed ``route.seed``); returns the tick, config, checkpoint.

    Raises:
        FigureError / CheckpointError / SuiteError: one-line reasons.
    """
    route = load_suite(opts.suite).subset([opts.route_id]).routes[0]
    agent = InteractionNetAgent()
    agent.setup(opts.checkpoint)
    config = agent.config
    if not config.use_local_transformer:
        raise FigureError(f"checkpoint {opts.checkpoint} has no local transformer (an "
                          "InteractionNet-I/III ablation): Fig. 4 needs the full model")
    agent.model = tap = ModelTap(agent.model)
    world = World()
    state = world.reset(route, route.seed)
    install_scenarios(world, route)
    criteria = RouteCriteria(route.profile, world.route, world.map, route)
    rig = SensorRig(agent.sensors(), world.map, route.weather, route.daytime, route.seed)
    plan = world_plan(world.route)
    to_gps = lambda x, y, z: dict(zip(("lat", "lon", "z"), world_to_gnss(x, y, z)))  # noqa: E731
    agent.set_global_plan(gps_plan(plan, to_gps), plan)
    events: list[Event] = []
    where = f"{opts.suite} route {opts.route_id}"
    try:
        while state.t <= opts.max_seconds + 1e-9:
            input_data = rig.render(state)
            calls = tap.calls
            control = agent.run_step(input_data, state.t)
            if tap.calls > calls and _wanted(opts, state, tap.last[1], config):
                cap = Capture(state, input_data, *tap.last, np.asarray(agent.plan),
                              dict(agent.predictions or {}), list(events),
                              float(criteria.route_completion), world.map)
                return cap, config, agent.checkpoint
            state = world.step(control)
            new, status = criteria.update(state)
            events.extend(new)
            if status is not None:
                raise FigureError(f"{where} ended ({status.value}) at t={state.t:.1f} s "
                                  "before the figure tick; pass an earlier --at-seconds")
    finally:
        agent.destroy()
    what = (f"no model tick at or after {opts.at_seconds:g} s" if opts.at_seconds is not None
            else "no model tick with a moving vehicle in the ego crop")
    raise FigureError(f"{where}: {what} within --max-seconds {opts.max_seconds:g}; pass "
                      "--at-seconds or a larger --max-seconds")


def attention_map(output: InteractionNetOutput, config: InteractionNetConfig) -> np.ndarray:
    """(6, 6) Fig. 4 scores of the ego crop: first-layer weights, mean over heads, summed
    over queries (row 0 = the crop's front edge, column 0 = its left edge). Sums to 36."""
    w = output.jpp.local_attention if output.jpp is not None else None
    if w is None:
        raise FigureError("the model returned no local attention (no local transformer)")
    return token_attention_map(w, config.local_tokens)[0].double().numpy()


def fig5_image(cap: Capture, layout: FrameLayout = FIG5_LAYOUT) -> np.ndarray:
    """Fig. 5: the recorder's frame of the captured tick (cameras over the BEV), BGR."""
    return compose_frame(cap.state, cap.town_map, cameras=camera_images(cap.input_data),
                         plan=cap.plan, predictions=cap.predictions, events=cap.events,
                         route_completion=cap.route_completion, layout=layout)


def checkpoint_summary(meta: dict[str, Any]) -> dict[str, Any]:
    """Where a checkpoint came from: stage, epoch, stages done, steps, data."""
    man = meta.get("manifest") or {}
    return {"stage": meta.get("stage"), "epoch": meta.get("epoch"),
            "stages_done": list(meta.get("stages_done") or []), "step": meta.get("step"),
            "data": man.get("data_dir"), "frames": (man.get("counts") or {}).get("frames"),
            "preset": (meta.get("config") or {}).get("name")}


def make_figures(opts: FigureOptions) -> FigureResult:
    """Drive, make both figures and write them (both or neither) into ``opts.out``."""
    cap, config, meta = drive(opts)
    scores = attention_map(cap.output, config)
    try:
        fig4 = fig4_image(cap.output, (cap.state.ego.length, cap.state.ego.width), cap.state.t,
                          config, scores, opts.panel_px)
    except ValueError as e:
        raise FigureError(str(e)) from None
    fig5 = fig5_image(cap, opts.layout)
    blobs = []
    for img in (fig4, fig5):
        ok, buf = cv2.imencode(".png", img, [cv2.IMWRITE_PNG_COMPRESSION, 9])
        if not ok:
            raise FigureError("OpenCV could not encode a PNG")
        blobs.append(buf.tobytes())
    out = Path(opts.out)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise FigureError(f"cannot create --out {out} ({e.strerror or e})") from None
    paths = (out / FIG4_NAME, out / FIG5_NAME)
    for path, blob in zip(paths, blobs):
        atomic_write_bytes(path, blob)
    return FigureResult(cap, config, scores, fig4, fig5, paths, checkpoint_summary(meta))


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> NoReturn:
        raise FigureError(f"{message} (see {PROG} --help)")


def _parser() -> argparse.ArgumentParser:
    p = _Parser(prog=PROG, description="Make the paper's Figs. 4 and 5 from a recorded route.")
    p.add_argument("--checkpoint", default=str(REPO / "agents/interactionnet/checkpoints/cpu.pt"),
                   help="InteractionNet checkpoint (.pt) or agent JSON config")
    p.add_argument("--suite", default="smoke", help="shipped suite (default smoke)")
    p.add_argument("--route-id", default="0", help="route id in the suite (default 0)")
    p.add_argument("--at-seconds", type=float, default=None,
                   help="figure tick, s (default: a moving vehicle in the ego crop)")
    p.add_argument("--min-seconds", type=float, default=2.0,
                   help="automatic tick: not before this time, s (default 2)")
    p.add_argument("--max-seconds", type=float, default=60.0,
                   help="give up after this much simulation time, s (default 60)")
    p.add_argument("--out", default=str(DEFAULT_OUT), help="output folder")
    p.add_argument("--threads", type=int, default=1, help="torch threads (default 1)")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Command line; returns the exit code (0, or 2 with one line on stderr)."""
    try:
        args = _parser().parse_args(argv)
        if args.threads < 1 or not args.max_seconds > 0:
            raise FigureError("--threads must be >= 1 and --max-seconds > 0")
        torch.set_num_threads(args.threads)
        opts = FigureOptions(checkpoint=args.checkpoint, suite=args.suite,
                             route_id=args.route_id, at_seconds=args.at_seconds,
                             min_seconds=args.min_seconds, max_seconds=args.max_seconds,
                             out=Path(args.out))
        res = make_figures(opts)
    except (FigureError, CheckpointError, SuiteError) as e:
        print(f"{PROG}: error: {e}", file=sys.stderr)
        return 2
    cap = res.capture
    print(f"{PROG}: t={cap.state.t:.2f} s, {int(cap.output.jpp.others_valid.sum())} predicted "
          f"vehicles, {vehicles_in_crop(cap.state, res.config)} true vehicles "
          f"({vehicles_in_crop(cap.state, res.config, MOVING_MPS)} moving) in the ego crop; "
          f"attention sum {res.attention.sum():.3f}, max {res.attention.max():.3f}")
    print(f"{PROG}: checkpoint {opts.checkpoint}: {res.checkpoint_meta}")
    for path in res.paths:
        print(f"{PROG}: wrote {path} ({path.stat().st_size // 1024} KB)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
