"""The START agent end to end on the tiny dataset: eval with a checkpoint, the attention figure."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

torch = pytest.importorskip("torch")  # the learning stage's extra

from tests.conftest import TINY_MODEL as TINY  # noqa: E402

from signnav.cli import main  # noqa: E402
from signnav.geometry import Action  # noqa: E402
from signnav.models import StartModel, save_checkpoint, start_config  # noqa: E402

# The network alone: every behaviour of the agent around the model off.
BARE = {"look_for_sign": False, "unstick": False, "explore": False, "look_again": None, "hand_over": None}


@pytest.fixture(scope="module")
def checkpoint(tmp_path_factory) -> Path:
    torch.manual_seed(0)
    path = tmp_path_factory.mktemp("ckpt") / "tiny.safetensors"
    save_checkpoint(path, StartModel(start_config("small", **TINY)))
    return path


def test_eval_runs_the_start_agent_at_its_own_image_size(
    tiny_dataset: Path, tmp_path: Path, checkpoint, capsys
):
    out = tmp_path / "start"

    def argv(folder: Path) -> list[str]:
        return [
            "eval",
            "--agent",
            "start",
            "--checkpoint",
            str(checkpoint),
            "--data",
            str(tiny_dataset),
            "--split",
            "val_seen",
            "--episodes",
            "2",
            "--max-steps",
            "15",
            "--out",
            str(folder),
            "--quiet",
            "--pictures",
            "0",
        ]

    assert main(argv(out)) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["episodes"] == 2 and summary["agent"] == "start"
    assert json.loads((out / "config.json").read_text())["width"] == 32
    records = [json.loads(line) for line in (out / "episodes.jsonl").read_text().splitlines()]
    assert all(1 <= r["steps"] <= 15 for r in records)
    # The same checkpoint and seed give the same run.
    assert main(argv(tmp_path / "again")) == 0
    capsys.readouterr()
    again = [json.loads(line) for line in (tmp_path / "again" / "episodes.jsonl").read_text().splitlines()]
    assert [r["path"] for r in again] == [r["path"] for r in records]


def test_a_checkpoint_that_is_not_one_is_one_line(tiny_dataset: Path, tmp_path: Path, capsys) -> None:
    bad = tmp_path / "bad.safetensors"
    bad.write_bytes(b"not a checkpoint")
    code = main(
        [
            "eval",
            "--agent",
            "start",
            "--checkpoint",
            str(bad),
            "--data",
            str(tiny_dataset),
            "--split",
            "val_seen",
            "--out",
            str(tmp_path / "o"),
            "--quiet",
        ]
    )
    err = capsys.readouterr().err.strip()
    assert code == 2 and "\n" not in err and str(bad) in err
    assert not (tmp_path / "o").exists()


def test_viz_attention_draws_the_hint_tokens_attention(
    tiny_dataset: Path, tmp_path: Path, checkpoint, capsys
):
    from PIL import Image

    from signnav.env.signnav_env import SignNavEnv

    env = SignNavEnv(tiny_dataset, split="val_seen")
    episode = env.episode_list[0]
    out = tmp_path / "attention.png"
    code = main(
        [
            "viz",
            "attention",
            "--checkpoint",
            str(checkpoint),
            "--data",
            str(tiny_dataset),
            "--split",
            "val_seen",
            "--episode",
            str(episode.episode_id),
            "--frames",
            "2",
            "--follow",
            "oracle",
            "--out",
            str(out),
        ]
    )
    summary = json.loads(capsys.readouterr().out)
    assert code == 0 and summary["panels"] == 2 and summary["steps_with_hint"] >= 2
    assert Image.open(out).size[0] > 2 * 224


def test_attention_overlay_peaks_where_the_weights_do() -> None:
    import numpy as np

    from signnav.viz.attention import attention_overlay

    rgb = np.full((32, 32, 3), 128, np.uint8)
    weights = np.zeros((4, 4))
    weights[0, 3] = 1.0  # top right
    picture = attention_overlay(rgb, weights).astype(int)
    assert picture[10, -10].sum() > picture[-10, 10].sum()


def _observation(hint_visible: int, rng) -> dict:
    return {
        "rgb": rng.integers(0, 256, (32, 32, 3), dtype=np.uint8),
        "depth": rng.uniform(0.5, 5.0, (32, 32, 1)).astype(np.float32),
        "hint": rng.integers(0, 256, (16, 16, 3), dtype=np.uint8) * hint_visible,
        "hint_box": np.array([0.2, 0.2, 0.4, 0.4, 0.04], np.float32) * hint_visible,
        "hint_visible": hint_visible,
    }


def biased_checkpoint(path: Path, logits: tuple[float, float, float, float]) -> Path:
    """A tiny checkpoint at ``path`` whose action head adds ``logits`` (STOP, forward, left, right)."""
    torch.manual_seed(0)
    model = StartModel(start_config("small", **TINY))
    with torch.no_grad():
        model.head[-1].bias.copy_(torch.tensor(logits))
    save_checkpoint(path, model)
    return path


def _forward_checkpoint(folder: Path) -> Path:
    """A tiny checkpoint whose model always wants to drive on, turning left as its second choice."""
    return biased_checkpoint(folder / "forward.safetensors", (0.0, 50.0, 20.0, 10.0))


def test_looking_for_a_sign_turns_left_until_a_hint_is_in_view(checkpoint) -> None:
    from signnav.agents import make_agent
    from signnav.agents.start import FULL_TURN

    rng = np.random.default_rng(0)
    frames = [_observation(0, rng) for _ in range(3)] + [_observation(1, rng) for _ in range(4)]
    looking = make_agent("start", checkpoint=str(checkpoint), **{**BARE, "look_for_sign": True})
    plain = make_agent("start", checkpoint=str(checkpoint), **BARE)
    looking.reset("Ward 1")
    plain.reset("Ward 1")
    assert [looking.act(f) for f in frames[:3]] == [int(Action.TURN_LEFT)] * 3
    # From the first frame with a hint the model has the episode, with a history that starts there.
    assert [looking.act(f) for f in frames[3:]] == [plain.act(f) for f in frames[3:]]
    # With no sign anywhere it turns a full circle, then the model goes on without one.
    looking.reset("Ward 1")
    plain.reset("Ward 1")
    blank = _observation(0, rng)
    assert [looking.act(blank) for _ in range(FULL_TURN)] == [int(Action.TURN_LEFT)] * FULL_TURN == [2] * 24
    assert [looking.act(blank) for _ in range(3)] == [plain.act(blank) for _ in range(3)]


def test_unstick_turns_away_from_a_wall_the_policy_keeps_driving_into(tmp_path: Path) -> None:
    from signnav.agents import make_agent

    path = _forward_checkpoint(tmp_path)
    rng = np.random.default_rng(1)
    wall, moved, further = _observation(0, rng), _observation(0, rng), _observation(0, rng)
    plain = make_agent("start", checkpoint=str(path), **BARE)
    unstick = make_agent("start", checkpoint=str(path), **{**BARE, "unstick": True})
    for agent in (plain, unstick):
        agent.reset("Ward 1")
    forward, left = int(Action.MOVE_FORWARD), int(Action.TURN_LEFT)
    frames = [wall, wall, wall, wall, wall, moved, further, further]
    assert [plain.act(f) for f in frames] == [forward] * len(frames)
    # Forward, held (the same depth): turn left (the policy's next choice), try forward there, held again:
    # turn on, try forward, it moved: the policy has it again; forward held once more: turn away again.
    got = [unstick.act(f) for f in frames]
    assert got == [forward, left, forward, left, forward, forward, forward, left]
    unstick.reset("Ward 1")  # a new episode forgets the held headings
    assert [unstick.act(f) for f in (wall, moved)] == [forward, forward]
    # An action overridden by a safety layer: told the robot turned instead, the same frame is no wall.
    unstick.reset("Ward 1")
    assert unstick.act(wall) == forward
    unstick.executed(left)
    assert unstick.act(wall) == forward
    unstick.reset("Ward 1")
    assert [unstick.act(wall), unstick.act(wall)] == [forward, left]  # not told: held, so it turns
    with pytest.raises(Exception, match="START agent: 7 is not a valid Action"):
        unstick.executed(7)
    with pytest.raises(Exception, match="unstick must be true or false"):
        make_agent("start", checkpoint=str(path), unstick="yes")


def test_looking_again_turns_a_full_circle_after_steps_without_a_sign(tmp_path: Path) -> None:
    from signnav.agents import make_agent
    from signnav.agents.start import FULL_TURN

    path = _forward_checkpoint(tmp_path)
    rng = np.random.default_rng(2)
    blank, sign = _observation(0, rng), _observation(1, rng)
    forward, left = int(Action.MOVE_FORWARD), int(Action.TURN_LEFT)
    agent = make_agent("start", checkpoint=str(path), **{**BARE, "look_again": 3})
    agent.reset("Ward 1")
    # Two steps without a sign are the model's; the third starts a full circle; then the count starts again.
    got = [agent.act(blank) for _ in range(2 + FULL_TURN + 2 + 1)]
    assert got == [forward] * 2 + [left] * FULL_TURN + [forward] * 2 + [left]
    # A sign in view ends the circle and the count: the model has the episode again.
    agent.reset("Ward 1")
    got = [agent.act(f) for f in (blank, blank, blank, blank, sign, blank, blank, blank)]
    assert got == [forward, forward, left, left, forward, forward, forward, left]
    # The turns are in the model's history: its next input is the turn it made, not what it chose.
    told: list[int] = []
    real = agent.policy.executed
    agent.policy.executed = lambda action: (told.append(action), real(action))
    agent.reset("Ward 1")
    [agent.act(blank) for _ in range(4)]
    assert told == [left, left] and agent.policy._previous == left
    for bad in (0, -2, 1.5, True, "3"):
        with pytest.raises(Exception, match="look_again must be a whole number of steps >= 1"):
            make_agent("start", checkpoint=str(path), look_again=bad)


class _Scripted:
    """Stands in for the agent's rule agent: always ``action``, and a record of what it is told."""

    def __init__(self, action: int) -> None:
        self.action, self.frames, self.told, self.look_rounds = action, 0, [], []

    def reset(self, destination: str, seed=None) -> None:
        self.frames, self.told, self.look_rounds = 0, [], []

    def act(self, observation: dict) -> int:
        self.frames += 1
        return self.action

    def executed(self, action: int) -> None:
        self.told.append(int(action))

    def look_round(self) -> None:
        self.look_rounds.append(self.frames)  # how many frames it had seen when the look round began


def test_exploring_lets_the_rule_agent_drive_until_the_first_sign(tmp_path: Path) -> None:
    from signnav.agents import make_agent
    from signnav.agents.rule import RuleAgent
    from signnav.models.inputs import START_ACTION

    path = _forward_checkpoint(tmp_path)
    rng = np.random.default_rng(3)
    blanks = [_observation(0, rng) for _ in range(30)]
    sign = _observation(1, rng)
    forward, right = int(Action.MOVE_FORWARD), int(Action.TURN_RIGHT)
    agent = make_agent(
        "start", checkpoint=str(path), explore=True, unstick=False, look_again=None, hand_over=None
    )
    rule = RuleAgent()
    agent.reset("Ward 1")
    rule.reset("Ward 1")
    # No sign yet: the rule agent's actions (its look round, then its way), whatever the model would do.
    got = [agent.act(f) for f in blanks]
    assert got == [rule.act(f) for f in blanks] and got[0] == int(Action.TURN_LEFT)
    assert not agent.model_saw_frame and not agent.handed_over
    assert agent.policy._previous == START_ACTION  # the model has not been stepped: no history yet
    # The first sign hands the episode to the model for good, its history starting there.
    assert agent.act(sign) == forward and agent.policy._previous == forward and agent.model_saw_frame
    # An action overridden while exploring reaches the rule agent's odometry, not the model's history.
    agent.reset("Ward 1")
    agent.act(blanks[0])
    agent.executed(right)
    assert agent._explorer.memory.last_action == Action.TURN_RIGHT
    assert agent.policy._previous == START_ACTION
    # Without look_again and hand_over the rule agent never drives again: it is not run once the model drives.
    stub = agent._explorer = _Scripted(right)
    agent.reset("Ward 1")
    assert [agent.act(f) for f in (blanks[0], blanks[1], sign, blanks[2])] == [right, right, forward, forward]
    assert stub.frames == 3 and stub.told == [right, right, forward]  # up to the frame of the hand-over
    with pytest.raises(Exception, match="explore must be true or false"):
        make_agent("start", checkpoint=str(path), explore="yes")


def test_exploring_and_looking_again_hand_a_lost_robot_to_the_rule_agent(tmp_path: Path) -> None:
    from signnav.agents import make_agent
    from signnav.agents.rule import RuleAgent
    from signnav.agents.start import FULL_TURN

    path = _forward_checkpoint(tmp_path)
    rng = np.random.default_rng(4)
    sign = _observation(1, rng)
    blanks = [_observation(0, rng) for _ in range(2 + FULL_TURN + 5)]
    stop, forward, left, right = (int(a) for a in Action)
    agent = make_agent("start", checkpoint=str(path), explore=True, look_again=3, unstick=False)
    stub = agent._explorer = _Scripted(right)  # a rule agent that always turns right
    agent.reset("Ward 1")
    got = [agent.act(f) for f in [sign, *blanks]]
    # The model drives from the first sign; two steps without one, then a full circle, the rule agent's look
    # round beginning with it (on the circle's first frame, the fourth it sees); then the rule agent drives.
    circle_end = 3 + FULL_TURN
    assert got == [forward] * 3 + [left] * FULL_TURN + [right] * (len(got) - circle_end)
    assert stub.look_rounds == [3] and stub.frames == len(got)
    assert stub.told == got  # its odometry counts every action taken
    assert agent.policy._previous == right  # the model is stepped all along and told what was done
    # An override while the rule agent drives reaches both.
    agent.executed(forward)
    assert stub.told[-1] == forward and agent.policy._previous == forward
    # A sign in view again: the model has the robot back, and the count starts again.
    assert [agent.act(f) for f in (sign, blanks[0], blanks[1], blanks[2])] == [
        forward,
        forward,
        forward,
        left,
    ]
    # The model's own STOP during a circle stands.
    agent.reset("Ward 1")
    [agent.act(f) for f in (sign, blanks[0], blanks[1], blanks[2])]  # the circle has begun
    real = agent.policy.act
    agent.policy.act = lambda observation: (real(observation), stop)[1]
    assert agent.act(blanks[3]) == stop
    # A real rule agent ends its look round with the circle: the first step after it is its choice of way.
    agent = make_agent("start", checkpoint=str(path), explore=True, look_again=3, unstick=False)
    rule = RuleAgent()  # fed what the agent's rule agent is fed: every frame, the action taken
    agent.reset("Ward 1")
    rule.reset("Ward 1")
    for i, frame in enumerate([sign, *blanks]):
        if i == 3:  # the third step without a sign starts the circle: the look round begins with it
            rule.look_round()
        expected = rule.act(frame)
        taken = agent.act(frame)
        if i > circle_end - 1:
            assert taken == expected
        rule.executed(taken)
    assert rule.memory.scan_turns == 0 and agent._explorer.memory.scan_turns == 0


def test_hand_over_gives_the_rest_of_an_episode_to_the_rule_agent(tmp_path: Path) -> None:
    from signnav.agents import make_agent

    path = _forward_checkpoint(tmp_path)
    rng = np.random.default_rng(5)
    signs = [_observation(1, rng) for _ in range(6)]
    blank = _observation(0, rng)
    stop, forward, left, right = (int(a) for a in Action)
    agent = make_agent("start", checkpoint=str(path), **{**BARE, "hand_over": 3})
    stub = agent._explorer = _Scripted(right)  # a rule agent that always turns right
    steps: list[int] = []
    real = agent.policy.act
    agent.policy.act = lambda observation: (steps.append(1), real(observation))[1]
    agent.reset("Ward 1")
    got, seen = [], []
    for frame in [signs[0], blank, *signs[1:5]]:  # a frame without a sign, no look_again
        got.append(agent.act(frame))
        seen.append((agent.model_saw_frame, agent.handed_over))
    # Three steps are the model's; from the fourth the rule agent drives, after a look round of its own (it
    # had seen three frames), and the model is no longer run.
    assert got == [forward] * 3 + [right] * 3
    assert seen == [(True, False)] * 3 + [(False, True)] * 3  # what DAgger by the agent records
    assert stub.frames == 6 and stub.look_rounds == [3] and len(steps) == 3
    assert stub.told == [forward] * 3  # told what was done while the model drove
    # An override after the hand-over reaches the rule agent, not the model's history.
    agent.executed(left)
    assert stub.told[-1] == left and agent.policy._previous == forward
    # The rule agent's STOP ends the episode; a new episode starts with the model again.
    stub.action = stop
    assert agent.act(signs[0]) == stop
    agent.reset("Ward 1")
    assert [agent.act(f) for f in signs[:4]] == [forward] * 3 + [stop]
    # Where the rule agent is driving already (exploring: no sign yet), it goes on without a new look round.
    agent = make_agent("start", checkpoint=str(path), **{**BARE, "explore": True, "hand_over": 2})
    stub = agent._explorer = _Scripted(right)
    agent.reset("Ward 1")
    assert not agent.handed_over
    assert [agent.act(blank) for _ in range(4)] == [right] * 4 and stub.look_rounds == []
    assert agent.handed_over and not agent.model_saw_frame
    for bad in (0, -1, 2.5, True, "300"):
        with pytest.raises(Exception, match="hand_over must be a whole number of steps >= 1"):
            make_agent("start", checkpoint=str(path), hand_over=bad)


def test_rule_options_configure_the_rule_agent_the_start_agent_hands_over_to(checkpoint) -> None:
    from signnav.agents import make_agent

    agent = make_agent("start", checkpoint=str(checkpoint), rule_options={"wall_goal_rise": 0.5})
    assert agent.rule_agent.config.wall_goal_rise == 0.5
    assert make_agent("start", checkpoint=str(checkpoint)).rule_agent.config.wall_goal_rise == 0.1
    bare = make_agent("start", checkpoint=str(checkpoint), explore=False, hand_over=None, look_again=None)
    assert bare.rule_agent is None
    for bad, message in (
        ({"nope": 1}, "rule_options: .*nope"),
        ({"wall_goal_rise": -1}, "rule_options: .*wall_goal_rise must be"),
        ({"stop_radius": True}, "rule_options: .*stop_radius must be a number"),
        ("wall_goal_rise=0.1", "rule_options must be a dict"),
    ):
        with pytest.raises(Exception, match=message):
            make_agent("start", checkpoint=str(checkpoint), rule_options=bad)


def test_an_action_carried_out_during_the_search_for_a_sign_is_not_the_models(checkpoint) -> None:
    from signnav.agents import make_agent
    from signnav.agents.start import FULL_TURN

    agent = make_agent("start", checkpoint=str(checkpoint), look_for_sign=True, explore=False)
    told: list[int] = []
    real = agent.policy.executed
    agent.policy.executed = lambda action: (told.append(action), real(action))
    rng = np.random.default_rng(0)
    blank, sign = _observation(0, rng), _observation(1, rng)
    agent.reset("Ward 1")
    for _ in range(FULL_TURN):  # the whole search, no sign: every turn is the search's
        assert agent.act(blank) == int(Action.TURN_LEFT)
        agent.executed(int(Action.TURN_RIGHT))
    assert told == []  # the model's history starts with its own first step
    agent.act(blank)
    agent.executed(int(Action.TURN_RIGHT))
    assert told == [int(Action.TURN_RIGHT)]
    agent.reset("Ward 1")
    agent.act(sign)  # a sign in the first frame: the model has the episode at once
    agent.executed(int(Action.MOVE_FORWARD))
    assert told == [int(Action.TURN_RIGHT), int(Action.MOVE_FORWARD)]
    agent.reset("Ward 1")
    agent.act(blank)  # a search turn
    with pytest.raises(Exception, match="START agent: 9 is not a valid Action"):
        agent.executed(9)


def test_eval_passes_agent_options_and_refuses_unknown_ones(
    tiny_dataset: Path, tmp_path: Path, checkpoint, capsys
) -> None:
    def run(out: Path, *options: str) -> int:
        argv = ["eval", "--agent", "start", "--checkpoint", str(checkpoint), "--data", str(tiny_dataset)]
        argv += ["--split", "val_seen", "--episodes", "1", "--max-steps", "30", "--out", str(out), "--quiet"]
        for option in options:
            argv += ["--agent-set", option]
        return main(argv + ["--pictures", "0"])

    assert run(tmp_path / "look", "look_for_sign=true") == 0
    capsys.readouterr()
    assert json.loads((tmp_path / "look" / "config.json").read_text())["agent_options"] == {
        "look_for_sign": True
    }
    # A folder made before explore, look_again and hand_over existed ran the defaults of then: the agent of
    # today's defaults does not resume it, the same agent given those options does.
    old = tmp_path / "old"
    then = ("explore=false", "look_again=null", "hand_over=null")
    assert run(old, *then) == 0
    capsys.readouterr()
    record = json.loads((old / "run.json").read_text())
    assert record["key"]["behaviours"] == {
        "look_for_sign": True,
        "unstick": True,
        "explore": False,
        "look_again": None,
        "hand_over": None,
    }
    del record["key"]["behaviours"]
    record["key"]["agent_options"] = {}
    (old / "run.json").write_text(json.dumps(record))
    assert run(old) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "holds another evaluation" in err
    assert run(old, *then, "look_for_sign=true") == 0  # nothing left to run
    # A folder of sessions 30-31, whose key names the behaviours of then but not hand_over (added since):
    # it ran without it, whether or not hand_over was given as an option.
    for given, resumes in (({}, ("hand_over=null",)), ({"hand_over": 300}, ())):
        mid = tmp_path / f"mid{len(given)}"
        assert run(mid, *[f"{k}={v}" for k, v in given.items()] or ["hand_over=null"]) == 0
        record = json.loads((mid / "run.json").read_text())
        del record["key"]["behaviours"]["hand_over"]
        record["key"]["agent_options"] = given
        (mid / "run.json").write_text(json.dumps(record))
        assert run(mid, *resumes) == 0  # nothing left to run
        assert run(mid, "hand_over=299") == 2
    capsys.readouterr()
    assert run(tmp_path / "bad", "no_such_option=1") == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "no_such_option" in err
    assert run(tmp_path / "bad2", "look_for_sign=maybe") == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "look_for_sign" in err
    assert run(tmp_path / "bad3", "stop_threshold=1.5") == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "stop_threshold must be a probability" in err
    # An ensemble: a list of other checkpoints, each of which must be one; a run is not resumed once one
    # of them has changed.
    partner = tmp_path / "partner.safetensors"
    partner.write_bytes(checkpoint.read_bytes())
    assert run(tmp_path / "ens", f'ensemble=["{partner}"]') == 0
    assert run(tmp_path / "ens", f'ensemble=["{partner}"]') == 0  # resumed: nothing left to run
    capsys.readouterr()
    from signnav.models import load_checkpoint, save_checkpoint

    model, _ = load_checkpoint(checkpoint)
    with torch.no_grad():
        next(model.parameters()).add_(0.01)  # other weights: training has rewritten the file
    save_checkpoint(partner, model)
    assert run(tmp_path / "ens", f'ensemble=["{partner}"]') == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "other ensemble checkpoints" in err
    for bad, message in (
        (f"ensemble={checkpoint}", "must be a list of checkpoint paths"),
        (f'ensemble=["{tmp_path / "none.safetensors"}"]', "no such START checkpoint (in ensemble)"),
    ):
        assert run(tmp_path / "bad-ens", bad) == 2
        err = capsys.readouterr().err.strip()
        assert "\n" not in err and message in err


def test_a_stop_threshold_stops_only_where_the_model_is_that_sure() -> None:
    from signnav.models.policy import choose

    stop, forward, left = int(Action.STOP), int(Action.MOVE_FORWARD), int(Action.TURN_LEFT)
    probabilities = torch.zeros(3, 4)
    probabilities[0, [stop, forward]] = torch.tensor([0.55, 0.45])  # STOP most likely, but only 0.55
    probabilities[1, [stop, left]] = torch.tensor([0.9, 0.1])  # STOP, sure
    probabilities[2, [stop, forward]] = torch.tensor([0.3, 0.7])  # not STOP
    logits = probabilities.clamp_min(1e-6).log()
    assert choose(logits).tolist() == [stop, stop, forward]
    assert choose(logits, 0.8).tolist() == [forward, stop, forward]
    assert choose(logits, 0.95).tolist() == [forward, left, forward]
    assert choose(logits, 0.0).tolist() == choose(logits).tolist()


def test_the_shipped_checkpoint_is_the_default_start_agent(
    tiny_dataset: Path, tmp_path: Path, capsys
) -> None:
    from signnav.agents import make_agent
    from signnav.agents.start import DEFAULT_CHECKPOINT
    from signnav.models import load_checkpoint

    agent = make_agent("start")  # a robot's behaviours around the model are on unless turned off
    assert agent.look_for_sign and agent.policy.reflex is not None
    assert agent.explore and agent.look_again == 60 and agent.hand_over == 300
    model, extra = load_checkpoint(DEFAULT_CHECKPOINT)
    # the small preset with a memory of the last hint, trained (DAgger, chosen on val_seen)
    assert model.config == start_config("small", hint_memory=True)
    assert extra["phase"].startswith("dagger") and extra["val_seen"]["episodes"] == 200
    assert extra["train"]["data"] == "runs/lsi" and extra["train"]["model"] == "small"
    out = tmp_path / "default"
    argv = ["eval", "--agent", "start", "--data", str(tiny_dataset), "--split", "val_seen", "--episodes", "1"]
    assert main([*argv, "--max-steps", "12", "--out", str(out), "--quiet", "--pictures", "0"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["checkpoint"] == str(DEFAULT_CHECKPOINT) and summary["episodes"] == 1
    assert json.loads((out / "config.json").read_text())["width"] == 96  # rendered at the model's size


def test_a_bf16_agent_keeps_one_copy_of_the_model(checkpoint, monkeypatch) -> None:
    import gc
    import weakref

    import signnav.models
    from signnav.agents import make_agent

    loaded = []
    real = signnav.models.load_checkpoint

    def load(path):
        model, extra = real(path)
        loaded.append(weakref.ref(model))
        return model, extra

    monkeypatch.setattr(signnav.models, "load_checkpoint", load)
    rng = np.random.default_rng(0)
    frames = [_observation(t % 2, rng) for t in range(8)]
    plain = make_agent("start", checkpoint=str(checkpoint), **BARE)
    fast = make_agent("start", checkpoint=str(checkpoint), **BARE, bf16=True)
    gc.collect()
    assert loaded[0]() is plain.model and loaded[1]() is None  # the float32 model it loaded is gone
    assert plain.model.dtype == torch.float32 and fast.model.dtype == torch.bfloat16
    assert plain.image_width == fast.image_width == 32
    for agent in (plain, fast):
        agent.reset("Ward 1")
    agree = [plain.act(f) == fast.act(f) for f in frames]
    assert sum(agree) >= 6  # bfloat16 logits differ in the third digit: a near tie may flip


def test_an_ensemble_may_be_given_as_paths_and_refuses_another_image_size(checkpoint, tmp_path: Path) -> None:
    from signnav.agents import make_agent
    from signnav.errors import SignnavError
    from signnav.models import StartModel, save_checkpoint, start_config

    agent = make_agent("start", checkpoint=checkpoint, ensemble=(checkpoint, Path(checkpoint)))
    assert len(agent.policy.partners) == 2
    other = tmp_path / "other.safetensors"
    config = agent.model.config
    save_checkpoint(other, StartModel(start_config("small", image_height=config.image_height * 2)))
    with pytest.raises(SignnavError, match="an ensemble's models must see the same frames"):
        make_agent("start", checkpoint=checkpoint, ensemble=[str(other)])
    with pytest.raises(SignnavError, match="cannot be combined"):
        make_agent("start", checkpoint=checkpoint, ensemble=[str(checkpoint)], mirror=True)
