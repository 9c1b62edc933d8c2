"""``logs/progress.csv`` that a resumed run appends to (SB3's CSV writer truncates the file when it opens it)."""

from __future__ import annotations

import csv
from pathlib import Path

from stable_baselines3.common.logger import CSVOutputFormat


class AppendingCSV(CSVOutputFormat):
    """SB3's CSV output, continuing an existing file: its header is read back, new rows go at the end (a key seen
    for the first time widens the header and pads the earlier rows, as SB3 does)."""

    def __init__(self, filename: str):
        path = Path(filename)
        if not path.is_file() or path.stat().st_size == 0:
            super().__init__(filename)
            return
        self.file = open(path, "r+")  # noqa: SIM115 - closed by close(), as in SB3
        header = next(csv.reader([self.file.readline()]), [])
        self.keys = [k for k in header if k]
        self.separator, self.quotechar = ",", '"'
        self.file.seek(0, 2)
