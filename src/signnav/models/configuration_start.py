"""START's configuration: the sizes of its encoders and transformers, its ablation switches, and the presets.

    config = start_config("small")                       # trains on a 2-core CPU
    config = start_config("paper", history_length=16)    # the paper's sizes (section V), k changed
    config = StartConfig.from_dict(json.load(f))         # unknown fields are an error

A frame of ``image_height x image_width`` pixels goes through ``len(cnn_channels)`` stride-2 convolutions to a
grid of cells ``2 ** len(cnn_channels)`` pixels wide; the spatial-aware transformer's patches are
``patch_cells x patch_cells`` cells, ``patch_px`` pixels (the paper's ViT-B/32: 32 px).
"""

from __future__ import annotations

import dataclasses
import types
import typing
from dataclasses import dataclass
from typing import Any, Literal

MODALITIES = ("rgbd", "rgb", "depth")
HINT_ENCODERS = ("resnet50", "light")
RESNET50_FEATURES = 2048


@dataclass(frozen=True)
class StartConfig:
    """What a START model is (defaults: the ``small`` preset).

    Attributes:
        image_height: height of the RGB and depth frames, pixels.
        image_width: width of the RGB and depth frames, pixels.
        modalities: which frames the observation encoder sees: "rgbd" (the paper's model), "rgb" or "depth"
            (its Table V; the hint crop is RGB in all three).
        max_depth: depth frames are divided by this (metres) and clipped to [0, 1]; the env's ``max_depth``.
        cnn_channels: output channels of the RGB and depth encoders' stride-2 3 x 3 convolutions, in order;
            the last is the fused grid's channel count.
        patch_cells: side of a spatial-transformer patch, in cells of the fused grid.
        hidden_size: width D of both transformers, the hint embedding and the states.
        spatial_depth: blocks of the spatial-aware transformer (pre-layer-norm, as ViT).
        spatial_heads: its attention heads.
        temporal_depth: blocks of the temporal-aware transformer (post-layer-norm, as BERT).
        temporal_heads: its attention heads.
        mlp_ratio: both transformers' feed-forward width, in multiples of hidden_size.
        history_length: k, the states the temporal transformer sees at a step: the current one and the k - 1
            before it (the paper does not give k).
        hint_encoder: "resnet50" (torchvision's, 2,048 features, as the paper) or "light" (a small CNN of
            stride-2 convolutions with ``hint_channels``, then global average pooling; not the paper's).
        hint_channels: the light hint CNN's channels; unused by "resnet50".
        hint_size: side of the square hint crop, pixels (the env's ``crop_size``).
        hint_weights: a local file of ImageNet ResNet-50 weights (a torchvision state dict, ``.pth`` or
            ``.safetensors``) loaded when the model is built; None leaves them random. Nothing is downloaded.
        freeze_hint_encoder: keep the hint encoder's weights fixed (and its batch norms in eval mode), as a
            pretrained feature extractor; sensible only with ``hint_weights``.
        use_spatial: False drops the spatial-aware transformer (the paper's Table III, row 1): the state is
            built from the fused grid's average and the hint embedding.
        use_temporal: False drops the temporal-aware transformer and the action embedding (row 2): the action
            comes from the current state alone.
        use_prev_action: False drops the action term onehot(a_{i-1}) W_a from every state (not in the paper),
            so the temporal transformer sees past views and hints but not the actions taken. The default
            expert's next action is predictable from its own last 8 actions alone at 74 % of lsi train steps
            (a lookup table of those 8, no images), so a model fed its past actions can learn the expert's
            rhythm in their place, and then repeat its own mistakes in closed loop (the copycat problem of
            imitation with action history, "causal confusion"). Unused without the temporal transformer.
        hint_memory: add to every state a memory of the last hint seen (not in the paper): the hint
            embedding of the latest step, up to this one, at which a hint was in view, with what the agent
            has done since (its net turns, modulo a full circle, and its forward steps, up to 63), read from
            the actions taken. A history of k states forgets a sign k steps after it leaves the view; the
            ``small`` START's lost episodes mostly began long after the last sign had (a median of 60 steps
            in its failed STOPs, benchmarks/README.md). The term is scaled by a learnt per-channel factor
            that starts at zero, so a checkpoint given the memory (``reconfigure_checkpoint(...,
            new_weights=True)``) computes what it did until training moves the factor.
        dropout: dropout in both transformers (the paper does not give it).
    """

    image_height: int = 96
    image_width: int = 96
    modalities: Literal["rgbd", "rgb", "depth"] = "rgbd"
    max_depth: float = 10.0
    cnn_channels: tuple[int, ...] = (16, 32, 64)
    patch_cells: int = 2
    hidden_size: int = 128
    spatial_depth: int = 3
    spatial_heads: int = 4
    temporal_depth: int = 2
    temporal_heads: int = 4
    mlp_ratio: int = 4
    history_length: int = 8
    hint_encoder: Literal["resnet50", "light"] = "light"
    hint_channels: tuple[int, ...] = (16, 32, 64, 128)
    hint_size: int = 64
    hint_weights: str | None = None
    freeze_hint_encoder: bool = False
    use_spatial: bool = True
    use_temporal: bool = True
    use_prev_action: bool = True
    hint_memory: bool = False
    dropout: float = 0.0

    def __post_init__(self) -> None:
        _check_types(self)
        _check_ranges(self)

    @property
    def cell_px(self) -> int:
        """Side of one cell of the fused grid, pixels."""
        return 2 ** len(self.cnn_channels)

    @property
    def patch_px(self) -> int:
        """Side of one spatial-transformer patch, pixels."""
        return self.cell_px * self.patch_cells

    @property
    def patch_grid(self) -> tuple[int, int]:
        """(rows, columns) of spatial-transformer patches."""
        return self.image_height // self.patch_px, self.image_width // self.patch_px

    @property
    def hint_features(self) -> int:
        """Length of the hint encoder's feature f_h."""
        return RESNET50_FEATURES if self.hint_encoder == "resnet50" else self.hint_channels[-1]

    def to_dict(self) -> dict[str, Any]:
        """The config as JSON-ready values (tuples become lists)."""
        return {f.name: _jsonable(getattr(self, f.name)) for f in dataclasses.fields(self)}

    @classmethod
    def from_dict(cls, values: typing.Mapping[str, Any]) -> StartConfig:
        """The config from ``to_dict``'s output; ValueError naming any unknown field or bad value."""
        if not isinstance(values, typing.Mapping):
            raise ValueError(f"StartConfig.from_dict needs a mapping, got {type(values).__name__}")
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(values) - known)
        if unknown:
            raise ValueError(f"StartConfig has no field(s) {', '.join(map(str, unknown))}")
        return cls(**{k: tuple(v) if isinstance(v, list) else v for k, v in values.items()})


def _jsonable(value: Any) -> Any:
    return list(value) if isinstance(value, tuple) else value


def _type_ok(value: Any, annotation: Any) -> bool:
    origin, args = typing.get_origin(annotation), typing.get_args(annotation)
    if origin is Literal:
        return value in args
    if origin in (typing.Union, types.UnionType):
        return any(_type_ok(value, a) for a in args)
    if origin is tuple:
        return isinstance(value, tuple) and all(_type_ok(v, args[0]) for v in value)
    if annotation is type(None):
        return value is None
    if annotation is bool:
        return isinstance(value, bool)
    if annotation is int:
        return isinstance(value, int) and not isinstance(value, bool)
    if annotation is float:
        return isinstance(value, (int, float)) and not isinstance(value, bool)
    return isinstance(value, annotation)


def _check_types(config: StartConfig) -> None:
    hints = typing.get_type_hints(StartConfig)
    for field in dataclasses.fields(config):
        value = getattr(config, field.name)
        if not _type_ok(value, hints[field.name]):
            allowed = typing.get_args(hints[field.name])
            expected = f"one of {allowed}" if typing.get_origin(hints[field.name]) is Literal else field.type
            raise ValueError(f"StartConfig.{field.name} must be {expected}, got {value!r}")


def _in_range(config: StartConfig, name: str, low: float, high: float) -> None:
    value = getattr(config, name)
    if not low <= value <= high:
        raise ValueError(f"StartConfig.{name} must be in [{low}, {high}], got {value!r}")


def _check_ranges(config: StartConfig) -> None:
    for name in ("image_height", "image_width"):
        _in_range(config, name, 8, 2048)
    for name in ("spatial_depth", "temporal_depth"):
        _in_range(config, name, 1, 48)
    for name in ("spatial_heads", "temporal_heads", "patch_cells", "mlp_ratio"):
        _in_range(config, name, 1, 64)
    _in_range(config, "hidden_size", 8, 8192)
    _in_range(config, "history_length", 1, 1024)
    _in_range(config, "hint_size", 8, 512)
    _in_range(config, "max_depth", 0.1, 1000.0)
    _in_range(config, "dropout", 0.0, 0.9)
    for name in ("cnn_channels", "hint_channels"):
        channels = getattr(config, name)
        if any(not 1 <= c <= 4096 for c in channels) or len(channels) > 7:
            raise ValueError(
                f"StartConfig.{name} must be at most 7 channel counts in [1, 4096], got {channels}"
            )
    if not config.cnn_channels:
        raise ValueError("StartConfig.cnn_channels must not be empty")
    if config.hint_encoder == "light" and not config.hint_channels:
        raise ValueError('StartConfig.hint_channels must not be empty when hint_encoder is "light"')
    if config.hint_weights is not None and config.hint_encoder != "resnet50":
        raise ValueError('StartConfig.hint_weights needs hint_encoder "resnet50"')
    for heads in ("spatial_heads", "temporal_heads"):
        if config.hidden_size % getattr(config, heads):
            raise ValueError(
                f"StartConfig.hidden_size ({config.hidden_size}) must be divisible by {heads} "
                f"({getattr(config, heads)})"
            )
    unit = config.patch_px if config.use_spatial else config.cell_px
    for name in ("image_height", "image_width"):
        if getattr(config, name) % unit:
            what = "patch_px" if config.use_spatial else "cell_px"
            raise ValueError(
                f"StartConfig.{name} ({getattr(config, name)}) must be a multiple of {what} ({unit})"
            )


PRESETS: dict[str, StartConfig] = {
    # Trains on a 2-core CPU: 96 x 96 frames, a 3-convolution stem (12 x 12 grid of 8-px cells), 6 x 6 patches
    # of 16 px, D = 128, 3 spatial and 2 temporal blocks, a light hint CNN instead of ResNet-50.
    "small": StartConfig(),
    # Section V: ViT-B/32-style patches (7 x 7 patches of 32 px on 224 x 224), D = 768, depth 6 and 6 heads in
    # both transformers, ResNet-50 hint features; the CNN stem and k are ours (the paper does not give them).
    "paper": StartConfig(
        image_height=224,
        image_width=224,
        cnn_channels=(32, 64, 128),
        patch_cells=4,
        hidden_size=768,
        spatial_depth=6,
        spatial_heads=6,
        temporal_depth=6,
        temporal_heads=6,
        history_length=8,
        hint_encoder="resnet50",
    ),
}


def start_config(preset: str = "small", **overrides: Any) -> StartConfig:
    """A preset's config with some fields changed; ValueError naming an unknown preset or field."""
    if preset not in PRESETS:
        raise ValueError(f"unknown START preset {preset!r}; choose from {', '.join(PRESETS)}")
    return StartConfig.from_dict({**PRESETS[preset].to_dict(), **overrides})
