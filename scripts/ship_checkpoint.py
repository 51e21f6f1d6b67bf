"""Ship a trained InteractionNet model as the default checkpoint, with its card beside it.

    .venv/bin/python scripts/ship_checkpoint.py runs/interactionnet/cpu-v2/model.pt \\
        --command "ib-collect ...; ib-train ..."

Copies the exported model (no optimiser state) to ``agents/interactionnet/checkpoints/
cpu.pt`` and writes ``cpu.json`` next to it: the training config, the training settings,
the data manifest summary (routes, frames, code version), the per-epoch losses, the
commands that made it, the file size and its SHA-256. Refuses a file over 30 MB (the
project's limit for committed checkpoints) or one that does not load.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from agents.interactionnet import checkpoint as ckpt  # noqa: E402

DEST = ROOT / "agents" / "interactionnet" / "checkpoints" / "cpu.pt"
MAX_BYTES = 30 * 1024 * 1024


def card(data: dict, path: Path, commands: list[str]) -> dict:
    """The JSON card of checkpoint ``data`` stored at ``path``."""
    raw = path.read_bytes()
    return {
        "file": path.name, "bytes": len(raw), "sha256": hashlib.sha256(raw).hexdigest(),
        "stages_done": data.get("stages_done"), "step": data.get("step"),
        "config": data["config"], "train": data.get("train"),
        "manifest": data.get("manifest"), "history": data.get("history"),
        "commands": commands,
    }


def main(argv: list[str] | None = None) -> int:
    """Copy, describe, verify."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("model", type=Path, help="an ib-train model.pt")
    p.add_argument("--command", action="append", default=[], help="a command that made it")
    p.add_argument("--dest", type=Path, default=DEST)
    args = p.parse_args(argv)
    try:
        data = ckpt.load(args.model)
        ckpt.load_model(args.model)
    except ckpt.CheckpointError as e:
        print(f"ship_checkpoint: {e}", file=sys.stderr)
        return 2
    ckpt.save(args.dest, ckpt.export({k: v for k, v in data.items()
                                      if k not in ("format", "version")}))
    size = args.dest.stat().st_size
    if size > MAX_BYTES:
        args.dest.unlink()
        print(f"ship_checkpoint: {args.model} exports to {size} bytes, over the 30 MB limit",
              file=sys.stderr)
        return 2
    info = card(ckpt.load(args.dest), args.dest, args.command)
    args.dest.with_suffix(".json").write_text(json.dumps(info, indent=1) + "\n")
    shown = args.dest.resolve()
    shown = shown.relative_to(ROOT) if shown.is_relative_to(ROOT) else shown
    print(f"{shown}: {size / 1e6:.2f} MB, sha256 {info['sha256'][:12]}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
