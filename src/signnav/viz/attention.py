"""START's attention figure: where the hint token looks in the image (the last spatial layer's attention over
the patches), drawn over the RGB frames with the hint box. It draws what it is given and runs nothing."""

from __future__ import annotations

import io
from collections.abc import Sequence

import matplotlib
import numpy as np
from PIL import Image, ImageDraw

PANEL_PX = 224


def attention_overlay(rgb: np.ndarray, weights: np.ndarray, box: Sequence[float] | None = None) -> np.ndarray:
    """``rgb`` (H, W, 3) uint8 with ``weights`` (rows, cols), the attention over the patch grid, as a heat map
    (scaled to its maximum, "inferno") blended over it, the hint box in cyan;
    (PANEL_PX, PANEL_PX * W / H, 3)."""
    weights = np.asarray(weights, dtype=np.float64)
    if weights.ndim != 2:
        raise ValueError(f"weights must be (rows, cols), got shape {weights.shape}")
    height, width = rgb.shape[:2]
    scale = PANEL_PX / height
    size = (int(round(width * scale)), PANEL_PX)
    heat = weights / weights.max() if weights.max() > 0 else weights
    lut = (matplotlib.colormaps["inferno"](np.linspace(0.0, 1.0, 256))[:, :3] * 255).astype(np.uint8)
    coloured = Image.fromarray(lut[np.clip(heat * 255, 0, 255).astype(np.uint8)]).resize(size, Image.BILINEAR)
    base = Image.fromarray(rgb).resize(size, Image.BILINEAR)
    picture = Image.blend(base, coloured, 0.5)
    if box is not None:
        x0, y0, x1, y1 = (float(v) * scale for v in box)
        ImageDraw.Draw(picture).rectangle([x0, y0, x1, y1], outline=(0, 255, 255), width=2)
    return np.asarray(picture)


def attention_sheet(panels: Sequence[np.ndarray], captions: Sequence[str], columns: int = 3) -> bytes:
    """Panels in a grid, each with its caption above it: a PNG's bytes."""
    if not panels:
        raise ValueError("no panels to draw")
    height, width = panels[0].shape[:2]
    rows = (len(panels) + columns - 1) // columns
    sheet = Image.new("RGB", (columns * width, rows * (height + 16)), (255, 255, 255))
    draw = ImageDraw.Draw(sheet)
    for i, (panel, caption) in enumerate(zip(panels, captions, strict=True)):
        x, y = (i % columns) * width, (i // columns) * (height + 16)
        sheet.paste(Image.fromarray(panel), (x, y + 16))
        draw.text((x + 3, y + 2), caption, fill=(0, 0, 0))
    buffer = io.BytesIO()
    sheet.save(buffer, format="PNG")
    return buffer.getvalue()
