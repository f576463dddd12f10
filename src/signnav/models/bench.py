"""``signnav bench policy``: START's size and speed on this CPU, as one JSON object.

Usage: signnav bench policy [--batch 8] [--length 32] [--iters 5] [--steps 20]

- parameters of the ``small`` and ``paper`` presets (and the ablations of ``small``);
- training throughput of ``small`` on one thread: frames/s of forward + backward + AdamW over a batch of
  ``batch`` episodes of ``length`` steps, in float32 and under bfloat16 autocast;
- milliseconds per incremental inference step (``model.step``, one frame, history full) of ``small`` on one
  thread and of ``paper`` on one and two threads, float32, with a hint visible (the hint CNN runs) and
  without; with bfloat16 weights (what ``StartPolicy(model, bf16=True)`` runs); and of ``small`` with
  config changes and with the mirror image beside the frame (``StartPolicy(model, mirror=True)``).

Frames are random (the model's cost does not depend on what they show); the best of the timed repeats is
reported beside their median, as the machine may be shared.
"""

from __future__ import annotations

import platform
import statistics
import time

import torch

from signnav.models import StartInputs, StartModel, action_loss, start_config
from signnav.models.precision import native_bf16


def _random_inputs(config, batch: int, length: int, visible: float = 0.5) -> StartInputs:
    g = torch.Generator().manual_seed(0)
    h, w, c = config.image_height, config.image_width, config.hint_size
    seen = torch.rand(batch, length, generator=g) < visible
    return StartInputs(
        rgb=torch.randint(0, 256, (batch, length, 3, h, w), generator=g, dtype=torch.uint8),
        depth=torch.rand(batch, length, 1, h, w, generator=g) * config.max_depth,
        hint=torch.randint(0, 256, (batch, length, 3, c, c), generator=g, dtype=torch.uint8),
        hint_box=torch.rand(batch, length, 5, generator=g) * seen[..., None],
        hint_visible=seen,
        prev_action=torch.randint(0, 4, (batch, length), generator=g),
        mask=torch.ones(batch, length, dtype=torch.bool),
    )


def _sync(device: torch.device) -> None:
    if device.type == "cuda":
        torch.cuda.synchronize(device)


def _timed(run, repeats: int, device: torch.device | None = None) -> dict:
    """Best and median seconds of ``repeats`` calls after a warm-up (allocation, kernel choice), the device
    synchronised around each."""
    device = device or torch.device("cpu")
    run()
    _sync(device)
    seconds = []
    for _ in range(repeats):
        started = time.perf_counter()
        run()
        _sync(device)
        seconds.append(time.perf_counter() - started)
    return {"best_s": min(seconds), "median_s": statistics.median(seconds)}


def train_throughput(
    batch: int,
    length: int,
    iters: int,
    bf16: bool,
    preset: str = "small",
    device: str = "cpu",
    threads: int | None = 1,
) -> dict:
    """Frames/s of one training update (forward, backward, AdamW) of ``preset`` on ``threads`` CPU threads
    (None: as they are) or a GPU ``device``, with the allocator as ``signnav train`` sets it
    (:mod:`signnav.models.memory`)."""
    from signnav.models.memory import keep_freed_memory

    keep_freed_memory()
    if threads is not None:
        torch.set_num_threads(threads)
    where = torch.device(device)
    config = start_config(preset)
    model = StartModel(config).to(where).train()
    optimiser = torch.optim.AdamW(model.parameters(), lr=1e-4)
    inputs = _random_inputs(config, batch, length).to(where)
    actions = torch.randint(0, 4, (batch, length), device=where)

    def update() -> None:
        with torch.autocast(where.type, dtype=torch.bfloat16, enabled=bf16):
            loss = action_loss(model(inputs), actions, None, inputs.mask)
        optimiser.zero_grad(set_to_none=True)
        loss.backward()
        optimiser.step()

    t = _timed(update, iters, where)
    frames = batch * length
    return {
        "frames_per_s": round(frames / t["best_s"], 1),
        "median_frames_per_s": round(frames / t["median_s"], 1),
    }


def step_latency(
    preset: str,
    threads: int | None,
    steps: int,
    visible: bool,
    bf16: bool = False,
    device: str = "cpu",
    overrides: dict | None = None,
    batch: int = 1,
) -> dict:
    """Milliseconds per ``model.step`` with a full history, one frame, float32 (or bfloat16 weights, as
    ``StartPolicy(model, bf16=True)`` runs it), on ``threads`` CPU threads (None: as they are) or a GPU;
    ``overrides`` change the preset's config (``{"hint_memory": True}``); ``batch=2`` steps two histories
    at once, as ``StartPolicy(model, mirror=True)`` does (the frame and its mirror image)."""
    from signnav.models.policy import inference_model

    if threads is not None:
        torch.set_num_threads(threads)
    where = torch.device(device)
    config = start_config(preset, **(overrides or {}))
    model = inference_model(StartModel(config).to(where), bf16)
    frame = _random_inputs(config, batch, 1, visible=1.0 if visible else 0.0).to(where)
    state = model.new_state(batch)
    with torch.inference_mode():
        for _ in range(config.history_length):
            _, state = model.step(state, frame)
        t = _timed(lambda: model.step(state, frame), steps, where)
    return {"ms": round(1000 * t["best_s"], 2), "median_ms": round(1000 * t["median_s"], 2)}


def parameter_counts() -> dict:
    counts = {}
    for name, overrides in [
        ("small", {}),
        ("small, use_spatial=False", {"use_spatial": False}),
        ("small, use_temporal=False", {"use_temporal": False}),
        ("small, modalities=depth", {"modalities": "depth"}),
        ("small, use_prev_action=False", {"use_prev_action": False}),
        ("small, hint_memory=True", {"hint_memory": True}),
        ("paper", {}),
    ]:
        preset = name.split(",")[0]
        model = StartModel(start_config(preset, **overrides))
        counts[name] = model.num_parameters()
        if preset == "paper":
            counts["paper, of which the ResNet-50 hint encoder"] = sum(
                p.numel() for p in model.hint_encoder.parameters()
            )
    return counts


def bench_policy(batch: int = 8, length: int = 32, iters: int = 5, steps: int = 20) -> dict:
    """The figures of the module docstring; restores torch's thread count after."""
    threads = torch.get_num_threads()
    try:
        report = {
            "machine": {
                "cpu": platform.processor() or platform.machine(),
                "torch": torch.__version__,
                "capability": torch.backends.cpu.get_cpu_capability(),
                "native_bf16": native_bf16(),  # bfloat16 in hardware: where bf16 autocast trains faster
            },
            "parameters": parameter_counts(),
            "train_small_1_thread": {
                "batch": f"{batch} x {length}",
                "fp32": train_throughput(batch, length, iters, bf16=False),
                "bf16_autocast": train_throughput(batch, length, iters, bf16=True),
            },
            "step": {},
        }
        for preset, count in [("small", 1), ("small", 2), ("paper", 1), ("paper", 2)]:
            for visible in (True, False):
                name = (
                    f"{preset}, {count} thread{'s' if count > 1 else ''}, {'hint' if visible else 'no hint'}"
                )
                report["step"][name] = step_latency(preset, count, steps, visible)
        for preset, count in [("small", 1), ("paper", 1), ("paper", 2)]:
            for visible in (True, False):
                threads_name = f"{count} thread{'s' if count > 1 else ''}"
                name = f"{preset}, {threads_name}, {'hint' if visible else 'no hint'}, bf16"
                report["step"][name] = step_latency(preset, count, steps, visible, bf16=True)
        for name, overrides in [
            ("use_prev_action=False", {"use_prev_action": False}),
            ("hint_memory=True", {"hint_memory": True}),
        ]:
            for visible in (True, False):
                label = f"small, 1 thread, {'hint' if visible else 'no hint'}, {name}"
                report["step"][label] = step_latency("small", 1, steps, visible, overrides=overrides)
        for visible in (True, False):
            label = f"small, 1 thread, {'hint' if visible else 'no hint'}, mirror (a batch of 2)"
            report["step"][label] = step_latency("small", 1, steps, visible, batch=2)
        small = report["step"]["small, 1 thread, hint"]["ms"]
        report["small_steps_per_s_1_thread"] = round(1000.0 / small, 1)
        return report
    finally:
        torch.set_num_threads(threads)
