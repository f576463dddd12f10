"""START's ``paper`` configuration on a GPU: training throughput (frames/s) and inference latency (ms a step),
as one JSON object. One short script, for a GPU machine lent for a few minutes.

Usage: python benchmarks/paper_on_gpu.py [--device cuda] [--preset paper] [--batch 8] [--length 32]

- training: forward, backward and AdamW over a batch of ``batch`` episodes of ``length`` steps (random frames:
  the cost does not depend on what they show), in float32 and under bfloat16 autocast;
- inference: ``model.step`` (one frame, the history full, as the robot runs it), float32 and with bfloat16
  weights, with a hint visible (the ResNet-50 runs) and without.

Each figure is the best of ``--iters`` timed repeats beside their median, after a warm-up, with the device
synchronised around each. ``--device cpu --preset small`` runs the same script on any machine (its test).
"""

from __future__ import annotations

import argparse
import json
import platform

import torch

from signnav.models.bench import step_latency, train_throughput


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--device", default="cuda")
    parser.add_argument("--preset", default="paper")
    parser.add_argument("--batch", type=int, default=8)
    parser.add_argument("--length", type=int, default=32)
    parser.add_argument("--iters", type=int, default=5)
    parser.add_argument("--steps", type=int, default=30)
    args = parser.parse_args()
    if args.device.startswith("cuda") and not torch.cuda.is_available():
        raise SystemExit("error: no CUDA device here; use --device cpu")
    device = torch.device(args.device)
    torch.manual_seed(0)
    report: dict = {
        "device": torch.cuda.get_device_name(device) if device.type == "cuda" else platform.machine(),
        "torch": torch.__version__,
        "preset": args.preset,
        "train": {"batch": f"{args.batch} x {args.length}"},
        "step": {},
    }
    for bf16 in (False, True):
        name = "bf16_autocast" if bf16 else "fp32"
        report["train"][name] = train_throughput(
            args.batch, args.length, args.iters, bf16, args.preset, args.device, threads=None
        )
    for bf16 in (False, True):
        for visible in (True, False):
            name = f"{'bf16' if bf16 else 'fp32'}, {'hint' if visible else 'no hint'}"
            report["step"][name] = step_latency(args.preset, None, args.steps, visible, bf16, args.device)
    if device.type == "cuda":
        report["max_memory_gb"] = round(torch.cuda.max_memory_allocated(device) / 2**30, 2)
    print(json.dumps(report, indent=1))


if __name__ == "__main__":
    main()
