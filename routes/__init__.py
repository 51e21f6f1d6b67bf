"""Route suites: data files under ``routes/suites/`` and their validating loader.

    >>> from routes import list_suites, load_suite
    >>> suite = load_suite("smoke")          # a routes.load.Suite of RouteSpecs

Importing this package has no side effects.
"""

from __future__ import annotations

from pathlib import Path

from routes.load import Suite, SuiteError, load_suite_file

SUITES_DIR = Path(__file__).resolve().parent / "suites"
"""Where the shipped suite files live (``<name>.json``)."""


def list_suites() -> tuple[str, ...]:
    """Names of the shipped suites, sorted."""
    return tuple(sorted(p.stem for p in SUITES_DIR.glob("*.json")))


def load_suite(name: str) -> Suite:
    """Load and validate the shipped suite ``name``.

    Raises:
        SuiteError: ``name`` is not a shipped suite (the message lists the valid names),
            or its file breaks the schema.
    """
    names = list_suites()
    if name not in names:
        raise SuiteError(
            f"unknown suite {name!r}; choose one of: {', '.join(names) or '(none shipped)'}"
        )
    return load_suite_file(SUITES_DIR / f"{name}.json")


__all__ = ["SUITES_DIR", "Suite", "SuiteError", "list_suites", "load_suite", "load_suite_file"]
