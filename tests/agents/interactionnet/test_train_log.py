"""ib-train's log: CSV columns, also when a run is resumed."""

from __future__ import annotations

from agents.interactionnet.train_log import Logger


def test_a_resumed_log_keeps_its_columns(tmp_path):
    (tmp_path / "log.csv").write_text("stage,split,step,planning\njpp,train,1,2.5\n")
    log = Logger(tmp_path, enabled_tb=False)  # an older run's log: no "branch" column
    log.log({"stage": "jpp", "split": "train", "step": 2, "planning": 2.0, "branch": 3.0})
    log.close()
    rows = (tmp_path / "log.csv").read_text().splitlines()
    assert rows == ["stage,split,step,planning", "jpp,train,1,2.5", "jpp,train,2,2.0"]
    (tmp_path / "new").mkdir()
    fresh = Logger(tmp_path / "new", enabled_tb=False)
    fresh.log({"stage": "jpp", "step": 1, "branch": 3.0})
    fresh.close()
    rows = (tmp_path / "new" / "log.csv").read_text().splitlines()
    assert rows == ["stage,step,branch", "jpp,1,3.0"]
