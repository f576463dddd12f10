"""The step-by-step policies: the one robot's and the batched one agree with the model's sequence forward,
in float32 and (within bfloat16's precision) with bfloat16 weights."""

from __future__ import annotations

import numpy as np
import pytest

torch = pytest.importorskip("torch")  # the learning stage's extra

from signnav.models.policy import BatchStartPolicy, StartPolicy  # noqa: E402


def _observations(inputs, t: int, agent: int) -> dict[str, np.ndarray]:
    """Step t of episode ``agent`` of a StartInputs batch as the env gives it (channels last)."""
    return {
        "rgb": inputs.rgb[agent, t].permute(1, 2, 0).numpy(),
        "depth": inputs.depth[agent, t].permute(1, 2, 0).numpy(),
        "hint": inputs.hint[agent, t].permute(1, 2, 0).numpy(),
        "hint_box": inputs.hint_box[agent, t].numpy(),
        "hint_visible": np.int8(inputs.hint_visible[agent, t]),
    }


@pytest.mark.parametrize("bf16", [False, True])
def test_policies_take_the_models_greedy_actions(tiny_config, make_inputs, make_model, bf16: bool) -> None:
    config = tiny_config()
    model = make_model(config)
    inputs = make_inputs(config, 2, 6)
    robot, fleet = StartPolicy(model, bf16=bf16), BatchStartPolicy(model, bf16=bf16)
    robot.reset("Radiology")
    fleet.reset(2)
    taken, previous = [], np.array([4, 4])
    for t in range(6):
        action = robot.act(_observations(inputs, t, 0))
        steps = [_observations(inputs, t, i) for i in range(2)]
        actions = fleet.act({k: np.stack([s[k] for s in steps]) for k in steps[0]}, previous)
        assert actions[0] == action
        taken.append(actions)
        previous = actions
    # The same actions fed back through the whole-sequence forward give the same greedy choices.
    actions = torch.as_tensor(np.stack(taken, axis=1))
    replay = type(inputs)(
        **{**inputs.__dict__, "prev_action": torch.cat([torch.full((2, 1), 4), actions[:, :-1]], 1)}
    )
    with torch.inference_mode():
        logits = model(replay).float()  # the float32 model: the bf16 policy ran a copy of it
    agree = (logits.argmax(-1) == actions).float().mean().item()
    assert agree == 1.0 if not bf16 else agree >= 0.75


def test_the_action_carried_out_is_what_the_model_sees_next(tiny_config, make_inputs, make_model) -> None:
    """``executed(action)`` (a safety layer overrode the policy): the model's next input is that action."""
    config = tiny_config()
    model = make_model(config)
    inputs = make_inputs(config, 1, 12)
    robot = StartPolicy(model)
    robot.reset("Radiology")
    chosen, carried_out = [], []
    for t in range(12):
        chosen.append(robot.act(_observations(inputs, t, 0)))
        carried_out.append((chosen[-1] + 1 + t % 3) % 4)  # never the one chosen
        robot.executed(carried_out[-1])

    def replay(previous: list[int]) -> list[int]:
        prev = torch.as_tensor([[4, *previous[:-1]]])
        with torch.inference_mode():
            return model(type(inputs)(**{**inputs.__dict__, "prev_action": prev}))[0].argmax(-1).tolist()

    assert replay(carried_out) == chosen
    assert replay(chosen) != chosen  # the actions it chose would have led elsewhere: the test can tell
    with pytest.raises(ValueError):
        robot.executed(7)


def test_bf16_policy_leaves_the_callers_model_as_it_was(tiny_config, make_model) -> None:
    model = make_model(tiny_config())
    policy = StartPolicy(model, bf16=True)
    assert policy.model.dtype == torch.bfloat16 and model.dtype == torch.float32


def test_the_batched_reflex_acts_as_each_robots_own(tiny_config, make_inputs) -> None:
    """With ``unstick``, agent i of the batch takes what a robot's StartPolicy would take from the same frames
    and actions, also where another hand (DAgger's expert) chose the action taken; a wall shows in the
    depth staying the same after a forward step."""
    from signnav.models import StartModel

    config = tiny_config()
    torch.manual_seed(0)
    model = StartModel(config).eval()
    with torch.no_grad():  # drives on where it can; its second choice differs per frame
        model.head[-1].bias.copy_(torch.tensor([-50.0, 5.0, 0.0, 0.0]))
    inputs = make_inputs(config, 2, 10)
    walls = [0, 1, 2, 3, 3, 3, 4, 5, 5, 5]  # agent 0's depth frames: stuck at 3 and 5
    fleet = BatchStartPolicy(model, unstick=True)
    fleet.reset(2)
    robots = [StartPolicy(model, unstick=True) for _ in range(2)]
    for robot in robots:
        robot.reset("Radiology")
    previous, taken = np.array([4, 4]), []
    for t in range(10):
        steps = [_observations(inputs, t, i) for i in range(2)]
        steps[0]["depth"] = _observations(inputs, walls[t], 0)["depth"]
        actions = fleet.act({k: np.stack([s[k] for s in steps]) for k in steps[0]}, previous)
        for i, robot in enumerate(robots):
            if t:
                robot.executed(int(previous[i]))  # the action taken, as the batch was told
            assert robot.act(steps[i]) == actions[i]
        taken.append(actions.copy())
        previous = actions.copy()
        previous[1] = 1  # agent 1's steps are the expert's: always forward, never held (its depth changes)
    first = [int(a[0]) for a in taken]
    # Held at frame 3: it turns, then tries forward at the new heading, which moves it; held at 5 again.
    assert first[:4] == [1, 1, 1, 1] and first[4] in (2, 3) and first[5:8] == [1, 1, 1]
    assert first[8] in (2, 3) and first[9] == 1
    assert [int(a[1]) for a in taken] == [1] * 10


def test_the_mirror_policy_turns_the_other_way_in_a_mirror(tiny_config, make_inputs, make_model) -> None:
    """``mirror=True``: an episode seen in the mirror (every frame flipped) gets the mirror image of the
    actions (left and right swapped) at every step, which the plain model's choices do not."""
    from signnav.models.policy import MIRRORED_ACTION, mirrored

    config = tiny_config()
    model = make_model(config)
    inputs = make_inputs(config, 1, 10)
    frames = [_observations(inputs, t, 0) for t in range(10)]
    flipped = mirrored(mirrored(frames[1]))
    assert all(np.array_equal(flipped[k], frames[1][k]) for k in frames[1])

    def run(policy: StartPolicy, episode: list[dict]) -> list[int]:
        policy.reset("Radiology")
        return [policy.act(frame) for frame in episode]

    seen = run(StartPolicy(model, mirror=True), frames)
    in_mirror = run(StartPolicy(model, mirror=True), [mirrored(f) for f in frames])
    assert in_mirror == [int(MIRRORED_ACTION[a]) for a in seen]
    assert {2, 3} & set(seen)  # it turns, so the swap is tested
    plain = run(StartPolicy(model), frames), run(StartPolicy(model), [mirrored(f) for f in frames])
    assert plain[1] != [int(MIRRORED_ACTION[a]) for a in plain[0]]  # a random model is not symmetric


def test_a_mirrored_hint_box_is_the_box_of_the_flipped_crop() -> None:
    from signnav.models.policy import mirrored

    frame = {
        "rgb": np.arange(2 * 4 * 3, dtype=np.uint8).reshape(2, 4, 3),
        "depth": np.zeros((2, 4, 1), np.float32),
        "hint": np.zeros((2, 2, 3), np.uint8),
        "hint_box": np.array([0.1, 0.2, 0.4, 0.6, 0.12], np.float32),
        "hint_visible": np.int8(1),
    }
    flipped = mirrored(frame)
    np.testing.assert_allclose(flipped["hint_box"], [0.6, 0.2, 0.9, 0.6, 0.12], rtol=1e-6)
    assert np.array_equal(flipped["rgb"][:, 0], frame["rgb"][:, 3])
    assert (
        mirrored({**frame, "hint_visible": np.int8(0), "hint_box": np.zeros(5, np.float32)})[
            "hint_box"
        ].tolist()
        == [0.0] * 5
    )


def test_an_ensemble_takes_the_action_of_its_models_mean_log_probabilities(
    tiny_config, make_inputs, make_model
) -> None:
    """``partners``: each model keeps its own history of the actions taken; the action is the argmax of the
    mean of their log-probabilities, which the models' whole-sequence forwards over those actions give."""
    config = tiny_config()
    torch.manual_seed(1)
    first = make_model(config)
    torch.manual_seed(2)
    second = make_model(config)
    inputs = make_inputs(config, 1, 8)
    frames = [_observations(inputs, t, 0) for t in range(8)]
    ensemble = StartPolicy(first, partners=[second])
    ensemble.reset("Radiology")
    taken = [ensemble.act(frame) for frame in frames]
    actions = torch.as_tensor([taken])
    replay = type(inputs)(
        **{**inputs.__dict__, "prev_action": torch.cat([torch.full((1, 1), 4), actions[:, :-1]], 1)}
    )
    with torch.inference_mode():
        both = [model(replay).float().log_softmax(-1) for model in (first, second)]
    assert ((both[0] + both[1]).argmax(-1) == actions).all()
    # Neither model alone would have taken all of those actions: the mean decided some of them.
    assert all((b.argmax(-1) != actions).any() for b in both)
    alone = [StartPolicy(model) for model in (first, second)]
    for policy in alone:
        policy.reset("Radiology")
    apart = [[policy.act(frame) for frame in frames] for policy in alone]
    assert apart[0] != apart[1]  # two models that disagree, so the mean is tested
    # A model with itself as its partner acts as it does alone.
    twice = StartPolicy(first, partners=[first])
    twice.reset("Radiology")
    single = StartPolicy(first)
    single.reset("Radiology")
    assert [twice.act(f) for f in frames] == [single.act(f) for f in frames]


def test_an_ensemble_refuses_models_of_other_sizes_and_the_mirror(tiny_config, make_model) -> None:
    model = make_model(tiny_config())
    with pytest.raises(ValueError, match="the same frames"):
        StartPolicy(model, partners=[make_model(tiny_config(hint_size=24))])
    with pytest.raises(ValueError, match="cannot be combined"):
        StartPolicy(model, mirror=True, partners=[model])
