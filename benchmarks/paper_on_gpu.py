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
import statistics
import time

import torch

from signnav.models import StartModel, action_loss, start_config
from signnav.models.bench import _random_inputs
from signnav.models.policy import inference_model


def _sync(device: torch.device) -> None:
    if device.type == "cuda":
        torch.cuda.synchronize(device)


def _timed(run, repeats: int, device: torch.device) -> dict:
    run()
    _sync(device)
    seconds = []
    for _ in range(repeats):
        started = time.perf_counter()
        run()
        _sync(device)
        seconds.append(time.perf_counter() - started)
    return {"best_s": min(seconds), "median_s": statistics.median(seconds)}


def training(preset: str, device: torch.device, batch: int, length: int, iters: int, bf16: bool) -> dict:
    config = start_config(preset)
    model = StartModel(config).to(device).train()
    optimiser = torch.optim.AdamW(model.parameters(), lr=1e-4)
    inputs = _random_inputs(config, batch, length).to(device)
    actions = torch.randint(0, 4, (batch, length), device=device)

    def update() -> None:
        with torch.autocast(device.type, dtype=torch.bfloat16, enabled=bf16):
            loss = action_loss(model(inputs), actions, None, inputs.mask)
        optimiser.zero_grad(set_to_none=True)
        loss.backward()
        optimiser.step()

    t = _timed(update, iters, device)
    frames = batch * length
    return {
        "frames_per_s": round(frames / t["best_s"], 1),
        "median_frames_per_s": round(frames / t["median_s"], 1),
    }


def latency(preset: str, device: torch.device, steps: int, visible: bool, bf16: bool) -> dict:
    config = start_config(preset)
    model = inference_model(StartModel(config).to(device), bf16)
    frame = _random_inputs(config, 1, 1, visible=1.0 if visible else 0.0).to(device)
    state = model.new_state(1)
    with torch.inference_mode():
        for _ in range(config.history_length):
            _, state = model.step(state, frame)
        t = _timed(lambda: model.step(state, frame), steps, device)
    return {"ms": round(1000 * t["best_s"], 2), "median_ms": round(1000 * t["median_s"], 2)}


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
        report["train"][name] = training(args.preset, device, args.batch, args.length, args.iters, bf16)
    for bf16 in (False, True):
        for visible in (True, False):
            name = f"{'bf16' if bf16 else 'fp32'}, {'hint' if visible else 'no hint'}"
            report["step"][name] = latency(args.preset, device, args.steps, visible, bf16)
    if device.type == "cuda":
        report["max_memory_gb"] = round(torch.cuda.max_memory_allocated(device) / 2**30, 2)
    print(json.dumps(report, indent=1))


if __name__ == "__main__":
    main()
