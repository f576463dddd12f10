"""START checkpoints: one safetensors file whose metadata holds the model config, a format name and version.

    save_checkpoint("runs/start/step-1000.safetensors", model, {"step": 1000, "val_seen_sr": 0.61})
    model, extra = load_checkpoint("runs/start/step-1000.safetensors")
    model, extra = average_checkpoints(["runs/start/a.safetensors", "runs/start/b.safetensors"])
    model, extra = reconfigure_checkpoint("runs/start/best.safetensors", use_prev_action=False)

The metadata (safetensors' ``__metadata__``, strings only) holds ``format`` ("signnav-start"),
``format_version`` ("1"), ``config`` (``StartConfig.to_dict`` as JSON), ``extra`` (the caller's JSON object:
step, optimiser settings, metrics) and ``signnav_version``. Any safetensors reader opens the weights; the file
is written through a temporary file and a rename, so a reader never sees half of one. A bad file raises a
one-line SignnavError naming the file and what is wrong with it.
"""

from __future__ import annotations

import json
import struct
from pathlib import Path
from typing import Any

import torch

from signnav.errors import SignnavError
from signnav.fileio import atomic_write_bytes
from signnav.models.configuration_start import StartConfig
from signnav.models.modeling_start import StartModel

FORMAT_NAME = "signnav-start"
FORMAT_VERSION = 1


def save_checkpoint(path: str | Path, model: StartModel, extra: dict[str, Any] | None = None) -> Path:
    """Write ``model``'s weights and config, and ``extra`` (a JSON-serialisable dict), to ``path``."""
    from safetensors.torch import save

    import signnav

    extra = {} if extra is None else extra
    if not isinstance(extra, dict):
        raise ValueError(f"extra must be a dict, got {type(extra).__name__}")
    try:
        extra_json = json.dumps(extra)
    except (TypeError, ValueError) as error:
        raise ValueError(f"extra must be JSON-serialisable: {error}") from None
    metadata = {
        "format": FORMAT_NAME,
        "format_version": str(FORMAT_VERSION),
        "config": json.dumps(model.config.to_dict()),
        "extra": extra_json,
        "signnav_version": signnav.__version__,
    }
    tensors = {name: t.detach().cpu().contiguous() for name, t in model.state_dict().items()}
    path = Path(path)
    atomic_write_bytes(path, _canonical(save(tensors, metadata=metadata)))
    return path


def _canonical(data: bytes) -> bytes:
    """A safetensors file with its JSON header's keys sorted, so that the same model and metadata give the
    same bytes (the safetensors writer keeps the metadata in a hash map, whose order changes from one process
    to the next). The tensors' bytes and their offsets, counted from the end of the header, are unchanged."""
    (size,) = struct.unpack("<Q", data[:8])
    header = json.dumps(json.loads(data[8 : 8 + size]), sort_keys=True, separators=(",", ":")).encode()
    header += b" " * (-len(header) % 8)  # the format pads its header with spaces to 8 bytes
    return struct.pack("<Q", len(header)) + header + data[8 + size :]


def load_checkpoint(path: str | Path, device: str = "cpu") -> tuple[StartModel, dict[str, Any]]:
    """The model (in eval mode, on ``device``) and the ``extra`` dict saved in ``path``; SignnavError for a
    file that is not a START checkpoint, is truncated, has a bad config, or weights that do not fit it."""
    from safetensors.torch import load

    path = Path(path)
    if not path.is_file():
        raise SignnavError(f"{path}: no such checkpoint file")
    data = path.read_bytes()
    metadata = _read_metadata(path, data)
    try:
        config = StartConfig.from_dict(json.loads(metadata["config"]))
        extra = json.loads(metadata.get("extra", "{}"))
    except (KeyError, ValueError, TypeError) as error:
        raise SignnavError(f"{path}: bad model config in checkpoint: {_one_line(error)}") from None
    try:
        tensors = load(data)
    except Exception as error:  # safetensors raises its own error type for a damaged file
        raise SignnavError(f"{path}: damaged checkpoint weights ({_one_line(error)})") from None
    model = StartModel(config, load_hint_weights=False)
    _check_weights(path, model, tensors)
    model.load_state_dict(tensors)
    return model.to(device).eval(), extra


def average_checkpoints(paths: list[str | Path]) -> tuple[StartModel, dict[str, Any]]:
    """The model whose weights are the mean of the checkpoints' (as stochastic weight averaging does, after
    the fact), in eval mode, and an ``extra`` dict naming them (``averaged``) with what each of their own
    ``extra`` held (``sources``: how each was trained, where it says). All must have the same model config;
    SignnavError otherwise."""
    if len(paths) < 2:
        raise SignnavError(f"averaging needs at least two checkpoints, got {len(paths)}")
    loaded = [(Path(p), *load_checkpoint(p)) for p in paths]
    first_path, average, _ = loaded[0]
    for path, model, _ in loaded[1:]:
        if model.config != average.config:
            raise SignnavError(
                f"{path}: its model config is not that of {first_path}; only the same model averages"
            )
    states = [model.state_dict() for _, model, _ in loaded]
    with torch.no_grad():
        for name, tensor in average.state_dict().items():
            if tensor.is_floating_point():
                tensor.copy_(sum(state[name] for state in states) / len(states))
    return average.eval(), {"averaged": [str(p) for p, _, _ in loaded], "sources": [e for _, _, e in loaded]}


def reconfigure_checkpoint(
    path: str | Path, new_weights: bool = False, seed: int = 0, **changes: Any
) -> tuple[StartModel, dict[str, Any]]:
    """The checkpoint's model with some config fields changed (``use_prev_action=False``, ``dropout=0.1``),
    its weights copied over, in eval mode, and an ``extra`` dict naming the source, the changes, the tensors
    the new config no longer has and those it adds. Every tensor of the new model must come from the
    checkpoint with its shape: a change that needs new weights (a wider layer, another history length) is a
    SignnavError, unless ``new_weights``: then a tensor the checkpoint has not keeps the new model's
    initial value (drawn with ``seed``), as for ``hint_memory=True``, whose term starts at zero. A tensor of
    another shape is refused either way."""
    source, _ = load_checkpoint(path)
    fields = source.config.to_dict()
    unknown = sorted(set(changes) - set(fields))
    if unknown:
        raise SignnavError(f"{unknown[0]!r} is not a StartConfig field")
    try:
        config = StartConfig.from_dict({**fields, **changes})
    except (ValueError, TypeError) as error:
        raise SignnavError(f"bad config change: {_one_line(error)}") from None
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(seed)
        model = StartModel(config, load_hint_weights=False)
    old, new = source.state_dict(), model.state_dict()
    added = sorted(name for name in new if name not in old)
    if added and not new_weights:
        raise SignnavError(f"{path}: the new config needs tensor {added[0]}, which the checkpoint has not")
    for name, tensor in new.items():
        if name in old and old[name].shape != tensor.shape:
            raise SignnavError(
                f"{path}: the new config's tensor {name} has shape {tuple(tensor.shape)}, "
                f"the checkpoint's {tuple(old[name].shape)}"
            )
    model.load_state_dict({name: old.get(name, tensor) for name, tensor in new.items()})
    dropped = sorted(set(old) - set(new))
    extra = {"reconfigured": str(path), "changes": changes, "dropped": dropped}
    if new_weights:
        extra.update(added=added, seed=seed)
    return model.eval(), extra


def _one_line(error: BaseException) -> str:
    text = str(error).strip()
    return text.splitlines()[0] if text else type(error).__name__


def _read_metadata(path: Path, data: bytes) -> dict[str, str]:
    """The safetensors header's metadata, after checking that the file is one whole START checkpoint."""
    if len(data) < 8:
        raise SignnavError(f"{path}: not a START checkpoint (only {len(data)} bytes)")
    (header_size,) = struct.unpack("<Q", data[:8])
    if header_size > len(data) - 8:
        raise SignnavError(
            f"{path}: not a START checkpoint, or truncated (header of {header_size} bytes, "
            f"file of {len(data)})"
        )
    try:
        header = json.loads(data[8 : 8 + header_size])
    except (UnicodeDecodeError, ValueError):
        raise SignnavError(f"{path}: not a START checkpoint (no safetensors header)") from None
    metadata = header.get("__metadata__") if isinstance(header, dict) else None
    if not isinstance(metadata, dict) or metadata.get("format") != FORMAT_NAME:
        raise SignnavError(f'{path}: not a START checkpoint (no format "{FORMAT_NAME}" in its metadata)')
    version = metadata.get("format_version", "")
    if not version.isdigit():
        raise SignnavError(f"{path}: checkpoint format version must be an integer, got {version!r}")
    if int(version) > FORMAT_VERSION:
        raise SignnavError(
            f"{path}: checkpoint format version {version} is newer than this signnav's ({FORMAT_VERSION}); "
            "upgrade signnav"
        )
    ends = [t["data_offsets"][1] for k, t in header.items() if k != "__metadata__" and isinstance(t, dict)]
    expected = 8 + header_size + max(ends, default=0)
    if len(data) < expected:
        raise SignnavError(f"{path}: truncated checkpoint ({len(data)} of {expected} bytes)")
    return metadata


def _check_weights(path: Path, model: StartModel, tensors: dict) -> None:
    expected = model.state_dict()
    missing = sorted(set(expected) - set(tensors))
    if missing:
        raise SignnavError(f"{path}: weights do not fit the config: tensor {missing[0]} is missing")
    unexpected = sorted(set(tensors) - set(expected))
    if unexpected:
        raise SignnavError(f"{path}: weights do not fit the config: unexpected tensor {unexpected[0]}")
    for name, tensor in tensors.items():
        if tensor.shape != expected[name].shape:
            raise SignnavError(
                f"{path}: weights do not fit the config: tensor {name} has shape {tuple(tensor.shape)}, "
                f"the config's is {tuple(expected[name].shape)}"
            )
