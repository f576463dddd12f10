"""Which glyphs are read at each minimum glyph height on the sensor (``HintConfig.min_sensor_pixels``), as
JSON.

Usage: python benchmarks/hint_reading.py --data /work/ref/lsi --split val_seen --episodes 100

Follows the oracle through N episodes spread evenly over the split, with the height rule switched off
(``min_sensor_pixels=0``). At every frame the hint is the visible glyph that looks tallest, so a frame has a
hint at threshold t exactly when that glyph is at least t sensor pixels tall. Prints, per threshold: frames
with a hint, distinct glyphs read (episode, face, row), and both as a share of the figures at the rule that
``min_sensor_pixels`` replaced (3 pixels of the 128 px image: 30 pixels of the 1280 px sensor); and the
distribution of the read glyphs' heights in the 128 px image.
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from signnav.env.signnav_env import SignNavEnv
from signnav.episodes.format import spread_evenly

OLD_RULE_IMAGE_PX = 3.0  # HintConfig.min_pixels before the sensor: 3 pixels of the agent's image
THRESHOLDS = (20.0, 24.0, 28.0, 30.0, 32.0, 36.0, 40.0, 48.0)


def tallest_reads(
    data: str, split: str, episodes: int, sensor_width_px: int
) -> list[tuple[int, int, int, float]]:
    """(episode id, face, row, glyph height in sensor pixels) of the hint at every frame that has one, with
    the oracle driving."""
    env = SignNavEnv(data, split=split, min_sensor_pixels=0.0, sensor_width_px=sensor_width_px)
    ids = [e.episode_id for e in env.episode_list]
    picked = spread_evenly(ids, episodes)
    camera = env.config.camera
    scale = sensor_width_px / camera.width
    reads = []
    for episode_id in picked:
        obs, info = env.reset(seed=0, options={"episode_id": episode_id})
        done = False
        while not done:
            hint = env.sim.frame()[2]
            if hint.visible:
                corners = env.sim.assets.hints.glyph_corners(hint.face, hint.row)
                _, v, _ = camera.project(env.sim.pose_array(), corners)
                reads.append((episode_id, hint.face, hint.row, float(v.max() - v.min()) * scale))
            obs, _, terminated, truncated, info = env.step(info["oracle_action"])
            done = terminated or truncated
    return reads


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", default="runs/lsi")
    parser.add_argument("--split", default="val_seen")
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--sensor-width", type=int, default=1280)
    args = parser.parse_args()
    reads = tallest_reads(args.data, args.split, args.episodes, args.sensor_width)
    heights = np.array([r[3] for r in reads])
    old = OLD_RULE_IMAGE_PX * args.sensor_width / 128

    def counts(threshold: float) -> tuple[int, int]:
        kept = [r for r in reads if r[3] >= threshold]
        return len(kept), len({r[:3] for r in kept})

    old_frames, old_glyphs = counts(old)
    table = {}
    for threshold in sorted({*THRESHOLDS, old}):
        frames, glyphs = counts(threshold)
        table[f"{threshold:g}"] = {
            "frames": frames,
            "glyphs": glyphs,
            "frames_vs_old": round(frames / old_frames, 3),
            "glyphs_vs_old": round(glyphs / old_glyphs, 3),
            "reading_distance_m_of_a_0.25_m_glyph": round(0.25 * args.sensor_width / 2 / threshold, 2),
        }
    image_px = heights[heights >= old] / (args.sensor_width / 128)
    print(
        json.dumps(
            {
                "data": args.data,
                "split": args.split,
                "episodes": args.episodes,
                "sensor_width_px": args.sensor_width,
                "old_rule_sensor_px": old,
                "by_min_sensor_pixels": table,
                "read_glyph_height_in_128px_image": {
                    "median": round(float(np.median(image_px)), 2),
                    "p10": round(float(np.percentile(image_px, 10)), 2),
                    "p90": round(float(np.percentile(image_px, 90)), 2),
                },
            },
            indent=1,
        )
    )


if __name__ == "__main__":
    main()
