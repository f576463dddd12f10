"""The machine a run ran on, recorded beside training runs (``RUN/pieces.jsonl``) and evaluations
(``run.json`` and ``summary.json``).

A learned policy's figures depend a little on the CPU: float kernels are chosen by instruction set and round
differently, so a decision between two close actions can flip and the episode go another way. The shipped
START on all 800 lsi val_unseen episodes scored SR 0.726 on a 2-core Intel Xeon with AVX-512 (2026-12-22) and
0.721 on a 2-core AMD EPYC with AVX-512 and AVX512-BF16 (2026-12-24), while the rule agent, which runs no
network, scored 0.765 on both, and nothing the two runs used had changed between them but the machine.
Compare learned agents on one machine, and say which.
"""

from __future__ import annotations

import os
import platform
from importlib import metadata
from pathlib import Path
from typing import Any

# The /proc/cpuinfo flags that decide which float kernels run (x86-64; an ARM CPU lists none of these).
INSTRUCTION_SETS = ("avx2", "avx512f", "avx512_bf16", "amx_tile", "amx_bf16")


def describe() -> dict[str, Any]:
    """The CPU (its model name, which of the instruction sets above it has, its cores) and the versions of
    what computes."""
    name, flags = _cpuinfo()
    return {
        "cpu": name,
        "instruction_sets": [flag for flag in INSTRUCTION_SETS if flag in flags],
        "cpus": os.cpu_count(),
        "python": platform.python_version(),
        "numpy": _version("numpy"),
        "torch": _version("torch"),
        "signnav": _version("signnav"),
    }


def _cpuinfo() -> tuple[str, set[str]]:
    """The CPU's model name and flags from /proc/cpuinfo (Linux), or what ``platform`` says elsewhere."""
    name, flags = "", set()
    try:
        text = Path("/proc/cpuinfo").read_text(encoding="utf-8", errors="replace")
    except OSError:
        text = ""
    for line in text.splitlines():
        key, _, value = line.partition(":")
        if key.strip() == "model name" and not name:
            name = value.strip()
        elif key.strip() == "flags" and not flags:
            flags = set(value.split())
    return name or platform.processor() or platform.machine(), flags


def _version(package: str) -> str | None:
    try:
        return metadata.version(package)
    except metadata.PackageNotFoundError:
        return None
