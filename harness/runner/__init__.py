"""The evaluation runner: one route (:mod:`.episode`), worker pools (:mod:`.pool`), the
suite loop with resume (:mod:`.suite_runner`), the progress bar (:mod:`.progress`) and
JUnit output (:mod:`.junit`). ``ib-eval`` (:mod:`harness.cli`) drives it."""
