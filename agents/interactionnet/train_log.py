"""``ib-train``'s log: one CSV row per step and per validation, and TensorBoard scalars."""

from __future__ import annotations

import csv
from pathlib import Path


class Logger:
    """CSV (always) and TensorBoard (when installed) scalars."""

    def __init__(self, out: Path, enabled_tb: bool = True) -> None:
        self.path = out / "log.csv"
        self.file = self.path.open("a", newline="", encoding="utf-8")
        self.writer: csv.DictWriter | None = None
        self.tb = None
        if enabled_tb:
            try:
                from torch.utils.tensorboard import SummaryWriter

                self.tb = SummaryWriter(str(out / "tb"))
            except ImportError:
                self.tb = None

    def log(self, row: dict[str, float | int | str]) -> None:
        if self.writer is None:  # a resumed log keeps its own columns (older runs had fewer)
            with self.path.open(encoding="utf-8") as f:
                head = next(csv.reader(f), None)
            self.writer = csv.DictWriter(self.file, fieldnames=head or list(row),
                                         extrasaction="ignore")
            if head is None:
                self.writer.writeheader()
        self.writer.writerow({k: row.get(k, "") for k in self.writer.fieldnames})
        self.file.flush()
        if self.tb is not None:
            for k, v in row.items():
                if isinstance(v, float):
                    self.tb.add_scalar(f"{row['stage']}/{row['split']}/{k}", v, int(row["step"]))

    def close(self) -> None:
        self.file.close()
        if self.tb is not None:
            self.tb.close()
