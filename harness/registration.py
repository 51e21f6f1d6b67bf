"""gymnasium registration of the benchmark's envs (explicit: nothing happens at import).

Call :func:`register_envs` once (it is idempotent), then
``gymnasium.make("ib/Route-v0", route=..., config=...)``. The ``gymnasium.envs`` entry
point of the distribution names this function too.
"""

from __future__ import annotations

ROUTE_ENV_ID = "ib/Route-v0"
"""Drive one route of a town (:class:`harness.env.RouteEnv`)."""


def register_envs() -> None:
    """Register ``ib/Route-v0`` with gymnasium (no-op when it is already registered)."""
    import gymnasium

    if ROUTE_ENV_ID in gymnasium.registry:
        return
    gymnasium.register(id=ROUTE_ENV_ID, entry_point="harness.env:RouteEnv")
