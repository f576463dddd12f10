"""The machine a run ran on, recorded beside training runs (``RUN/pieces.jsonl``) and evaluations
(``run.json`` and ``summary.json``).

A learned policy's figures depend a little on the CPU: float kernels are chosen by instruction set and round
differently, so a decision between two close actions can flip and the episode go another way. The shipped
START on all 800 lsi val_unseen episodes scored SR 0.726 on a 2-core Intel Xeon with AVX-512 (2026-12-22) and
0.721 on a 2-core AMD EPYC with AVX-512 and AVX512-BF16 (2026-12-24), while the rule agent, which runs no
network, scored 0.765 on both, and neither the agent's code nor its weights had changed between the two
(the dataset was built again from the same seed; the rule agent's figures say it came out the same).
Compare learned agents on one machine, and say which.
"""

from __future__ import annotations

import os
import platform
import sys
from importlib import metadata
from pathlib import Path
from typing import Any

# The /proc/cpuinfo flags that decide which float kernels run (x86-64; an ARM CPU lists none of these).
INSTRUCTION_SETS = ("avx2", "avx512f", "avx512_bf16", "amx_tile", "amx_bf16")
NOT_RECORDED = "not recorded"  # the "cpu" of a machine unknown: episodes run before evaluations named it
CPU_ID = ("cpu family", "model", "stepping")  # "26/2/1": a Zen 5 EPYC, where the model name says "AMD EPYC"


def describe() -> dict[str, Any]:
    """The CPU (its model name; family, model and stepping where the OS says; which of the instruction sets
    above it has; its cores), torch's CPU capability where torch is already loaded (this module never loads
    it), and the versions of what computes."""
    info, flags = _cpuinfo()
    torch = sys.modules.get("torch")
    return {
        "cpu": info.get("model name") or platform.processor() or platform.machine(),
        "cpu_id": "/".join(info.get(key, "?") for key in CPU_ID) if info else None,
        "instruction_sets": [flag for flag in INSTRUCTION_SETS if flag in flags],
        "cpu_capability": torch.backends.cpu.get_cpu_capability() if torch is not None else None,
        "cpus": os.cpu_count(),
        "python": platform.python_version(),
        "numpy": _version("numpy"),
        "torch": _version("torch"),
        "signnav": _version("signnav"),
    }


def label(machine: dict[str, Any]) -> str:
    """A machine as a note names it: the CPU, its family/model/stepping and instruction sets, or
    ``NOT_RECORDED``."""
    if machine.get("cpu") == NOT_RECORDED:
        return NOT_RECORDED
    sets = ", ".join(machine.get("instruction_sets") or []) or "none of AVX2, AVX-512, AMX"
    cpu_id = f" {machine['cpu_id']}" if machine.get("cpu_id") else ""
    return f"{machine.get('cpu')}{cpu_id} ({sets})"


def _cpuinfo() -> tuple[dict[str, str], set[str]]:
    """The first CPU's fields and flags from /proc/cpuinfo (Linux); empty elsewhere."""
    try:
        text = Path("/proc/cpuinfo").read_text(encoding="utf-8", errors="replace")
    except OSError:
        return {}, set()
    info: dict[str, str] = {}
    for line in text.splitlines():
        if not line.strip():
            if info:
                break  # the first processor's block is enough
            continue
        key, _, value = line.partition(":")
        info.setdefault(key.strip(), value.strip())
    return info, set(info.get("flags", "").split())


def _version(package: str) -> str | None:
    try:
        return metadata.version(package)
    except metadata.PackageNotFoundError:
        return None
