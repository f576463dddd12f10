"""Egocentric videos of an episode: RGB with the hint box, depth, the hint crop, and a top-down map with the
path so far, side by side, written as ``.mp4`` (imageio-ffmpeg) or ``.gif``.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import matplotlib
import numpy as np
from PIL import Image, ImageDraw

from signnav.errors import SignnavError
from signnav.viz.maps import TopDown, route_panel

VIDEO_SUFFIXES = (".mp4", ".gif")
PANEL_PX = 256


def depth_image(depth: np.ndarray, max_depth: float) -> np.ndarray:
    """Depth (H, W) as an RGB picture (near bright, far dark, by matplotlib's "magma")."""
    lut = (matplotlib.colormaps["magma"](np.linspace(1.0, 0.0, 256))[:, :3] * 255).astype(np.uint8)
    index = np.clip(depth / max_depth * 255.0, 0, 255).astype(np.uint8)
    return lut[index]


def compose_frame(
    rgb: np.ndarray,
    depth: np.ndarray,
    max_depth: float,
    hint_box: np.ndarray | None,
    hint_crop: np.ndarray | None,
    top: TopDown,
    reference: np.ndarray,
    path: np.ndarray,
    pose: np.ndarray,
    goal: np.ndarray,
    caption: str = "",
) -> np.ndarray:
    """One video frame: RGB (hint box in red, hint crop inset), depth, and the map with the path so far."""
    scale = PANEL_PX / rgb.shape[1]
    size = (PANEL_PX, int(round(rgb.shape[0] * scale)))
    view = Image.fromarray(rgb).resize(size, Image.NEAREST)
    draw = ImageDraw.Draw(view)
    if hint_box is not None:
        x0, y0, x1, y1 = (float(v) * scale for v in hint_box)
        draw.rectangle([x0, y0, x1, y1], outline=(255, 0, 0), width=2)
    if hint_crop is not None:
        inset = Image.fromarray(hint_crop).resize((64, 64), Image.NEAREST)
        view.paste(inset, (size[0] - 66, 2))
        draw.rectangle([size[0] - 67, 1, size[0] - 1, 67], outline=(255, 0, 0))
    depth_view = Image.fromarray(depth_image(depth, max_depth)).resize(size, Image.NEAREST)
    map_view = route_panel(top, reference, path, goal, size[1], pose=pose)
    canvas = Image.new("RGB", (size[0] * 2 + map_view.width, size[1] + 18), (20, 20, 20))
    canvas.paste(view, (0, 0))
    canvas.paste(depth_view, (size[0], 0))
    canvas.paste(map_view, (2 * size[0], 0))
    if caption:
        ImageDraw.Draw(canvas).text((4, size[1] + 3), caption, fill=(230, 230, 230))
    out = np.asarray(canvas)
    # Even sizes for H.264.
    return np.ascontiguousarray(out[: out.shape[0] // 2 * 2, : out.shape[1] // 2 * 2])


def write_video(frames: list[np.ndarray], path: str | os.PathLike[str], fps: int = 8) -> Path:
    """Write frames (H, W, 3) uint8 as ``.mp4`` or ``.gif``, atomically (a temporary file, then renamed)."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in VIDEO_SUFFIXES:
        raise SignnavError(f"{path}: the video must end in {' or '.join(VIDEO_SUFFIXES)}")
    if not frames:
        raise SignnavError("no frames to write")
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}.", suffix=suffix)
    os.close(fd)
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)
    try:
        if suffix == ".gif":
            images = [Image.fromarray(f) for f in frames]
            images[0].save(
                tmp, save_all=True, append_images=images[1:], duration=int(1000 / fps), loop=0, optimize=False
            )
        else:
            _ffmpeg(frames, tmp, fps)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def _ffmpeg(frames: list[np.ndarray], path: str, fps: int) -> None:
    import imageio.v2 as imageio

    with imageio.get_writer(
        path, format="FFMPEG", mode="I", fps=fps, codec="libx264", quality=8, macro_block_size=2
    ) as writer:
        for frame in frames:
            writer.append_data(frame)
