"""What every bench shares: the machine a figure was measured on, and writing its JSON.

Benches run as scripts (`python bench/NAME.py`), so this module is imported by its bare name.
"""

from __future__ import annotations

import os
import platform
from pathlib import Path
from typing import Any

import numpy as np

from bt_probe.files import atomic

RESULTS = Path(__file__).resolve().parent / "results"


def machine(load_before: tuple[float, ...] | None = None, **versions: str) -> dict[str, Any]:
    """Python, numpy, CPU, cores, any extra `versions`, and the load average before (as
    measured by the caller when it started) and now: figures taken under load say so."""
    info: dict[str, Any] = {
        "python": platform.python_version(),
        "numpy": np.__version__,
        **versions,
        "cpu": platform.processor() or platform.machine(),
        "cpus": os.cpu_count(),
    }
    if load_before is not None:
        info["load_average_before"] = [round(x, 2) for x in load_before]
        info["load_average_after"] = [round(x, 2) for x in os.getloadavg()]
    return info


def write_result(name: str, result: dict[str, Any]) -> Path:
    """`bench/results/NAME.json`, written whole or not at all."""
    return atomic.write_json(RESULTS / f"{name}.json", result)
