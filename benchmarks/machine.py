"""One line describing the machine a benchmark ran on."""

from __future__ import annotations

import contextlib
import os
import platform

from prosthetic_grasp.system_info import cpu_model


def describe_machine() -> str:
    """CPU model, core count, Python and key library versions."""
    versions = []
    for name in ("mujoco", "torch", "numpy"):
        with contextlib.suppress(ImportError):
            versions.append(f"{name} {__import__(name).__version__}")
    return f"{cpu_model()}, {os.cpu_count()} cores, Python {platform.python_version()}, " + ", ".join(versions)


def save_record(path: str, command: str, **fields: object) -> None:
    """Write a benchmark's figures as JSON to `path` (atomically), with the command, today's date and the
    machine, and say where."""
    import datetime
    import json
    from pathlib import Path

    from prosthetic_grasp.experiments.atomic_files import atomic_write_text

    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    record = {"command": command, "date": datetime.date.today().isoformat(), "machine": describe_machine(), **fields}
    atomic_write_text(out, json.dumps(record, indent=1) + "\n")
    print(f"wrote {out}")


def gemm_rate(rows: int, width: int, calls: int = 4000) -> float:
    """Float32 FLOP/s of one PyTorch (rows, width) @ (width, width) product on this thread, dispatch included."""
    import time

    import torch

    a, b = torch.randn(rows, width), torch.randn(width, width)
    for _ in range(50):
        a @ b
    t0 = time.perf_counter()
    for _ in range(calls):
        a @ b
    return calls * 2 * rows * width * width / (time.perf_counter() - t0)
