"""``signnav train`` on the tiny dataset with a tiny START: the whole plan, choosing on val_seen, and a run
killed part way that resumes from its last checkpoint to the same weights as one that was not."""

from __future__ import annotations

import json
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

torch = pytest.importorskip("torch")  # the learning stage's extra

from tests.conftest import TINY_MODEL as TINY  # noqa: E402

from signnav.cli import main  # noqa: E402
from signnav.errors import SignnavError  # noqa: E402
from signnav.models import load_checkpoint  # noqa: E402
from signnav.training import train as training  # noqa: E402
from signnav.training.config import TrainConfig  # noqa: E402
from signnav.training.dagger import beta  # noqa: E402


def _config(data: Path, out: Path, **changes) -> TrainConfig:
    base = dict(
        data=str(data),
        out=str(out),
        model_overrides=TINY,
        train_episodes=6,
        teacher_epochs=1,
        dagger_iterations=1,
        dagger_episodes=3,
        batch_frames=96,
        max_len=24,
        val_episodes=2,
        checkpoint_every=2,
        workers=1,
        threads=1,
        progress=False,
        bf16=False,
    )
    return TrainConfig(**{**base, **changes})


def _killed_after(updates: int, real):
    """``training._update`` that raises KeyboardInterrupt at the call after ``updates`` of them, as if the
    process were killed there: nothing after the last checkpoint is kept."""
    calls: list[int] = []

    def update(*args, **kwargs):
        if len(calls) == updates:
            raise KeyboardInterrupt
        calls.append(1)
        return real(*args, **kwargs)

    return update


def _weights(path: Path) -> dict[str, torch.Tensor]:
    return load_checkpoint(path)[0].state_dict()


def test_the_whole_plan_runs_and_keeps_the_models_chosen_on_val_seen(
    tiny_dataset: Path, tmp_path: Path
) -> None:
    out = tmp_path / "run"
    summary = training.train(_config(tiny_dataset, out))
    assert summary["finished"] and summary["updates"] > 2
    history = [json.loads(line) for line in (out / "history.jsonl").read_text().splitlines()]
    assert [h["phase"] for h in history] == ["teacher-e0", "dagger-1-e0"]
    assert all(h["episodes"] == 2 and 0.0 <= h["sr"] <= 1.0 for h in history)
    for name, phase in [("teacher", "teacher-e0"), ("dagger", "dagger-1-e0"), ("best", None)]:
        model, extra = load_checkpoint(out / f"{name}.safetensors")
        assert extra["val_seen"]["episodes"] == 2 and model.config.hidden_size == 32
        assert phase is None or extra["phase"] == phase
    from signnav.training.store import FrameStore

    store = FrameStore(out / "frames")
    assert sorted(store.tags) == ["dagger-1", "expert"] and len(store.episode_ids("expert")) == 6
    assert len(store.episode_ids("dagger-1")) == 3
    assert (out / "tensorboard").is_dir()
    # Run again: it is finished, nothing more happens.
    assert training.train(_config(tiny_dataset, out))["updates"] == summary["updates"]
    # scripts/training_log.py: the loss curve as CSV, one row per update
    script = Path(__file__).resolve().parents[2] / "scripts" / "training_log.py"
    done = subprocess.run([sys.executable, str(script), str(out), "--out", str(tmp_path / "loss.csv")])
    rows = (tmp_path / "loss.csv").read_text().splitlines()
    assert done.returncode == 0 and rows[0] == "update,loss,lr" and len(rows) == 1 + summary["updates"]
    assert [int(r.split(",")[0]) for r in rows[1:]] == list(range(1, summary["updates"] + 1))


def test_a_killed_run_resumes_to_the_same_result(tiny_dataset: Path, tmp_path: Path, monkeypatch) -> None:
    whole = tmp_path / "whole"
    training.train(_config(tiny_dataset, whole, dagger_iterations=0, teacher_epochs=2))
    real = training._update
    pieces = tmp_path / "pieces"
    monkeypatch.setattr(training, "_update", _killed_after(5, real))
    with pytest.raises(KeyboardInterrupt):
        training.train(_config(tiny_dataset, pieces, dagger_iterations=0, teacher_epochs=2))
    assert 4 <= json.loads((pieces / "progress.json").read_text())["updates"] <= 5  # the last checkpoint
    monkeypatch.setattr(training, "_update", real)
    training.train(_config(tiny_dataset, pieces, dagger_iterations=0, teacher_epochs=2, max_updates=1))
    summary = training.train(_config(tiny_dataset, pieces, dagger_iterations=0, teacher_epochs=2))
    assert summary["finished"] and summary["pieces"] == 3
    a, b = _weights(whole / "best.safetensors"), _weights(pieces / "best.safetensors")
    assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)
    assert training.train(_config(tiny_dataset, pieces, dagger_iterations=0, teacher_epochs=2))["pieces"] == 3
    made = [json.loads(line) for line in (pieces / "pieces.jsonl").read_text().splitlines()]
    assert [p["piece"] for p in made] == [1, 2, 3] and made[0]["from_update"] == 0
    assert 4 <= made[1]["from_update"] <= 5 and made[2]["from_update"] == made[1]["from_update"] + 1
    assert all(p["threads"] == 1 and p["processes"] == 1 and isinstance(p["bf16"], bool) for p in made)


def test_a_piece_after_a_torn_line_is_numbered_on_and_written_whole(tmp_path: Path) -> None:
    config = TrainConfig(data=str(tmp_path), out=str(tmp_path), threads=2)
    (tmp_path / "pieces.jsonl").write_text(json.dumps({"piece": 1, "from_update": 0}) + '\n{"piece": 2, "be')
    training._record_piece(tmp_path, 7, False, config, 1)
    lines = (tmp_path / "pieces.jsonl").read_text().splitlines()
    assert len(lines) == 3 and lines[1] == '{"piece": 2, "be'  # the torn line is left alone, on its own
    piece = json.loads(lines[2])
    assert (
        piece["piece"] == 2 and piece["from_update"] == 7 and piece["bf16"] is False and piece["threads"] == 2
    )
    assert piece["cpu"] and piece["cpu_capability"] and piece["torch"] == torch.__version__.split("+")[0]


def test_each_stage_keeps_its_best_phase_and_a_worse_later_one_does_not_replace_it(
    tmp_path: Path, monkeypatch
) -> None:
    from signnav.models import StartModel

    config = TrainConfig(data=str(tmp_path), out=str(tmp_path), model_overrides=TINY)
    model = StartModel(config.model_config())
    scores = iter([0.5, 0.3, 0.6, 0.4])  # teacher-e0, teacher-e1, dagger-1, dagger-2
    monkeypatch.setattr(training, "score_policy", lambda *a, **k: {"sr": next(scores), "spl": 0.0})
    progress = {"updates": 0}
    for phase in [("teacher", 0, 0), ("teacher", 0, 1), ("dagger", 1, 0), ("dagger", 2, 0)]:
        training._finish_phase(tmp_path, config, training.Phase(*phase), model, progress, None)
    kept = {
        name: load_checkpoint(tmp_path / f"{name}.safetensors")[1]["phase"]
        for name in ("teacher", "dagger", "best")
    }
    assert kept == {"teacher": "teacher-e0", "dagger": "dagger-1-e0", "best": "dagger-1-e0"}
    # A run begun before dagger.safetensors was kept, whose best is a DAgger phase: its copy starts the file.
    (tmp_path / "dagger.safetensors").unlink()
    older = {k: v for k, v in progress.items() if k != "best_dagger"}
    training._keep_best_dagger(tmp_path, older)
    assert (tmp_path / "dagger.safetensors").read_bytes() == (tmp_path / "best.safetensors").read_bytes()
    assert older["best_dagger"]["phase"] == "dagger-1-e0"


def test_dagger_mixes_by_p_to_the_i() -> None:
    assert [beta(i, 0.75) for i in range(3)] == [1.0, 0.75, 0.5625]


def test_dagger_warmup_ramps_daggers_rate_from_its_first_update_then_holds_it(tmp_path: Path) -> None:
    config = TrainConfig(data=str(tmp_path), out=str(tmp_path / "run"), lr=1e-3, dagger_lr_scale=0.3)
    dagger = training.Phase("dagger", 1, 0)
    rates = [training.learning_rate(u, dagger, config, 1) for u in (0, 49, 500)]
    assert rates == pytest.approx([3e-4] * 3)  # the default: no warm-up, as every earlier recipe ran
    warm = replace(config, dagger_warmup_updates=50)
    rates = [training.learning_rate(u, dagger, warm, 1) for u in (0, 24, 49, 50, 500)]
    assert rates == pytest.approx([3e-4 / 50, 3e-4 / 2, 3e-4, 3e-4, 3e-4])
    with pytest.raises(SignnavError, match="dagger_warmup_updates"):
        replace(config, dagger_warmup_updates=-1)


def test_another_run_in_the_folder_and_bad_fields_are_one_line(
    tiny_dataset: Path, tmp_path: Path, capsys
) -> None:
    out = tmp_path / "run"
    training.train(_config(tiny_dataset, out, teacher_epochs=0, dagger_iterations=0))
    with pytest.raises(SignnavError, match="another training run"):
        training.train(_config(tiny_dataset, out, teacher_epochs=0, dagger_iterations=0, lr=1e-3))
    for argv, expected in [
        (["--set", "nonsense=1"], "unknown training config field"),
        (["--set", "teacher_epochs=-1"], "teacher_epochs must be an integer >= 0"),
        (["--model-set", "hidden_size=7"], "model_overrides"),
        (["--config", "huge"], "unknown START preset"),
        (["--set", 'oracle_overrides={"look_ahead": 1}'], "oracle_overrides: unknown field(s) look_ahead"),
        (["--set", 'oracle_overrides={"lookahead_m": -1}'], "OracleConfig.lookahead_m must be in"),
        (["--set", "ema_decay=1.0"], "ema_decay must be in (0, 1)"),
        (["--set", "mirror=1.5"], "mirror must be in [0.0, 1.0], got 1.5"),
        (["--set", "mirror=half"], "mirror must be in [0.0, 1.0], got half"),
    ]:
        code = main(["train", "--data", str(tiny_dataset), "--out", str(tmp_path / "x"), *argv, "--quiet"])
        err = capsys.readouterr().err.strip()
        assert code == 2 and expected in err and "\n" not in err, err
    assert not (tmp_path / "x").exists()


def test_mirror_reaches_the_batches_a_run_trains_on(tiny_dataset: Path, tmp_path: Path) -> None:
    from safetensors.torch import load_file

    plain = training.train(_config(tiny_dataset, tmp_path / "plain", stage="teacher", max_updates=2))
    mirrored = training.train(
        _config(tiny_dataset, tmp_path / "mirror", stage="teacher", max_updates=2, mirror=1.0)
    )
    assert plain["updates"] == mirrored["updates"] == 2
    record = json.loads((tmp_path / "mirror" / "config.json").read_text())
    assert record["key"]["mirror"] == 1.0
    progress = json.loads((tmp_path / "mirror" / "progress.json").read_text())
    assert progress["batches"]["mirror"] == 1.0  # a resumed piece mirrors the same pieces
    weights = [load_file(next((tmp_path / run).glob("last-*.safetensors"))) for run in ("plain", "mirror")]
    assert any(not torch.equal(weights[0][k], weights[1][k]) for k in weights[0])


def test_dagger_updates_caps_each_dagger_epoch(tiny_dataset: Path, tmp_path: Path) -> None:
    teacher_only = training.train(_config(tiny_dataset, tmp_path / "t", stage="teacher"))
    summary = training.train(_config(tiny_dataset, tmp_path / "run", dagger_iterations=2, dagger_updates=1))
    assert summary["finished"] and summary["updates"] == teacher_only["updates"] + 2  # one per iteration


def test_dagger_step_limit_ends_dagger_episodes_at_that_many_times_the_experts_count(
    tiny_dataset: Path, tmp_path: Path
) -> None:
    from signnav.env.data import Dataset
    from signnav.sim.agent import MotionConfig
    from signnav.sim.simulator import oracle_step_count
    from signnav.training.store import FrameStore

    out = tmp_path / "run"
    training.train(_config(tiny_dataset, out, dagger_p=0.01, dagger_step_limit=1.0, dagger_updates=1))
    episodes = {e.episode_id: e for e in Dataset(tiny_dataset).episodes("train")}
    store = FrameStore(out / "frames")
    limits = {i: oracle_step_count(episodes[i], MotionConfig()) for i in store.episode_ids("dagger-1")}
    lengths = {e.episode_id: e.length for e in store.entries if e.tag == "dagger-1"}
    assert all(lengths[i] <= limits[i] for i in limits), (lengths, limits)
    # The expert's own episodes are not cut: some run past that count.
    expert = {e.episode_id: e.length for e in store.entries if e.tag == "expert"}
    assert any(n > oracle_step_count(episodes[i], MotionConfig()) for i, n in expert.items())
    with pytest.raises(SignnavError, match="dagger_step_limit must be in"):
        _config(tiny_dataset, out, dagger_step_limit=0.5)


def test_dagger_off_path_m_cuts_daggers_episodes_not_the_experts(tiny_dataset: Path, tmp_path: Path) -> None:
    """Replaying the run's stored episodes: each of DAgger's ends at its first step more than the limit off
    the reference path (some do), the expert's walk on past such steps to their STOP."""
    from signnav.env.data import Dataset
    from signnav.sim.simulator import Simulator
    from signnav.training.store import FrameStore

    limit = 0.02  # the tiny preset's expert keeps within about 0.06 m of its path; DAgger's mix strays
    out = tmp_path / "run"
    training.train(_config(tiny_dataset, out, dagger_p=0.5, dagger_off_path_m=limit, dagger_updates=1))
    store = FrameStore(out / "frames")
    dataset = Dataset(tiny_dataset)
    episodes = {e.episode_id: e for e in dataset.episodes("train")}

    def distances(entry) -> list[float]:  # after each executed action (no actuation noise by default)
        episode = episodes[entry.episode_id]
        sim = Simulator(store.sim)
        sim.reset(dataset.assets(episode.scene_id, store.sim), episode)
        after = []
        for action in store.action_arrays(entry.index)["actions"]:
            sim.step(int(action))
            after.append(sim.distance_to_path())
        return after

    walks = {tag: [distances(e) for e in store.entries if e.tag == tag] for tag in ("expert", "dagger-1")}
    assert walks["dagger-1"] and all(max(d[:-1], default=0.0) <= limit for d in walks["dagger-1"])
    assert any(d[-1] > limit for d in walks["dagger-1"])  # some were cut there
    assert any(max(d[:-1], default=0.0) > limit for d in walks["expert"])  # the expert's were not
    with pytest.raises(SignnavError, match="dagger_off_path_m must be in"):
        _config(tiny_dataset, out, dagger_off_path_m=0.0)


def test_dagger_settings_may_change_until_dagger_begins(tiny_dataset: Path, tmp_path: Path) -> None:
    out = tmp_path / "run"
    training.train(_config(tiny_dataset, out, stage="teacher"))
    with pytest.raises(SignnavError, match="another training run .*teacher_epochs"):
        training.train(_config(tiny_dataset, out, stage="teacher", teacher_epochs=2))
    # A field added to TrainConfig since a run began takes its default there.
    record = json.loads((out / "config.json").read_text())
    del record["key"]["dagger_updates"]
    (out / "config.json").write_text(json.dumps(record))
    training.train(_config(tiny_dataset, out, stage="teacher"))
    summary = training.train(_config(tiny_dataset, out, dagger_p=0.5, dagger_updates=1))
    assert summary["finished"]
    assert json.loads((out / "config.json").read_text())["key"]["dagger_p"] == 0.5
    with pytest.raises(SignnavError, match="another training run .*dagger_p"):
        training.train(_config(tiny_dataset, out, dagger_p=0.75, dagger_updates=1))


def test_a_finished_run_extended_by_a_dagger_iteration_matches_one_planned_with_it(
    tiny_dataset: Path, tmp_path: Path
) -> None:
    extended, planned = tmp_path / "extended", tmp_path / "planned"
    training.train(_config(tiny_dataset, extended, dagger_updates=1))
    with pytest.raises(SignnavError, match="another training run .*dagger_p"):
        training.train(_config(tiny_dataset, extended, dagger_updates=1, dagger_iterations=2, dagger_p=0.5))
    summary = training.train(_config(tiny_dataset, extended, dagger_updates=1, dagger_iterations=2))
    assert summary["finished"]
    training.train(_config(tiny_dataset, planned, dagger_updates=1, dagger_iterations=2))
    phases = [json.loads(line)["phase"] for line in (extended / "history.jsonl").read_text().splitlines()]
    assert phases == ["teacher-e0", "dagger-1-e0", "dagger-2-e0"]
    (last,) = (path.name for path in extended.glob("last-*.safetensors"))
    assert [path.name for path in planned.glob("last-*.safetensors")] == [last]
    a, b = _weights(extended / last), _weights(planned / last)
    assert all(torch.equal(a[k], b[k]) for k in a)
    with pytest.raises(SignnavError, match="iteration 2 has begun; dagger_iterations must be at least 2"):
        training.train(_config(tiny_dataset, extended, dagger_updates=1, dagger_iterations=1))


def test_a_run_can_start_from_a_checkpoints_weights(tiny_dataset: Path, tmp_path: Path, capsys) -> None:
    first = tmp_path / "first"
    training.train(_config(tiny_dataset, first, stage="teacher"))
    start = first / "best.safetensors"
    out = tmp_path / "tuned"
    summary = training.train(
        _config(tiny_dataset, out, init=str(start), teacher_epochs=0, dagger_iterations=1, dagger_updates=1)
    )
    assert summary["finished"] and summary["updates"] == 1
    # DAgger's first collection ran the weights the run started from: the checkpoint's.
    a, b = _weights(start), _weights(out / "policy-dagger-1.safetensors")
    assert all(torch.equal(a[k], b[k]) for k in a)
    with pytest.raises(SignnavError, match="model config is not the run's .*hidden_size"):
        training.train(
            _config(
                tiny_dataset, tmp_path / "other", init=str(start), model_overrides={**TINY, "hidden_size": 16}
            )
        )
    # From the command line, the checkpoint's model config is taken when none is given.
    argv = ["train", "--data", str(tiny_dataset), "--out", str(tmp_path / "cli"), "--init", str(start)]
    argv += ["--set", "teacher_epochs=0", "--set", "dagger_iterations=0", "--workers", "1", "--quiet"]
    assert main(argv) == 0
    capsys.readouterr()
    recorded = json.loads((tmp_path / "cli" / "config.json").read_text())
    assert recorded["model"]["hidden_size"] == 32 and recorded["config"]["init"] == str(start)


def test_dagger_expert_episodes_limits_the_experts_share_of_a_dagger_epoch(
    tiny_dataset: Path, tmp_path: Path, monkeypatch
) -> None:
    from signnav.training import batches as batches_module

    seen: list[tuple[str, ...]] = []
    original = batches_module.EpisodeBatches.__init__

    def recording(self, store, *args, **kwargs) -> None:
        original(self, store, *args, **kwargs)
        tags = {e.index: e.tag for e in store.entries}
        seen.append(tuple(sorted(tags[p.entry] for p in self.pieces if p.start == 0)))

    monkeypatch.setattr(batches_module.EpisodeBatches, "__init__", recording)
    summary = training.train(_config(tiny_dataset, tmp_path / "run", dagger_expert_episodes=2))
    assert summary["finished"]
    teacher, dagger = seen[0], seen[-1]
    assert teacher == ("expert",) * 6  # teacher forcing: every train episode
    assert dagger == ("dagger-1",) * 3 + ("expert",) * 2  # the iteration's 3 and 2 of the expert's 6
    with pytest.raises(SignnavError, match="dagger_expert_episodes"):
        _config(tiny_dataset, tmp_path / "x", dagger_expert_episodes=0)


def test_dagger_from_a_checkpoint_renders_the_experts_share_each_iteration(
    tiny_dataset: Path, tmp_path: Path, monkeypatch
) -> None:
    from signnav.training.store import FrameStore

    first = tmp_path / "first"
    training.train(_config(tiny_dataset, first, stage="teacher"))
    out = tmp_path / "tuned"
    config = _config(
        tiny_dataset,
        out,
        init=str(first / "best.safetensors"),
        teacher_epochs=0,
        dagger_iterations=2,
        dagger_updates=1,
        dagger_expert_episodes=2,
    )
    assert training.train(config)["finished"]
    entries = FrameStore(out / "frames").entries
    expert = [e.episode_id for e in entries if e.tag == "expert"]
    # Two new expert episodes an iteration, none twice, all of the run's train episodes.
    assert len(expert) == 4 and len(set(expert)) == 4
    assert set(expert) <= set(training._train_ids(config))
    assert [e.tag for e in entries].count("dagger-1") == 3 and [e.tag for e in entries].count("dagger-2") == 3
    # Collected with beta 1: the expert's own episodes, as a teacher stage stores them.
    teacher = {e.episode_id: e.length for e in FrameStore(first / "frames").entries if e.tag == "expert"}
    assert all(e.length == teacher[e.episode_id] for e in entries if e.tag == "expert")
    # A run killed once the expert's share is stored has begun DAgger: its DAgger settings are fixed.
    killed = replace(config, out=str(tmp_path / "killed"))
    original = FrameStore.add

    def add_then_killed(self, sequences, tag="expert"):
        original(self, sequences, tag=tag)
        raise KeyboardInterrupt

    monkeypatch.setattr(FrameStore, "add", add_then_killed)
    with pytest.raises(KeyboardInterrupt):
        training.train(killed)
    monkeypatch.undo()
    assert {e.tag for e in FrameStore(tmp_path / "killed" / "frames").entries} == {"expert"}
    with pytest.raises(SignnavError, match="another training run .*dagger_expert_episodes"):
        training.train(replace(killed, dagger_expert_episodes=3))


def test_oracle_overrides_set_the_expert_whose_actions_are_learnt(tiny_dataset: Path, tmp_path: Path) -> None:
    from signnav.sim.oracle import OracleConfig
    from signnav.training.store import FrameStore

    smooth = {"lookahead_m": 1.0, "heading_slack": 0.1745}
    config = _config(tiny_dataset, tmp_path / "smooth", oracle_overrides=smooth, stage="teacher")
    training.train(config)
    training.train(_config(tiny_dataset, tmp_path / "default", stage="teacher"))
    stored, default = FrameStore(tmp_path / "smooth" / "frames"), FrameStore(tmp_path / "default" / "frames")
    assert stored.sim.oracle == OracleConfig(**smooth) and default.sim.oracle == OracleConfig()
    # the same episodes, labelled by two experts: the smoother one changes action less often
    changes = [
        sum(int((s.oracle_actions[1:] != s.oracle_actions[:-1]).sum()) for s in store)
        for store in (stored, default)
    ]
    assert [len(store) for store in (stored, default)] == [6, 6] and changes[0] < changes[1]
    with pytest.raises(SignnavError, match="another training run"):
        training.train(_config(tiny_dataset, tmp_path / "smooth", stage="teacher"))


def test_alternative_labels_train_on_the_experts_second_opinion_too(
    tiny_dataset: Path, tmp_path: Path, monkeypatch
) -> None:
    import signnav.models

    passed: list = []
    real = signnav.models.action_loss

    def loss(logits, actions, weights, mask, alternatives=None):
        passed.append((actions.clone(), None if alternatives is None else alternatives.clone(), mask.clone()))
        return real(logits, actions, weights, mask, alternatives)

    monkeypatch.setattr(signnav.models, "action_loss", loss)
    training.train(_config(tiny_dataset, tmp_path / "plain", stage="teacher", max_updates=2))
    assert len(passed) == 2 and all(alternatives is None for _, alternatives, _ in passed)
    passed.clear()
    run = tmp_path / "either"
    training.train(_config(tiny_dataset, run, stage="teacher", alternative_labels=True, max_updates=2))
    assert len(passed) == 2 and all(alternatives is not None for _, alternatives, _ in passed)
    differ = sum(int(((a != b) & m).sum()) for a, b, m in passed)
    assert differ > 0  # the second opinions are not the actions everywhere
    # Stores from before second opinions were recorded (no flags, no alternative_slack in their SimConfig):
    # a run without alternative_labels resumes on one; a run with them stops with one line, not a silent CE.
    for folder in (tmp_path / "plain", run):
        index = json.loads((folder / "frames" / "index.json").read_text())
        for shard in index["shards"]:
            shard.pop("alternatives")
        del index["sim"]["oracle"]["alternative_slack"]
        (folder / "frames" / "index.json").write_text(json.dumps(index))
    resumed = training.train(_config(tiny_dataset, tmp_path / "plain", stage="teacher", max_updates=1))
    assert resumed["updates"] == 3
    with pytest.raises(SignnavError, match="collected before signnav recorded the expert's second opinion"):
        training.train(_config(tiny_dataset, run, stage="teacher", alternative_labels=True))


def test_ema_decay_scores_keeps_and_resumes_the_moving_average_of_the_weights(
    tiny_dataset: Path, tmp_path: Path, monkeypatch
) -> None:
    decay, seen = 0.6, []
    real = training._update

    def recording(model, *args, **kwargs):
        loss = real(model, *args, **kwargs)
        seen.append({k: v.detach().clone() for k, v in model.state_dict().items()})
        return loss

    monkeypatch.setattr(training, "_update", recording)
    whole = tmp_path / "whole"
    training.train(_config(tiny_dataset, whole, dagger_iterations=0, teacher_epochs=2, ema_decay=decay))
    averages = [dict(seen[0])]  # the first update's weights, then ema = decay * ema + (1 - decay) * weights
    for weights in seen[1:]:
        averages.append({k: decay * averages[-1][k] + (1 - decay) * weights[k] for k in weights})
    tag = json.loads((whole / "progress.json").read_text())["tag"]
    assert sorted(p.name for p in whole.glob("ema-*")) == [f"ema-{tag}.safetensors"]  # old ones removed
    last_average = _weights(whole / f"ema-{tag}.safetensors")
    assert all(torch.allclose(last_average[k], averages[-1][k], atol=1e-6) for k in last_average)
    assert not all(torch.equal(last_average[k], v) for k, v in seen[-1].items())
    kept, extra = load_checkpoint(whole / "teacher.safetensors")  # the average is what was scored and kept
    kept = kept.state_dict()
    assert all(torch.allclose(kept[k], averages[extra["updates"] - 1][k], atol=1e-6) for k in kept)
    # Killed after five updates and resumed: the same average as the run that was not.
    pieces = tmp_path / "pieces"
    monkeypatch.setattr(training, "_update", _killed_after(5, real))
    with pytest.raises(KeyboardInterrupt):
        training.train(_config(tiny_dataset, pieces, dagger_iterations=0, teacher_epochs=2, ema_decay=decay))
    monkeypatch.setattr(training, "_update", real)
    training.train(_config(tiny_dataset, pieces, dagger_iterations=0, teacher_epochs=2, ema_decay=decay))
    resumed = _weights(pieces / "teacher.safetensors")
    assert all(torch.equal(kept[k], resumed[k]) for k in kept)


def _held_forward_pairs(sequence) -> int:
    """Two forward steps running, neither of which moved the agent (the depth the same after each)."""
    from signnav.geometry import Action
    from signnav.observation import depth_thumbnail, held_still

    thumbs = [depth_thumbnail(d[..., 0].astype(np.float32)) for d in sequence.depth]
    held = [
        int(a) == int(Action.MOVE_FORWARD) and held_still(thumbs[t + 1], thumbs[t])
        for t, a in enumerate(sequence.actions[:-1])
    ]
    return sum(a and b for a, b in zip(held[:-1], held[1:], strict=True))


def _forward_checkpoint(folder: Path) -> Path:
    """A tiny START that always drives on, turning left as its second choice."""
    from signnav.models import StartModel, save_checkpoint, start_config

    torch.manual_seed(0)
    model = StartModel(start_config("small", **TINY))
    with torch.no_grad():
        model.head[-1].bias.copy_(torch.tensor([0.0, 50.0, 20.0, 10.0]))
    path = folder / "forward.safetensors"
    save_checkpoint(path, model)
    return path


def _one_dagger_iteration(data: Path, out: Path, init: Path, agent=None, **changes):
    """One DAgger iteration from ``init`` with the policy driving (a tiny step, so the weights stay): the
    episodes it collected and its val_seen score."""
    from signnav.training.store import FrameStore

    config = _config(
        data,
        out,
        init=str(init),
        teacher_epochs=0,
        dagger_p=0.0,
        dagger_updates=1,
        lr=1e-7,
        dagger_step_limit=2.0,
        **changes,
    )
    assert training.train(config, agent=agent)["finished"]
    store = FrameStore(out / "frames")
    collected = [store[e.index] for e in store.entries if e.tag == "dagger-1"]
    scores = [json.loads(line) for line in (out / "history.jsonl").read_text().splitlines()]
    return collected, scores[-1]


def test_unstick_runs_the_wall_reflex_in_daggers_collection_and_in_scoring(
    tiny_dataset: Path, tmp_path: Path, capsys
) -> None:

    init = _forward_checkpoint(tmp_path)
    runs = {}
    for unstick in (False, True):
        collected, score = _one_dagger_iteration(
            tiny_dataset, tmp_path / f"unstick-{unstick}", init, unstick=unstick
        )
        runs[unstick] = (sum(_held_forward_pairs(s) for s in collected), score)
    # DAgger's own episodes: the bare policy presses on into a wall; the reflex never drives into one twice.
    assert runs[False][0] > 0 and runs[True][0] == 0
    # The val_seen scoring runs the reflex too: the same weights end their episodes elsewhere.
    left = [runs[unstick][1]["distance_left_m"] for unstick in (False, True)]
    assert all(np.isfinite(left)) and left[0] != left[1]
    code = main(["train", "--data", str(tiny_dataset), "--out", str(tmp_path / "x"), "--set", "unstick=2"])
    err = capsys.readouterr().err.strip()
    assert code == 2 and "unstick must be true or false" in err and "\n" not in err


def test_deployed_agent_collects_and_scores_with_the_start_agent(
    tiny_dataset: Path, tmp_path: Path, capsys
) -> None:
    """With ``deployed_agent`` DAgger's episodes are the START agent's (the rule agent explores until the
    first hint, so each recorded episode starts at a frame with a hint in view, START_ACTION before it; its
    wall reflex leaves a wall the bare policy presses on into), and val_seen is scored by it: the same
    weights end their episodes elsewhere than the bare policy's."""

    init = _forward_checkpoint(tmp_path)
    from signnav.agents.start import StartAgent

    with pytest.raises(SignnavError, match="deployed_agent needs the agent that collects"):
        _one_dagger_iteration(tiny_dataset, tmp_path / "no-agent", init, deployed_agent=True)
    runs = {
        deployed: _one_dagger_iteration(
            tiny_dataset,
            tmp_path / f"deployed-{deployed}",
            init,
            agent=StartAgent if deployed else None,
            deployed_agent=deployed,
        )
        for deployed in (False, True)
    }
    bare, agent = runs[False][0], runs[True][0]
    assert len(bare) == 3  # every episode, from its first step
    assert 0 < len(agent) <= 3
    for sequence in agent:
        assert sequence.previous_actions[0] == 4 and sequence.hint_visible[0] == 1
    # The agent's wall reflex drives: it never presses on into a wall, as the bare policy does.
    assert sum(_held_forward_pairs(s) for s in bare) > 0
    assert sum(_held_forward_pairs(s) for s in agent) == 0
    # The episodes the model saw no frame of are written down, so that a resumed run does not run them again.
    empty = json.loads((tmp_path / "deployed-True" / "empty-dagger-1.json").read_text())["episode_ids"]
    assert sorted([s.episode_id for s in agent] + empty) == sorted(s.episode_id for s in bare)
    left = [runs[deployed][1]["distance_left_m"] for deployed in (False, True)]
    assert all(np.isfinite(left)) and left[0] != left[1]
    code = main(
        ["train", "--data", str(tiny_dataset), "--out", str(tmp_path / "x"), "--set", "deployed_agent=1"]
    )
    err = capsys.readouterr().err.strip()
    assert code == 2 and "deployed_agent must be true or false" in err and "\n" not in err


def test_train_episodes_limits_teacher_forcing_when_the_store_holds_more(
    tiny_dataset: Path, tmp_path: Path, monkeypatch
) -> None:
    from signnav.training import batches as batches_module
    from signnav.training.store import FrameStore

    bigger = tmp_path / "six"
    training.train(_config(tiny_dataset, bigger, stage="teacher", max_updates=1))
    run = tmp_path / "three"
    real = training._update
    monkeypatch.setattr(training, "_update", _killed_after(0, real))
    with pytest.raises(KeyboardInterrupt):
        training.train(_config(tiny_dataset, run, stage="teacher", train_episodes=3))
    monkeypatch.setattr(training, "_update", real)
    # The run's store is given the other run's episodes too, as a store shared with a bigger run would be.
    store, six = FrameStore(run / "frames"), FrameStore(bigger / "frames")
    mine = {e.episode_id for e in store.entries}
    assert len(mine) == 3 and mine < {e.episode_id for e in six.entries}
    store.add([six[e.index] for e in six.entries if e.episode_id not in mine])
    assert len(FrameStore(run / "frames")) == 6

    seen: list[set[int]] = []
    original = batches_module.EpisodeBatches.__init__

    def recording(self, store, *args, **kwargs) -> None:
        original(self, store, *args, **kwargs)
        ids = {e.index: e.episode_id for e in store.entries}
        seen.append({ids[p.entry] for p in self.pieces})

    monkeypatch.setattr(batches_module.EpisodeBatches, "__init__", recording)
    training.train(_config(tiny_dataset, run, stage="teacher", train_episodes=3))
    assert seen and all(episodes == mine for episodes in seen)


def test_a_model_with_hint_memory_trains_on_whole_episodes(tiny_dataset: Path, tmp_path: Path, monkeypatch):
    """Its memory reaches back to the episode's first step when it runs, so its pieces are not cut."""
    from signnav.training import batches as batches_module

    pieces: list[tuple[int, int, int]] = []
    original = batches_module.EpisodeBatches.__init__

    def recording(self, store, *args, **kwargs) -> None:
        original(self, store, *args, **kwargs)
        lengths = {e.index: e.length for e in store.entries}
        pieces.extend((p.start, p.end, lengths[p.entry]) for p in self.pieces)

    monkeypatch.setattr(batches_module.EpisodeBatches, "__init__", recording)
    for memory in (False, True):
        pieces.clear()
        model = {**TINY, "hint_memory": memory}
        training.train(
            _config(
                tiny_dataset,
                tmp_path / str(memory),
                stage="teacher",
                max_len=8,
                model_overrides=model,
                max_updates=1,
            )
        )
        assert pieces and max(length for _, _, length in pieces) > 8
        whole = all(start == 0 and end == length for start, end, length in pieces)
        assert whole == memory


def test_train_only_trains_the_parameters_it_names_and_keeps_the_rest(
    tiny_dataset: Path, tmp_path: Path, capsys
) -> None:
    first = tmp_path / "first"
    training.train(_config(tiny_dataset, first, stage="teacher", max_updates=2))
    start = next(first.glob("last-*.safetensors"))
    out = tmp_path / "head"
    training.train(
        _config(
            tiny_dataset,
            out,
            init=str(start),
            teacher_epochs=0,
            dagger_iterations=1,
            dagger_updates=3,
            train_only="head.,temporal_norm",
        )
    )
    before, after = _weights(start), _weights(next(out.glob("last-*.safetensors")))
    changed = {k for k in before if not torch.equal(before[k], after[k])}
    assert changed and all(k.startswith(("head.", "temporal_norm")) for k in changed), changed
    assert any(k.startswith("head.") for k in changed)
    recorded = json.loads((out / "config.json").read_text())
    assert recorded["config"]["train_only"] == ["head.", "temporal_norm"]
    # A prefix that names no parameter is one line, before any folder is made.
    argv = ["train", "--data", str(tiny_dataset), "--out", str(tmp_path / "x"), "--quiet"]
    assert main([*argv, "--set", "train_only=memory_"]) == 2
    err = capsys.readouterr().err.strip()
    assert "train_only: 'memory_' names no parameter" in err and "\n" not in err, err
    assert not (tmp_path / "x").exists()
