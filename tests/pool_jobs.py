"""A job for the process-pool tests of ``experiments/common.py``: it records that it started, holds until a
SIGINT reaches it, and records that too (as a training saves its checkpoint then)."""

import os
import time
from pathlib import Path


def hold(folder: str, key: str, seconds: float = 120.0) -> str:
    Path(folder, f"started-{key}").write_text(str(os.getpid()))
    try:
        time.sleep(seconds)
    except KeyboardInterrupt:
        Path(folder, f"stopped-{key}").write_text(str(os.getpid()))
        raise
    return key
