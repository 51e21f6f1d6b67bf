"""The town set: ``get_town(name)`` builds (once per process) a deterministic
:class:`harness.world.map.TownMap`. See ``catalog`` for each town's character."""

from __future__ import annotations

from functools import cache

from harness.world.map import TownMap
from harness.world.towns.catalog import RECIPES, mini

TOWN_NAMES: tuple[str, ...] = tuple(sorted(RECIPES))
"""Names of all towns, ``town01`` ... ``town10``."""


@cache
def get_town(name: str) -> TownMap:
    """The town map called ``name`` (cached; the same object on every call).

    Raises:
        KeyError: unknown name (the message lists the known towns).
    """
    if name not in RECIPES:
        raise KeyError(f"unknown town {name!r}; known towns: {', '.join(TOWN_NAMES)}")
    return RECIPES[name]()


@cache
def mini_town(lanes: int = 1) -> TownMap:
    """The small 3 x 3 test grid (see :func:`harness.world.towns.catalog.mini`), cached."""
    return mini(lanes)
