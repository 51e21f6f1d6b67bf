"""harness/criteria."""
