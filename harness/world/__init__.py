"""harness/world."""
