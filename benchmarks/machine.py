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
