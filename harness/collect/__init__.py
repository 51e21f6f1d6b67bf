"""Data collection for learned agents (``ib-collect``): drive an agent over a suite and
record sharded frames with futures (see :mod:`harness.collect.collector`,
:mod:`harness.collect.storage`). Importing this package has no side effects."""
