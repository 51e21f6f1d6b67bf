"""Training routes that no shipped InteractionNet checkpoint has seen: a tuning set and a
confirmation set.

A controller option or a new checkpoint is probed here before anything is reported on
``town05-short-like``, ``town05-long-like`` or ``longest6-like``: a choice made by looking at the
suite it is then scored on is tuned to that suite. These are the first and the ninth route of
each ``training`` town (ids ``24 k`` and ``24 k + 8``; 218-405 m). None of them is among the
``train_routes`` or ``val_routes`` of the checkpoint cards in ``checkpoints/`` (the data of every
shipped checkpoint came from other ``training`` routes), and
``tests/agents/interactionnet/test_heldout.py`` fails if a card ever lists one.

    ib-eval --suite training --agent interactionnet --route-ids 0 8 24 32 48 56 72 80 96 104 \
        120 128 144 152 168 176 192 200 --workers 2 [--agent-config F]

The tuning set has been looked at many times (every option of ``docs/interactionnet-probes.md``
was probed on it), so an option that passes the two-standard-error bar there was partly chosen
by that same look. :data:`CONFIRMATION_TRAINING_ROUTES` are two more routes of each town, the
17th and the 21st (ids ``24 k + 16`` and ``24 k + 20``), on which nothing was probed before a
candidate passed the bar: the candidate and the shipped default each drive them once, and the
candidate is confirmed only if it passes the same bar there. (The expert drove 17 of them for
the data of ``cpu-v3``, a retrained checkpoint that was not kept; no card here lists them.)

Both sets are small for the spread of closed-loop differences between agents (16-20 DS a route;
``docs/interactionnet-probes.md``, "Both options together"). :func:`unseen_training_routes`
gives the larger pool: every ``training`` route that no card in ``checkpoints/`` lists and
neither set holds (135 routes, 15 per town, on this commit; like the confirmation set, some
were driven by the expert for the data of the not-kept ``cpu-v3``)::

    .venv/bin/python -m agents.interactionnet.heldout   # prints their ids for --route-ids
"""

from __future__ import annotations

import json
import sys
from collections.abc import Iterable
from pathlib import Path

CARDS_DIR = Path(__file__).resolve().parent / "checkpoints"

HELDOUT_TRAINING_ROUTES: tuple[str, ...] = (
    "0", "8", "24", "32", "48", "56", "72", "80", "96",
    "104", "120", "128", "144", "152", "168", "176", "192", "200",
)  # fmt: skip

CONFIRMATION_TRAINING_ROUTES: tuple[str, ...] = (
    "16", "20", "40", "44", "64", "68", "88", "92", "112",
    "116", "136", "140", "160", "164", "184", "188", "208", "212",
)  # fmt: skip


def card_routes(cards: Iterable[Path]) -> set[str]:
    """Every ``train_routes`` and ``val_routes`` id of the given checkpoint cards."""
    seen: set[str] = set()
    for card in cards:
        manifest = json.loads(Path(card).read_text())["manifest"]
        seen |= set(manifest["train_routes"]) | set(manifest["val_routes"])
    return seen


def unseen_training_routes(suite_ids: Iterable[str], cards: Iterable[Path]) -> tuple[str, ...]:
    """The ids of ``suite_ids`` (in their order) that no card lists and neither set holds."""
    taken = card_routes(cards) | set(HELDOUT_TRAINING_ROUTES) | set(CONFIRMATION_TRAINING_ROUTES)
    return tuple(i for i in suite_ids if i not in taken)


def main() -> int:
    """Print the unseen ``training`` routes: their count, then the ids on one line."""
    from routes import load_suite

    ids = unseen_training_routes([r.route_id for r in load_suite("training").routes],
                                 sorted(CARDS_DIR.glob("*.json")))
    print(f"{len(ids)} training routes that no checkpoint card lists, outside the tuning and "
          "confirmation sets:")
    print(" ".join(ids))
    return 0


if __name__ == "__main__":
    sys.exit(main())
