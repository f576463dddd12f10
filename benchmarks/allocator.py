"""Training updates with glibc's default allocator against the one ``signnav train`` sets
(:mod:`signnav.models.memory`): frames/s, system CPU time and peak memory, the two alternated in fresh
processes so that a noisy machine weighs on both alike; in the float ``signnav train`` uses on this CPU
(bfloat16 autocast where it is in hardware).

Usage: .venv/bin/python benchmarks/allocator.py --rounds 3 --batch 16 --length 64 --iters 4 --threads 1

One JSON line per process, then a line with the median ratio kept / system of frames/s and of system time.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys

CHILD = """
import json, resource, sys
from signnav.models.bench import train_throughput
from signnav.models.memory import keep_freed_memory
from signnav.models.precision import use_bf16
batch, length, iters, threads = map(int, sys.argv[1:5])
before = resource.getrusage(resource.RUSAGE_SELF)
result = train_throughput(batch=batch, length=length, iters=iters, bf16=use_bf16(None), threads=threads)
after = resource.getrusage(resource.RUSAGE_SELF)
result.update(
    kept=keep_freed_memory(),
    user_s=round(after.ru_utime - before.ru_utime, 2),
    system_s=round(after.ru_stime - before.ru_stime, 2),
    max_rss_mb=after.ru_maxrss // 1024,
)
print(json.dumps(result))
"""


def run(allocator: str, args: argparse.Namespace) -> dict:
    env = dict(os.environ, SIGNNAV_MALLOC=allocator)
    command = [
        sys.executable,
        "-c",
        CHILD,
        str(args.batch),
        str(args.length),
        str(args.iters),
        str(args.threads),
    ]
    out = subprocess.run(command, env=env, check=True, capture_output=True, text=True).stdout
    return {"allocator": allocator, **json.loads(out.strip().splitlines()[-1])}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--batch", type=int, default=16, help="episodes in a batch")
    parser.add_argument("--length", type=int, default=64, help="steps per episode")
    parser.add_argument("--iters", type=int, default=4, help="timed updates per process")
    parser.add_argument("--threads", type=int, default=1)
    args = parser.parse_args()
    speed, system = [], []
    for _ in range(args.rounds):
        plain, kept = run("system", args), run("kept", args)
        for row in (plain, kept):
            print(json.dumps(row), flush=True)
        speed.append(kept["median_frames_per_s"] / plain["median_frames_per_s"])
        system.append(kept["system_s"] / max(plain["system_s"], 1e-3))
    print(
        json.dumps(
            {
                "frames_per_s_ratio": round(statistics.median(speed), 3),
                "system_time_ratio": round(statistics.median(system), 3),
            }
        )
    )


if __name__ == "__main__":
    main()
