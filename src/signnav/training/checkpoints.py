"""A training run's checkpoint: the model (safetensors, with its config), the optimiser's tensors
(safetensors), the moving average of the weights when the run keeps one (safetensors), and the run's
progress in JSON (the phase, the batches' position, the update count, RNG states).

``last`` is written every ``checkpoint_every`` updates and at the end of every phase; files go through a
temporary name and the JSON, written last, names the tensors it belongs to, so a run killed while saving
resumes from the previous whole checkpoint.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import torch
from safetensors.torch import load as load_tensors
from safetensors.torch import save as save_tensors

from signnav.errors import SignnavError
from signnav.fileio import atomic_write_bytes, read_json_object, write_json
from signnav.models import load_checkpoint, save_checkpoint

PROGRESS = "progress.json"


def save_run(
    folder: Path,
    model: torch.nn.Module,
    optimizer: torch.optim.Optimizer,
    progress: dict[str, Any],
    average: torch.nn.Module | None = None,
) -> None:
    """Write the model, the optimiser, the weights' moving ``average`` (a model, when the run keeps one)
    and ``progress`` (with RNG states added) as the run's last checkpoint."""
    tag = f"{progress['updates']:08d}"
    save_checkpoint(folder / f"last-{tag}.safetensors", model, {"updates": progress["updates"]})
    if average is not None:
        save_checkpoint(folder / f"ema-{tag}.safetensors", average, {"updates": progress["updates"]})
    tensors, layout = _optimizer_tensors(optimizer)
    atomic_write_bytes(folder / f"optimizer-{tag}.safetensors", save_tensors(tensors))
    record = {**progress, "tag": tag, "optimizer_layout": layout, "rng": _rng_states()}
    old = _read(folder)
    write_json(folder / PROGRESS, record)
    if old is not None and old.get("tag") != tag:  # the previous checkpoint's files are no longer needed
        for kind in ("last", "ema", "optimizer"):
            (folder / f"{kind}-{old['tag']}.safetensors").unlink(missing_ok=True)


def load_average(folder: Path, progress: dict[str, Any]) -> dict[str, torch.Tensor] | None:
    """The weights' moving average saved with the last checkpoint (``progress``), or None if it has none
    (a run that keeps no average, or one that began keeping it at this resume)."""
    path = folder / f"ema-{progress['tag']}.safetensors"
    return load_checkpoint(path)[0].state_dict() if path.exists() else None


def load_run(
    folder: Path, optimizer_for
) -> tuple[torch.nn.Module, torch.optim.Optimizer, dict[str, Any]] | None:
    """The last checkpoint of the run in ``folder`` (model, optimiser made by ``optimizer_for(model)`` and
    filled, progress), RNG states restored; None if there is none."""
    progress = _read(folder)
    if progress is None:
        return None
    tag = progress["tag"]
    model, _ = load_checkpoint(folder / f"last-{tag}.safetensors")
    optimizer = optimizer_for(model)
    path = folder / f"optimizer-{tag}.safetensors"
    try:
        tensors = load_tensors(path.read_bytes())
    except (OSError, ValueError) as error:
        raise SignnavError(f"{path}: cannot read the optimiser's checkpoint ({error})") from None
    _restore_optimizer(optimizer, tensors, progress["optimizer_layout"])
    _restore_rng(progress["rng"])
    return model, optimizer, progress


def _read(folder: Path) -> dict[str, Any] | None:
    path = folder / PROGRESS
    return read_json_object(path, "training progress file") if path.exists() else None


def _optimizer_tensors(optimizer: torch.optim.Optimizer) -> tuple[dict[str, torch.Tensor], dict[str, Any]]:
    state = optimizer.state_dict()
    tensors: dict[str, torch.Tensor] = {}
    scalars: dict[str, dict[str, Any]] = {}
    for index, values in state["state"].items():
        for key, value in values.items():
            if isinstance(value, torch.Tensor):
                tensors[f"{index}.{key}"] = value.detach().clone().contiguous()
            else:
                scalars.setdefault(str(index), {})[key] = value
    return tensors, {"param_groups": state["param_groups"], "scalars": scalars}


def _restore_optimizer(
    optimizer: torch.optim.Optimizer, tensors: dict[str, torch.Tensor], layout: dict
) -> None:
    state: dict[int, dict[str, Any]] = {}
    for name, value in tensors.items():
        index, key = name.split(".", 1)
        state.setdefault(int(index), {})[key] = value
    for index, values in layout["scalars"].items():
        state.setdefault(int(index), {}).update(values)
    optimizer.load_state_dict({"state": state, "param_groups": layout["param_groups"]})


def _rng_states() -> dict[str, Any]:
    """torch's generator (dropout draws from it); the data order and DAgger's draws have seeds of their
    own."""
    return {"torch": torch.get_rng_state().tolist()}


def _restore_rng(states: dict[str, Any]) -> None:
    torch.set_rng_state(torch.tensor(states["torch"], dtype=torch.uint8))
