"""The environment's hint options and noise profiles, on the session's tiny dataset: what a user who turns
them sees in the observations and the motion."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from signnav.env.config import sim_config
from signnav.env.signnav_env import SignNavEnv
from signnav.errors import SignnavError
from signnav.geometry import Action
from signnav.sim.noise import NOISE_PROFILES

SPLIT = "val_unseen"


def _arrow(env: SignNavEnv) -> str | None:
    """The arrow class of the hint the agent is shown now, or None."""
    hint = env.sim.frame()[2]
    return env.sim.assets.scene.sign_faces[hint.face].rows[hint.row].arrow if hint.visible else None


def _walk_the_oracle(env: SignNavEnv, index: int) -> list[str | None]:
    """The arrow of the hint at every frame of the oracle's run through episode ``index``; it must succeed."""
    _, info = env.reset(options={"episode_index": index})
    arrows = [_arrow(env)]
    while True:
        _, _, terminated, truncated, info = env.step(info["oracle_action"])
        arrows.append(_arrow(env))
        if terminated or truncated:
            assert info["success"] is True
            return arrows


def test_without_the_arrival_hint_no_run_ends_on_the_arrival_mark(tiny_dataset: Path) -> None:
    with_mark, without = (
        SignNavEnv(tiny_dataset, split=SPLIT),
        SignNavEnv(tiny_dataset, split=SPLIT, arrival_hint=False),
    )
    shown, ends = 0, 0
    for index in range(6):
        arrows = _walk_the_oracle(with_mark, index)
        shown += "arrival" in arrows[-5:]  # the last steps before and at STOP
        assert "arrival" not in _walk_the_oracle(without, index)
        ends += 1
    assert ends == 6 and shown >= 3  # with it, most runs end looking at their goal's mark


def test_an_observation_crop_is_the_resized_box_of_the_rgb(tiny_dataset: Path) -> None:
    env = SignNavEnv(tiny_dataset, split=SPLIT, crop_from="observation")
    checked = 0
    for index in range(4):
        obs, info = env.reset(options={"episode_index": index})
        while checked < 10:
            if obs["hint_visible"]:
                box = obs["hint_box"][:4].astype(np.float64) * 128
                size = box[2:] - box[:2]
                window = (*np.maximum(box[:2] - 0.1 * size, 0), *np.minimum(box[2:] + 0.1 * size, 128))
                region = Image.fromarray(obs["rgb"]).resize((64, 64), Image.Resampling.BILINEAR, box=window)
                assert np.abs(obs["hint"].astype(np.int16) - np.asarray(region)).max() <= 2
                checked += 1
            obs, _, terminated, truncated, info = env.step(info["oracle_action"])
            if terminated or truncated:
                break
    assert checked >= 5


def _run(env: SignNavEnv, seed: int, index: int, actions: list[int]) -> tuple[list[dict], np.ndarray]:
    obs, info = env.reset(seed=seed, options={"episode_index": index})
    observations, positions = [obs], [np.r_[info["position"][:2], info["heading"]]]
    for action in actions:
        obs, _, _, _, info = env.step(action)
        observations.append(obs)
        positions.append(np.r_[info["position"][:2], info["heading"]])
    return observations, np.array(positions)


def _signed_start(data: Path, count: int) -> tuple[int, list[int]]:
    """(index, the oracle's first ``count`` actions, STOP turned to TURN_LEFT) of the first episode whose
    clean run shows a hint in at least five of them."""
    env = SignNavEnv(data, split=SPLIT)
    for index in range(len(env.episode_list)):
        obs, info = env.reset(options={"episode_index": index})
        actions, seen = [], 0
        for _ in range(count):
            actions.append(
                info["oracle_action"] if info["oracle_action"] != Action.STOP else Action.TURN_LEFT
            )
            obs, _, _, _, info = env.step(actions[-1])
            seen += obs["hint_visible"]
        if seen >= 5:
            return index, actions
    raise AssertionError("no episode of the tiny dataset shows five hints")


@pytest.mark.parametrize("name", ["realistic", "harsh"])
def test_a_noise_profile_moves_and_sees_as_it_says_and_a_seed_repeats_it(
    tiny_dataset: Path, name: str
) -> None:
    profile = NOISE_PROFILES[name]
    index, actions = _signed_start(tiny_dataset, 40)
    clean_obs, clean_path = _run(SignNavEnv(tiny_dataset, split=SPLIT, noise="clean"), 3, index, actions)
    noisy = SignNavEnv(tiny_dataset, split=SPLIT, noise=name)
    assert noisy.config == sim_config(noise=name)
    obs, path = _run(noisy, 3, index, actions)
    again_obs, again_path = _run(SignNavEnv(tiny_dataset, split=SPLIT, noise=name), 3, index, actions)
    assert np.array_equal(path, again_path)  # the same seed, the same noise
    for a, b in zip(obs, again_obs, strict=True):
        for key in a:
            assert np.array_equal(np.asarray(a[key]), np.asarray(b[key])), key
    other_path = _run(noisy, 4, index, actions)[1]
    assert not np.array_equal(other_path, path)
    # Actuation: the same actions take the agent elsewhere.
    assert not np.allclose(path, clean_path)
    # Depth: at the start (the same pose) the depth is the clean depth times noise of the profile's deviation.
    clean_depth, depth = clean_obs[0]["depth"][..., 0], obs[0]["depth"][..., 0]
    near = clean_depth < 0.5 * noisy.config.camera.max_depth
    ratio = depth[near] / clean_depth[near]
    assert np.std(ratio) == pytest.approx(profile.depth_noise, rel=0.1)
    assert np.array_equal(obs[0]["rgb"], clean_obs[0]["rgb"])  # RGB has no noise
    # Hints: misses and jitter change what is shown; never a box outside the image.
    clean_seen = sum(o["hint_visible"] for o in clean_obs)
    seen = sum(o["hint_visible"] for o in obs)
    assert seen != clean_seen or any(
        not np.array_equal(a["hint_box"], b["hint_box"]) for a, b in zip(obs, clean_obs, strict=True)
    )
    assert all(((o["hint_box"] >= 0) & (o["hint_box"] <= 1)).all() for o in obs)


def test_a_profile_and_its_numbers_together_are_refused() -> None:
    with pytest.raises(SignnavError, match="not both"):
        sim_config(noise="realistic", miss_rate=0.2)
    with pytest.raises(SignnavError, match="profiles are clean, realistic, harsh"):
        sim_config(noise="bogus")
