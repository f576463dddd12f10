"""``SignNav-v0`` and its batched form, on the session's tiny dataset: what a Gymnasium user relies on."""

from __future__ import annotations

import math
import shutil
import warnings
from pathlib import Path

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import signnav  # noqa: F401  (registers SignNav-v0)
from signnav.env.signnav_env import SignNavEnv
from signnav.env.vector import BatchedSignNavEnv
from signnav.errors import SignnavError
from signnav.geometry import Action

SPLIT = "val_unseen"
INFO_KEYS = {
    "position",
    "heading",
    "goal_position",
    "distance_to_goal",
    "oracle_action",
    "collided",
    "episode_id",
    "scene_id",
}
OBSERVATION = {
    "rgb": ((128, 128, 3), np.uint8),
    "depth": ((128, 128, 1), np.float32),
    "hint": ((64, 64, 3), np.uint8),
    "hint_box": ((5,), np.float32),
}


def _make(data: Path, **kwargs) -> SignNavEnv:
    return gymnasium.make("SignNav-v0", data=data, split=kwargs.pop("split", SPLIT), **kwargs).unwrapped


def _assert_same(a: dict, b: dict) -> None:
    assert a.keys() == b.keys()
    for key in a:
        assert np.array_equal(np.asarray(a[key]), np.asarray(b[key])), key


def _assert_observation(obs: dict, space) -> None:
    for key, (shape, dtype) in OBSERVATION.items():
        assert obs[key].shape == shape and obs[key].dtype == dtype, key
    assert obs["hint_visible"] in (0, 1)
    assert space.contains(obs)


def _assert_info(info: dict) -> None:
    assert set(info) >= INFO_KEYS
    assert np.shape(info["position"]) == (3,) and np.shape(info["goal_position"]) == (3,)
    assert isinstance(info["heading"], float) and -math.pi <= info["heading"] <= math.pi
    assert info["distance_to_goal"] >= 0.0
    assert info["oracle_action"] in (0, 1, 2, 3)
    assert isinstance(info["collided"], bool)
    assert isinstance(info["episode_id"], int) and isinstance(info["scene_id"], str)


def test_check_env_passes(tiny_dataset: Path) -> None:
    env = _make(tiny_dataset)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env)
    assert not [str(w.message) for w in caught]


def test_observation_and_info_at_reset_and_step(tiny_dataset: Path) -> None:
    env = _make(tiny_dataset)
    obs, info = env.reset(seed=0)
    _assert_observation(obs, env.observation_space)
    _assert_info(info)
    episode = env.episode_list[0]
    assert info["episode_id"] == episode.episode_id and info["scene_id"] == episode.scene_id
    assert info["position"][:2] == pytest.approx(episode.start_position[:2])
    assert info["goal_position"] == pytest.approx(episode.goal.position)
    obs, reward, terminated, truncated, info = env.step(Action.MOVE_FORWARD)
    _assert_observation(obs, env.observation_space)
    _assert_info(info)
    assert isinstance(reward, float) and terminated is False and truncated is False


def test_same_seed_same_observations(tiny_dataset: Path) -> None:
    env, other = _make(tiny_dataset, episode_order="random"), _make(tiny_dataset, episode_order="random")
    first = [env.reset(seed=5)] + [env.step(a)[::4] for a in (1, 2, 1, 3)]
    again = [other.reset(seed=5)] + [other.step(a)[::4] for a in (1, 2, 1, 3)]
    for (obs_a, info_a), (obs_b, info_b) in zip(first, again, strict=True):
        _assert_same(obs_a, obs_b)
        assert info_a["episode_id"] == info_b["episode_id"] and info_a["position"] == pytest.approx(
            info_b["position"]
        )
    obs, _ = env.reset(seed=5)
    _assert_same(obs, first[0][0])


def test_the_episode_id_option_picks_that_episode(tiny_dataset: Path) -> None:
    env = _make(tiny_dataset)
    for episode in env.episode_list[::3]:
        _, info = env.reset(options={"episode_id": episode.episode_id})
        assert info["episode_id"] == episode.episode_id
        assert info["position"][:2] == pytest.approx(episode.start_position[:2])
        assert info["heading"] == pytest.approx(episode.start_heading)


def test_following_the_oracle_succeeds(tiny_dataset: Path) -> None:
    env = _make(tiny_dataset)
    for index in range(4):
        obs, info = env.reset(options={"episode_index": index})
        shown = []
        for _ in range(env.config.max_steps):
            action = info["oracle_action"]
            obs, _, terminated, truncated, info = env.step(action)
            shown.append(bool(obs["hint_visible"]))
            if obs["hint_visible"]:
                assert obs["hint_box"].any() and obs["hint"].any()
            else:
                assert not obs["hint_box"].any() and not obs["hint"].any()
            if terminated or truncated:
                break
        assert terminated and not truncated and action == Action.STOP
        assert info["success"] is True and info["distance_to_goal"] < 1.0
        assert any(shown)  # the way is signed: the agent saw an arrow on it
        with pytest.raises(SignnavError, match="reset"):
            env.step(Action.MOVE_FORWARD)


def test_truncated_at_max_steps(tiny_dataset: Path) -> None:
    env = _make(tiny_dataset, max_steps=5)
    env.reset(seed=0)
    for step in range(1, 6):
        _, _, terminated, truncated, info = env.step(Action.TURN_LEFT)
        assert not terminated and truncated == (step == 5)
    assert info["success"] is False
    with pytest.raises(SignnavError):
        env.step(Action.TURN_LEFT)


def test_unknown_split_names_the_splits(tiny_dataset: Path) -> None:
    with pytest.raises(SignnavError, match="unknown split 'test'.*val_unseen"):
        _make(tiny_dataset, split="test")


def test_unknown_episode_id_is_named(tiny_dataset: Path) -> None:
    env = _make(tiny_dataset)
    with pytest.raises(SignnavError, match="no episode with id 999"):
        env.reset(options={"episode_id": 999})


def test_a_folder_that_is_not_a_dataset(tmp_path: Path) -> None:
    (tmp_path / "notes.txt").write_text("not a dataset")
    with pytest.raises(SignnavError, match="not a signnav dataset"):
        _make(tmp_path)
    with pytest.raises(SignnavError, match="no such dataset folder"):
        _make(tmp_path / "missing")


def test_a_corrupt_scene_file_is_named(tiny_dataset: Path, tmp_path: Path) -> None:
    copy = tmp_path / "data"
    shutil.copytree(tiny_dataset, copy)
    env = _make(copy)
    episode = env.episode_list[0]
    broken = copy / "scenes" / f"{episode.scene_id}.json"
    broken.write_text("{ this is not json")
    with pytest.raises(SignnavError, match=f"{episode.scene_id}.json"):
        env.reset(options={"episode_id": episode.episode_id})


@pytest.mark.parametrize("action", [7, -1, "x", 1.5, None])
def test_an_action_outside_the_space_is_refused(tiny_dataset: Path, action) -> None:
    env = _make(tiny_dataset)
    env.reset(seed=0)
    with pytest.raises(SignnavError, match="action must be one of 0 STOP"):
        env.step(action)


def test_width_224_gives_224_square_images(tiny_dataset: Path) -> None:
    env = _make(tiny_dataset, width=224)
    obs, _ = env.reset(seed=0)
    assert obs["rgb"].shape == (224, 224, 3) and obs["depth"].shape == (224, 224, 1)
    assert obs["hint"].shape == (64, 64, 3)
    assert env.observation_space.contains(obs)


def test_the_mesh_renderer_sees_what_the_fast_one_does(tiny_dataset: Path) -> None:
    fast, mesh = _make(tiny_dataset), _make(tiny_dataset, renderer="mesh")
    pairs = [(fast.reset(seed=0)[0], mesh.reset(seed=0)[0])]
    pairs += [(fast.step(action)[0], mesh.step(action)[0]) for action in (1, 1, 2)]
    for obs_fast, obs_mesh in pairs:
        _assert_observation(obs_mesh, mesh.observation_space)
        depth_fast, depth_mesh = obs_fast["depth"], obs_mesh["depth"]
        assert (np.abs(depth_fast - depth_mesh) <= 0.01 * depth_mesh).mean() >= 0.99
        assert obs_fast["hint_visible"] == obs_mesh["hint_visible"]


def test_async_vector_env_of_two(tiny_dataset: Path) -> None:
    # Spawned workers do not import this module, so the id names the module that registers it.
    envs = gymnasium.vector.AsyncVectorEnv(
        [lambda: gymnasium.make("signnav:SignNav-v0", data=tiny_dataset, split=SPLIT)] * 2, context="spawn"
    )
    try:
        obs, info = envs.reset(seed=0)
        assert obs["rgb"].shape == (2, 128, 128, 3) and obs["depth"].shape == (2, 128, 128, 1)
        assert obs["hint_box"].shape == (2, 5) and obs["hint_visible"].shape == (2,)
        obs, reward, terminated, truncated, info = envs.step(info["oracle_action"])
        assert obs["rgb"].shape == (2, 128, 128, 3) and reward.shape == (2,)
        assert not terminated.any() and not truncated.any()
        assert set(info) >= INFO_KEYS
    finally:
        envs.close()


def _single_first(data: Path, index: int) -> tuple[dict, dict, SignNavEnv]:
    env = _make(data)
    obs, info = env.reset(options={"episode_index": index})
    return obs, info, env


def test_batched_env_sees_what_single_envs_see(tiny_dataset: Path) -> None:
    n = 3
    batched = BatchedSignNavEnv(tiny_dataset, split=SPLIT, num_envs=n)
    obs, info = batched.reset(seed=0)
    assert batched.observation_space.contains(obs)
    assert set(info) >= INFO_KEYS and all(info[f"_{key}"].all() for key in INFO_KEYS)
    assert info["position"].shape == (n, 3) and info["oracle_action"].shape == (n,)
    singles = []
    for i in range(n):
        single_obs, single_info, env = _single_first(tiny_dataset, i)
        _assert_same({k: v[i] for k, v in obs.items()}, single_obs)
        assert info["episode_id"][i] == single_info["episode_id"] == env.episode_list[i].episode_id
        singles.append((env, single_info))
    _assert_same(
        BatchedSignNavEnv(tiny_dataset, split=SPLIT, num_envs=n).reset(seed=0)[0], obs
    )  # same seed, same
    for _ in range(4):  # the same actions keep them together
        actions = np.array([single_info["oracle_action"] for _, single_info in singles])
        obs, rewards, terminated, truncated, info = batched.step(actions)
        for i, (env, _) in enumerate(singles):
            single_obs, reward, _, _, single_info = env.step(actions[i])
            singles[i] = (env, single_info)
            _assert_same({k: v[i] for k, v in obs.items()}, single_obs)
            assert rewards[i] == pytest.approx(reward)
            assert info["position"][i] == pytest.approx(single_info["position"])


def test_batched_env_autoresets_on_the_next_step(tiny_dataset: Path) -> None:
    n = 3
    batched = BatchedSignNavEnv(tiny_dataset, split=SPLIT, num_envs=n)
    batched.reset(seed=0)
    _, _, terminated, truncated, info = batched.step(np.array([Action.STOP, Action.STOP, Action.TURN_LEFT]))
    assert terminated.tolist() == [True, True, False] and not truncated.any()
    assert info["_success"].tolist() == [True, True, False] and not info["success"][:2].any()
    obs, rewards, terminated, truncated, info = batched.step(np.array([1, 1, 1]))
    assert not terminated.any() and rewards[:2].tolist() == [0.0, 0.0]
    for i in range(2):  # agent i goes on with episode i + n of the split, at its start
        single_obs, single_info, env = _single_first(tiny_dataset, i + n)
        assert info["episode_id"][i] == env.episode_list[i + n].episode_id
        _assert_same({k: v[i] for k, v in obs.items()}, single_obs)
    assert info["episode_id"][2] == batched.episode_list[2].episode_id  # the third walked on
    with pytest.raises(SignnavError, match="actions must be"):
        batched.step(np.array([1, 7, 1]))
