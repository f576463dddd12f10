"""START's parts: the CNN encoders, the hint encoders, multi-head attention and the two transformer blocks.

Shapes use N for a batch of frames (the model flattens (B, T) into N), L for tokens, D for the hidden size.
"""

from __future__ import annotations

import math
from pathlib import Path

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from signnav.errors import SignnavError

IMAGENET_MEAN = (0.485, 0.456, 0.406)
IMAGENET_STD = (0.229, 0.224, 0.225)


def _groups(channels: int) -> int:
    return math.gcd(8, channels)


class ConvEncoder(nn.Module):
    """Stride-2 3 x 3 convolutions: (N, C_in, H, W) -> (N, channels[-1], H / 2^n, W / 2^n).

    Every convolution but the last is followed by a group norm and a GELU; the last is linear, so that the
    RGB and depth features are summed before any non-linearity (the fusion LayerNorm(v_r + v_d)).
    """

    def __init__(self, in_channels: int, channels: tuple[int, ...]) -> None:
        super().__init__()
        layers: list[nn.Module] = []
        for i, out_channels in enumerate(channels):
            last = i == len(channels) - 1
            layers.append(nn.Conv2d(in_channels, out_channels, 3, stride=2, padding=1, bias=last))
            if not last:
                layers += [nn.GroupNorm(_groups(out_channels), out_channels), nn.GELU()]
            in_channels = out_channels
        self.layers = nn.Sequential(*layers)

    def forward(self, x: Tensor) -> Tensor:
        return self.layers(x)


class LightHintEncoder(nn.Module):
    """A small CNN for the hint crop (not the paper's ResNet-50): (N, 3, c, c) in [0, 1] ->
    (N, channels[-1])."""

    def __init__(self, channels: tuple[int, ...]) -> None:
        super().__init__()
        self.cnn = ConvEncoder(3, channels)

    def forward(self, hint: Tensor) -> Tensor:
        return self.cnn(hint - 0.5).mean(dim=(2, 3))


class ResNet50HintEncoder(nn.Module):
    """torchvision's ResNet-50 up to its global pool: (N, 3, c, c) in [0, 1] -> (N, 2048),
    ImageNet-normalised.

    ``frozen`` keeps its weights fixed and its batch norms in eval mode, whatever ``train()`` is called with.
    """

    def __init__(self, frozen: bool = False) -> None:
        super().__init__()
        from torchvision.models import resnet50

        self.net = resnet50(weights=None)
        self.net.fc = nn.Identity()
        self.frozen = frozen
        self.register_buffer("mean", torch.tensor(IMAGENET_MEAN).view(1, 3, 1, 1), persistent=False)
        self.register_buffer("std", torch.tensor(IMAGENET_STD).view(1, 3, 1, 1), persistent=False)
        if frozen:
            self.net.requires_grad_(False)
            self.net.eval()

    def train(self, mode: bool = True) -> ResNet50HintEncoder:
        super().train(mode)
        if self.frozen:
            self.net.eval()
        return self

    def forward(self, hint: Tensor) -> Tensor:
        x = (hint - self.mean) / self.std
        if self.frozen:
            with torch.no_grad():
                return self.net(x)
        return self.net(x)

    def load_imagenet_weights(self, path: str | Path) -> None:
        """Load a torchvision ResNet-50 state dict (``.pth``/``.pt`` or ``.safetensors``; its ``fc`` is
        dropped); SignnavError when the file is missing, unreadable or not ResNet-50's."""
        state = _read_state_dict(Path(path))
        state = {k: v for k, v in state.items() if not k.startswith("fc.")}
        expected = self.net.state_dict()
        missing = sorted(set(expected) - set(state))
        unexpected = sorted(set(state) - set(expected))
        if missing or unexpected:
            names = ", ".join((missing + unexpected)[:3])
            raise SignnavError(
                f"{path}: not ResNet-50 weights ({len(missing)} tensors missing, "
                f"{len(unexpected)} unexpected: {names})"
            )
        for name, tensor in state.items():
            if tensor.shape != expected[name].shape:
                raise SignnavError(
                    f"{path}: not ResNet-50 weights: {name} has shape {tuple(tensor.shape)}, "
                    f"ResNet-50's is {tuple(expected[name].shape)}"
                )
        self.net.load_state_dict(state)


def _read_state_dict(path: Path) -> dict[str, Tensor]:
    if not path.is_file():
        raise SignnavError(f"{path}: no such hint weights file")
    try:
        if path.suffix == ".safetensors":
            from safetensors.torch import load_file

            state = load_file(str(path))
        else:
            state = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as error:  # torch and safetensors raise many kinds for a bad file
        raise SignnavError(f"{path}: cannot read hint weights ({type(error).__name__})") from None
    if isinstance(state, dict) and isinstance(state.get("state_dict"), dict):
        state = state["state_dict"]
    if not isinstance(state, dict) or not all(isinstance(v, Tensor) for v in state.values()):
        raise SignnavError(f"{path}: hint weights must be a state dict of tensors")
    return state


class Attention(nn.Module):
    """Multi-head self-attention: (N, L, D) -> (N, L, D), and optionally the weights (N, heads, L, L)."""

    def __init__(self, dim: int, heads: int, dropout: float) -> None:
        super().__init__()
        self.heads, self.dropout = heads, dropout
        self.qkv = nn.Linear(dim, 3 * dim)
        self.proj = nn.Linear(dim, dim)

    def forward(
        self, x: Tensor, key_mask: Tensor | None = None, need_weights: bool = False
    ) -> tuple[Tensor, Tensor | None]:
        """``key_mask`` (N, 1, 1, L) bool: True where a key may be attended to."""
        n, length, dim = x.shape
        q, k, v = self.qkv(x).view(n, length, 3, self.heads, dim // self.heads).permute(2, 0, 3, 1, 4)
        if need_weights:  # the explicit path, for the attention figure
            scores = (q @ k.transpose(-2, -1)) / math.sqrt(q.shape[-1])  # (N, heads, L, L)
            if key_mask is not None:
                scores = scores.masked_fill(~key_mask, float("-inf"))
            weights = scores.softmax(dim=-1)
            y = weights @ v
        else:
            weights = None
            drop = self.dropout if self.training else 0.0
            y = F.scaled_dot_product_attention(q, k, v, attn_mask=key_mask, dropout_p=drop)
        y = y.transpose(1, 2).reshape(n, length, dim)  # (N, L, D)
        return self.proj(y), weights


class FeedForward(nn.Sequential):
    def __init__(self, dim: int, ratio: int, dropout: float) -> None:
        super().__init__(
            nn.Linear(dim, ratio * dim), nn.GELU(), nn.Linear(ratio * dim, dim), nn.Dropout(dropout)
        )


class SpatialBlock(nn.Module):
    """A ViT block (pre-layer-norm): x + MSA(LN(x)), then + FFN(LN(.))."""

    def __init__(self, dim: int, heads: int, ratio: int, dropout: float) -> None:
        super().__init__()
        self.norm1, self.norm2 = nn.LayerNorm(dim), nn.LayerNorm(dim)
        self.attn = Attention(dim, heads, dropout)
        self.ffn = FeedForward(dim, ratio, dropout)
        self.drop = nn.Dropout(dropout)

    def forward(self, x: Tensor, need_weights: bool = False) -> tuple[Tensor, Tensor | None]:
        h, weights = self.attn(self.norm1(x), need_weights=need_weights)
        x = x + self.drop(h)
        return x + self.ffn(self.norm2(x)), weights


class TemporalBlock(nn.Module):
    """A BERT block (post-layer-norm, the paper's eqs. 9-11): H' = LN(MSA(X) + X), X = LN(H' + FFN(H'))."""

    def __init__(self, dim: int, heads: int, ratio: int, dropout: float) -> None:
        super().__init__()
        self.norm1, self.norm2 = nn.LayerNorm(dim), nn.LayerNorm(dim)
        self.attn = Attention(dim, heads, dropout)
        self.ffn = FeedForward(dim, ratio, dropout)
        self.drop = nn.Dropout(dropout)

    def forward(self, x: Tensor, key_mask: Tensor) -> Tensor:
        h, _ = self.attn(x, key_mask=key_mask)
        x = self.norm1(x + self.drop(h))
        return self.norm2(x + self.ffn(x))


class NormedProjection(nn.Sequential):
    """LayerNorm(x W): (..., in_features) -> (..., D), the form of every term of the hint and state
    embeddings."""

    def __init__(self, in_features: int, dim: int) -> None:
        super().__init__(nn.Linear(in_features, dim), nn.LayerNorm(dim))
