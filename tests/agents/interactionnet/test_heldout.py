"""The held-out tuning routes exist and no shipped checkpoint was trained or validated on them."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from agents.interactionnet.heldout import (
    CONFIRMATION_TRAINING_ROUTES,
    HELDOUT_TRAINING_ROUTES,
    card_routes,
    main,
    unseen_training_routes,
)
from routes.load import load_suite_file

ROOT = Path(__file__).resolve().parents[3]
CARDS = sorted((ROOT / "agents/interactionnet/checkpoints").glob("*.json"))


def test_the_routes_are_training_routes_two_per_town():
    suite = load_suite_file(ROOT / "routes/suites/training.json")
    by_id = {r.route_id: r for r in suite.routes}
    assert len(set(HELDOUT_TRAINING_ROUTES)) == len(HELDOUT_TRAINING_ROUTES) == 18
    assert set(HELDOUT_TRAINING_ROUTES) <= set(by_id)
    towns = [by_id[i].town for i in HELDOUT_TRAINING_ROUTES]
    assert {t: towns.count(t) for t in towns} == {t: 2 for t in set(towns)}
    assert len(set(towns)) == 9
    # the first and the ninth route of each town, in the suite's order
    for town in set(towns):
        ids = [r.route_id for r in suite.routes if r.town == town]
        assert {ids[0], ids[8]} == {i for i in HELDOUT_TRAINING_ROUTES if by_id[i].town == town}


@pytest.mark.parametrize("card", CARDS, ids=[c.stem for c in CARDS])
def test_no_checkpoint_card_lists_a_heldout_route(card):
    manifest = json.loads(card.read_text())["manifest"]
    seen = set(manifest["train_routes"]) | set(manifest["val_routes"])
    assert manifest["suite"] == "training"
    assert seen, "the card lists no routes"
    assert not seen & set(HELDOUT_TRAINING_ROUTES)
    assert not seen & set(CONFIRMATION_TRAINING_ROUTES)


def test_the_confirmation_routes_are_two_more_per_town_apart_from_the_tuning_set():
    suite = load_suite_file(ROOT / "routes/suites/training.json")
    assert len(set(CONFIRMATION_TRAINING_ROUTES)) == len(CONFIRMATION_TRAINING_ROUTES) == 18
    assert not set(CONFIRMATION_TRAINING_ROUTES) & set(HELDOUT_TRAINING_ROUTES)
    for town in {r.town for r in suite.routes}:
        ids = [r.route_id for r in suite.routes if r.town == town]
        assert {ids[16], ids[20]} == set(CONFIRMATION_TRAINING_ROUTES) & set(ids)


def test_unseen_routes_leave_out_the_cards_and_both_sets(tmp_path):
    card = tmp_path / "a.json"
    card.write_text(json.dumps({"manifest": {"train_routes": ["1", "2"], "val_routes": ["3"]}}))
    assert card_routes([card]) == {"1", "2", "3"}
    ids = ["0", "1", "2", "3", "4", "16", "5"]  # 0 tuning, 16 confirmation
    assert unseen_training_routes(ids, [card]) == ("4", "5")
    assert unseen_training_routes(ids, []) == ("1", "2", "3", "4", "5")


def test_the_unseen_pool_of_this_commit(capsys):
    assert main() == 0
    head, ids = capsys.readouterr().out.splitlines()
    pool = ids.split()
    suite = load_suite_file(ROOT / "routes/suites/training.json")
    towns = {r.route_id: r.town for r in suite.routes}
    assert head.startswith(f"{len(pool)} training routes")
    assert not set(pool) & (card_routes(CARDS) | set(HELDOUT_TRAINING_ROUTES)
                            | set(CONFIRMATION_TRAINING_ROUTES))
    assert len(pool) + len(card_routes(CARDS)) + 36 == len(suite.routes)  # nothing else is left out
    assert {t: sum(towns[i] == t for i in pool) for t in set(towns.values())} == \
        {t: 15 for t in set(towns.values())}  # the cards' 5 routes a town leave 15 of 24 - 4
