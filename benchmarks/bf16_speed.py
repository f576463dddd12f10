"""Training updates of ``small`` START in float32 and under bfloat16 autocast, alternated in one process,
and whether this CPU computes bfloat16 in hardware (what ``signnav train``'s default ``bf16=None`` asks).

Usage: .venv/bin/python benchmarks/bf16_speed.py [--batch 4] [--length 64] [--rounds 3] [--threads 2]

One JSON line: the CPU's capability, ``native_bf16``, seconds per update (the median of ``rounds``) in each
float and their ratio bf16 / fp32. On a CPU with AMX bf16 is the faster; on an AVX2-only one it is
emulated and several times slower.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import torch

from signnav.models import StartModel, start_config
from signnav.models.bench import _random_inputs
from signnav.models.precision import native_bf16


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--batch", type=int, default=4)
    parser.add_argument("--length", type=int, default=64)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--threads", type=int, default=2)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    model = StartModel(start_config("small")).train()
    inputs = _random_inputs(model.config, args.batch, args.length, visible=0.5)

    def update(bf16: bool) -> float:
        started = time.perf_counter()
        with torch.autocast("cpu", dtype=torch.bfloat16, enabled=bf16):
            logits = model(inputs)
        logits.float().logsumexp(-1).mean().backward()
        model.zero_grad(set_to_none=True)
        return time.perf_counter() - started

    update(False), update(True)  # warm-up: the first call of each float chooses its kernels
    seconds: dict[bool, list[float]] = {False: [], True: []}
    for _ in range(args.rounds):
        for bf16 in (False, True):
            seconds[bf16].append(update(bf16))
    fp32, bf16 = statistics.median(seconds[False]), statistics.median(seconds[True])
    report = {
        "capability": torch.backends.cpu.get_cpu_capability(),
        "native_bf16": native_bf16(),
        "frames": args.batch * args.length,
        "threads": args.threads,
        "fp32_s": round(fp32, 3),
        "bf16_autocast_s": round(bf16, 3),
        "bf16_over_fp32": round(bf16 / fp32, 2),
    }
    print(json.dumps(report))


if __name__ == "__main__":
    main()
