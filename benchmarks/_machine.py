"""The machine a benchmark ran on, named once for every script in benchmarks/ (run them as
`python benchmarks/NAME.py`, which puts this directory on the import path)."""

from __future__ import annotations

import pathlib
import platform


def cpu_name() -> str:
    """The CPU's model name from /proc/cpuinfo, else what `platform` knows, else 'unknown CPU'."""
    try:
        for line in pathlib.Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown CPU"
