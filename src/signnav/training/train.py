"""``signnav train``: START by teacher forcing with inflection weighting, then DAgger (the paper's section V).

The run is a list of phases: ``teacher_epochs`` epochs over the expert's episodes, then, for DAgger iteration
i = 1..n, a collection of ``dagger_episodes`` train episodes whose executed action is the expert's with
probability ``dagger_p ** i`` and the policy's otherwise (the expert's action recorded at every visited
state), added to everything collected before, and ``dagger_epochs`` epochs over the aggregate. After every
phase the policy runs ``val_episodes`` val_seen episodes; the best checkpoint by SR (then SPL) is kept as
``best.safetensors`` (val_unseen is never looked at). The best of the teacher-forcing phases is also kept as
``teacher.safetensors`` and the best of DAgger's as ``dagger.safetensors``, so that the two stages can be
compared (the paper's Table IV). With ``ema_decay`` the run keeps a moving average of the weights, and the
average is what is scored, kept and collects DAgger's episodes.

Run folder::

    RUN/config.json              the TrainConfig and the model's config
    RUN/frames/                  the collected episodes (a FrameStore: collected once, reused when resumed)
    RUN/progress.json            where the run is; last-*.safetensors, optimizer-*.safetensors: its state
    RUN/ema-*.safetensors        the moving average of the weights, with ``ema_decay``
    RUN/best.safetensors         the model chosen on val_seen; teacher.safetensors: the best before DAgger,
                                 dagger.safetensors: the best of DAgger's phases
    RUN/history.jsonl            each phase's val_seen scores and losses
    RUN/pieces.jsonl             each piece the run was made in: when it began, from which update, on what
                                 CPU, threads and float (bf16 ``None`` is decided again by each piece's CPU)
    RUN/tensorboard/             loss, learning rate, val_seen scores (``tensorboard --logdir RUN``)
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import torch

from signnav.errors import SignnavError
from signnav.fileio import atomic_write_bytes, make_folder, read_json_object, write_json
from signnav.training import checkpoints
from signnav.training.config import DAGGER_FIELDS, HOW_IT_RUNS, TrainConfig
from signnav.training.replicas import Replicas
from signnav.training.selection import score_policy

# Updates between handing freed heap pages back to the kernel (signnav.models.memory): the heap, kept, grows
# by the holes an update's blocks leave; released every 10 updates, a small run held 7.5 GB where glibc's
# default held 5.7 (benchmarks/README.md "Memory allocator"), and only the update after each release faults
# its pages in again.
RELEASE_EVERY = 10


@dataclass(frozen=True)
class Phase:
    """One step of the run's plan: an epoch of teacher forcing, or an epoch of DAgger iteration
    ``iteration``."""

    kind: str  # "teacher" or "dagger"
    iteration: int  # 0 for teacher forcing
    epoch: int

    @property
    def name(self) -> str:
        return (
            f"teacher-e{self.epoch}" if self.kind == "teacher" else f"dagger-{self.iteration}-e{self.epoch}"
        )


def plan(config: TrainConfig) -> list[Phase]:
    """The phases of a run, in order."""
    phases = (
        [Phase("teacher", 0, e) for e in range(config.teacher_epochs)] if config.stage != "dagger" else []
    )
    if config.stage != "teacher":
        phases += [
            Phase("dagger", i, e)
            for i in range(1, config.dagger_iterations + 1)
            for e in range(config.dagger_epochs)
        ]
    return phases


def learning_rate(update: int, phase: Phase, config: TrainConfig, updates_in_stage: int) -> float:
    """Linear warm-up to ``lr``, then cosine decay to a tenth over teacher forcing; DAgger at a constant
    ``dagger_lr_scale * lr``, after a linear warm-up over its first ``dagger_warmup_updates``."""
    if phase.kind == "dagger":
        warm = min(1.0, (update + 1) / config.dagger_warmup_updates) if config.dagger_warmup_updates else 1.0
        return config.lr * config.dagger_lr_scale * warm
    if update < config.warmup_updates:
        return config.lr * (update + 1) / config.warmup_updates
    progress = min(1.0, (update - config.warmup_updates) / max(1, updates_in_stage - config.warmup_updates))
    return config.lr * (0.1 + 0.9 * 0.5 * (1.0 + math.cos(math.pi * progress)))


def train(config: TrainConfig, agent: Callable[[str], Any] | None = None) -> dict[str, Any]:
    """Run (or resume) the training of ``config``; returns the run's summary (see the module).

    ``agent`` makes the deployed agent from a checkpoint's path, for ``config.deployed_agent`` (a picklable
    callable, e.g. the class :class:`signnav.agents.start.StartAgent`, which ``signnav train`` passes; the
    agents are a stage above training, so the run is handed it).

    ``stage="teacher"`` stops after the teacher-forcing phases; ``"dagger"`` goes on from there (the run
    folder must have finished them); ``"all"`` runs both. Under ``torchrun`` (``WORLD_SIZE`` > 1) every
    process trains a replica on its share of each round of batches (DDP, gloo on CPUs, NCCL on GPUs), and
    the first alone collects, chooses on val_seen and writes checkpoints."""
    import numba

    from signnav.models.memory import keep_freed_memory, release_freed_memory
    from signnav.models.precision import use_bf16
    from signnav.training.store import FrameStore

    if config.deployed_agent and not callable(agent):
        raise SignnavError(
            "deployed_agent needs the agent that collects: train(config, agent=StartAgent) "
            "(signnav train passes it)"
        )
    keep_freed_memory()
    torch.set_num_threads(config.threads)
    bf16 = use_bf16(config.bf16)  # None: as the CPU allows (signnav.models.precision)
    numba.set_num_threads(1)
    if config.train_only:  # a prefix that names no parameter fails before the run folder is made
        from signnav.models import StartModel

        with torch.device("meta"):
            _trained_parameters(StartModel(config.model_config()), config.train_only)
    group = Replicas.start()
    out = make_folder(config.out, "run folder")
    if group.first:
        _check_run_folder(out, config)
    group.barrier()
    phases = plan(config)
    train_ids = _train_ids(config)
    resumed = checkpoints.load_run(out, lambda m: _optimizer(m, config))
    if resumed is None:
        torch.manual_seed(config.seed)
        from signnav.models import StartModel

        model = StartModel(config.model_config())
        if config.init is not None:
            _start_from(model, config.init)
        optimizer = _optimizer(model, config)
        progress: dict[str, Any] = {
            "phase": 0,
            "updates": 0,
            "stage_updates": 0,
            "batches": None,
            "best": None,
        }
    else:
        model, optimizer, progress = resumed
    average = _moving_average(model, config, out, progress if resumed is not None else None)
    policy = model if average is None else average.module  # what is scored, kept and collects
    teacher_phases = sum(p.kind == "teacher" for p in phases)
    if config.stage == "dagger" and progress["phase"] < teacher_phases:
        raise SignnavError(f"{out}: teacher forcing is not finished; run --stage teacher (or all) first")
    end = teacher_phases if config.stage == "teacher" else len(phases)
    if config.alternative_labels and (out / "frames" / "index.json").is_file():
        from signnav.training.store import FrameStore

        if not FrameStore(out / "frames").alternatives_recorded:
            raise SignnavError(
                f"{out / 'frames'}: episodes collected before signnav recorded the expert's second opinion, "
                "so alternative_labels has nothing to learn from; start a new run folder"
            )
    if group.first and progress["phase"] < end:  # a finished run (or stage) run again trains nothing
        _record_piece(out, progress["updates"], bf16, config, group.world)
    if group.first and resumed is not None:
        _keep_best_dagger(out, progress)
    trained = group.wrap(model)
    writer = _tensorboard(out) if group.first else None
    done_updates = 0
    while progress["phase"] < end:
        phase = phases[progress["phase"]]
        if group.first:
            _collect(
                FrameStore(out / "frames", config.data, "train", _sim(config)),
                config,
                phase,
                train_ids,
                out,
                policy,
                agent,
            )
        group.barrier()
        store = FrameStore(out / "frames", data=config.data, split="train", sim=_sim(config))
        batches = _batches(store, config, phase, progress, (group.rank, group.world))
        stage_total = _stage_updates(store, config, phase, group.world)
        budget = _phase_budget(batches, config, phase)
        for batch in _bar(batches, budget, phase, config.progress and group.first):
            if batches.index > budget:  # this replica's round went past the phase's budget
                break
            lr = learning_rate(progress["stage_updates"], phase, config, stage_total)
            loss = _update(trained, optimizer, batch, lr, config, bf16)
            if average is not None:
                average.update_parameters(model)
                progress["averaged"] = int(average.n_averaged)
            progress["updates"] += 1
            progress["stage_updates"] += 1
            progress["batches"] = batches.state_dict()
            done_updates += 1
            if writer is not None:
                writer.add_scalar("train/loss", loss, progress["updates"])
                writer.add_scalar("train/lr", lr, progress["updates"])
            if progress["updates"] % config.checkpoint_every == 0 and group.first:
                checkpoints.save_run(out, model, optimizer, progress, _module(average))
            if progress["updates"] % RELEASE_EVERY == 0:
                release_freed_memory()
            if config.max_updates is not None and done_updates >= config.max_updates:
                if group.first:
                    checkpoints.save_run(out, model, optimizer, progress, _module(average))
                group.finish(out, model)
                return {
                    "finished": False,
                    "updates": progress["updates"],
                    "phase": phase.name,
                    "bf16": bf16,
                    "pieces": len(_pieces(out)),
                }
            if batches.index >= budget:
                break
        release_freed_memory()  # before the scoring and the next phase's collection, which hold no batches
        if group.first:
            _finish_phase(out, config, phase, policy, progress, writer, agent)
        progress["phase"] += 1
        progress["batches"] = None
        if phases[min(progress["phase"], len(phases) - 1)].kind != phase.kind:
            progress["stage_updates"] = 0
        if group.first:
            checkpoints.save_run(out, model, optimizer, progress, _module(average))
        group.barrier()
    group.finish(out, model)
    finished = progress["phase"] >= len(phases)
    return {
        "finished": finished,
        "updates": progress["updates"],
        "best": progress.get("best"),
        "bf16": bf16,
        "pieces": len(_pieces(out)),
    }


def _moving_average(model, config: TrainConfig, out: Path, progress: dict[str, Any] | None):
    """The moving average of the weights (``torch.optim.swa_utils.AveragedModel``, EMA), restored from the
    last checkpoint when the run resumes; None when ``ema_decay`` is None."""
    if config.ema_decay is None:
        return None
    from torch.optim.swa_utils import AveragedModel, get_ema_multi_avg_fn

    average = AveragedModel(model, multi_avg_fn=get_ema_multi_avg_fn(config.ema_decay), use_buffers=True)
    average.eval()
    if progress is not None:
        weights = checkpoints.load_average(out, progress)
        if weights is not None:
            average.module.load_state_dict(weights)
            average.n_averaged.fill_(int(progress.get("averaged", 0)))
    return average


def _module(average) -> torch.nn.Module | None:
    return None if average is None else average.module


def _phase_budget(batches, config: TrainConfig, phase: Phase) -> int:
    """The batches of the phase's epoch that it trains on: all of them, or in DAgger those of
    ``dagger_updates`` updates (a round of ``world`` batches an update under DDP)."""
    total = batches.batches_in_epoch(batches.epoch)
    if phase.kind == "dagger" and config.dagger_updates is not None:
        return min(total, config.dagger_updates * batches.world)
    return total


def _bar(batches, total: int, phase: Phase, show: bool):
    if not show:
        return batches
    from tqdm import tqdm

    world = batches.world  # a replica makes one update a round of that many batches
    return tqdm(
        batches,
        total=total // world,
        initial=batches.index // world,
        desc=phase.name,
        unit="update",
        dynamic_ncols=True,
    )


def _check_run_folder(out: Path, config: TrainConfig) -> None:
    """Refuse a folder that holds another run, or files that are not a run's; record this run's config.

    What the run computes must match the folder's run (a field added to TrainConfig since takes its default
    there); DAgger's fields (``DAGGER_FIELDS``) may still change while its DAgger stage has not begun, and
    ``dagger_iterations`` after it has (not below the iteration begun)."""
    path = out / "config.json"
    record = {"key": config.run_key(), "config": config.to_dict(), "model": config.model_config().to_dict()}
    if path.exists():
        earlier = read_json_object(path, "run config")
        stored = {**_default_key(), **(earlier.get("key") or {})}
        given = json.loads(json.dumps(config.run_key()))
        changed = sorted(
            k for k in set(stored) | set(given) if k not in HOW_IT_RUNS and stored.get(k) != given.get(k)
        )
        if not changed:
            return
        if not set(changed) <= set(DAGGER_FIELDS):
            raise _another_run(out, changed)
        begun = _dagger_iterations_begun(out, teacher_forcing=config.teacher_epochs > 0)
        if begun and changed != ["dagger_iterations"]:
            raise _another_run(out, changed)
        if begun and config.dagger_iterations < begun:
            raise SignnavError(
                f"{out}: DAgger iteration {begun} has begun; dagger_iterations must be at least {begun}"
            )
    elif any(out.iterdir()):
        raise SignnavError(f"{out}: holds files that are not a training run; use another folder")
    write_json(path, record)


def _start_from(model, path: str) -> None:
    """Load the weights of the checkpoint ``path`` into ``model``; SignnavError if its config is another."""
    from signnav.models import load_checkpoint

    start, _ = load_checkpoint(path)
    ours, theirs = model.config.to_dict(), start.config.to_dict()
    differ = sorted(k for k in ours if k != "hint_weights" and ours[k] != theirs.get(k))
    if differ:
        raise SignnavError(
            f"{path}: its model config is not the run's ({', '.join(differ[:3])} differ); "
            "leave out --config and --model-set to take the checkpoint's"
        )
    model.load_state_dict(start.state_dict())


def _default_key() -> dict[str, Any]:
    """The run key's fields at TrainConfig's defaults (those without a default left out)."""
    from dataclasses import MISSING, fields

    defaults: dict[str, Any] = {}
    for f in fields(TrainConfig):
        if f.default is not MISSING:
            defaults[f.name] = f.default
        elif f.default_factory is not MISSING:
            defaults[f.name] = f.default_factory()
    return json.loads(json.dumps(defaults))


def _another_run(out: Path, changed: list[str]) -> SignnavError:
    return SignnavError(
        f"{out}: holds another training run (its {', '.join(changed[:3])} differ); use another folder"
    )


def _dagger_iterations_begun(out: Path, teacher_forcing: bool) -> int:
    """The last DAgger iteration the run in ``out`` has begun (a policy saved for its collection, or its
    episodes in the store; in a run with no teacher forcing, the expert's share of iteration 1 too); 0
    before DAgger. Iterations after it may still be added or taken away: an iteration's beta, episodes and
    seeds depend on its number alone, so a run extended to more iterations computes the same earlier ones."""
    tags = [path.name.removeprefix("policy-").removesuffix(".safetensors") for path in out.glob("policy-*")]
    index = out / "frames" / "index.json"
    if index.is_file():
        shards = read_json_object(index, "frame store index").get("shards") or []
        tags += [str(shard.get("tag", "")) for shard in shards]
    numbers = [tag.removeprefix("dagger-") for tag in tags if tag.startswith("dagger-")]
    begun = max((int(n) for n in numbers if n.isdigit()), default=0)
    return max(begun, 1) if not teacher_forcing and "expert" in tags else begun


def _sim(config: TrainConfig):
    from signnav.env.config import sim_config

    model = config.model_config()
    sim = sim_config(width=model.image_width, height=model.image_height, crop_size=model.hint_size)
    return replace(sim, oracle=config.oracle_config())


def _train_ids(config: TrainConfig) -> list[int]:
    from signnav.env.data import Dataset

    episodes = Dataset(config.data).episodes("train")
    if config.train_episodes is not None and config.train_episodes < len(episodes):
        episodes = [
            episodes[(i * len(episodes)) // config.train_episodes] for i in range(config.train_episodes)
        ]
    return [e.episode_id for e in episodes]


def _optimizer(model: torch.nn.Module, config: TrainConfig) -> torch.optim.Optimizer:
    """AdamW over the parameters trained (``train_only``; the others are frozen), decay on the matrices."""
    trained = _trained_parameters(model, config.train_only)
    decay = [p for n, p in trained if p.ndim >= 2 and "embedding" not in n]
    rest = [p for n, p in trained if not (p.ndim >= 2 and "embedding" not in n)]
    groups = [{"params": decay, "weight_decay": config.weight_decay}, {"params": rest, "weight_decay": 0.0}]
    return torch.optim.AdamW(groups, lr=config.lr, betas=(0.9, 0.98))


def _trained_parameters(
    model: torch.nn.Module, prefixes: tuple[str, ...]
) -> list[tuple[str, torch.nn.Parameter]]:
    """The named parameters that ``prefixes`` select (all when empty); the others stop requiring grad.
    SignnavError for a prefix that selects none."""
    named = list(model.named_parameters())
    unused = [prefix for prefix in prefixes if not any(n.startswith(prefix) for n, _ in named)]
    if unused:
        tops = sorted({n.split(".")[0] for n, _ in named})
        raise SignnavError(
            f"train_only: {', '.join(map(repr, unused))} names no parameter of this model; "
            f"its parameters begin with {', '.join(tops)}"
        )
    chosen = [(n, p) for n, p in named if not prefixes or n.startswith(prefixes)]
    for n, p in named:
        p.requires_grad_(not prefixes or n.startswith(prefixes))
    return chosen


def _collect(
    store, config: TrainConfig, phase: Phase, train_ids: list[int], out: Path, model, agent=None
) -> None:
    """Collect what the phase trains on, if the store lacks it (so a resumed run does not collect again)."""
    from signnav.training.dagger import beta

    if phase.kind == "teacher":
        collections = [("expert", train_ids, 1.0)]
    elif phase.epoch > 0:
        return
    else:
        collections = []
        if config.teacher_epochs == 0 and config.dagger_expert_episodes is not None:
            collections.append(("expert", _expert_share(config, phase, train_ids), 1.0))
        rng = np.random.default_rng(np.random.SeedSequence([config.seed, 17, phase.iteration]))
        ids = sorted(
            rng.choice(train_ids, size=min(config.dagger_episodes, len(train_ids)), replace=False).tolist()
        )
        collections.append((f"dagger-{phase.iteration}", ids, beta(phase.iteration, config.dagger_p)))
    for tag, ids, mixing in collections:
        have = store.episode_ids(tag) | _empty_episodes(out, tag)
        todo = [i for i in ids if i not in have]
        if todo:
            _render(store, config, phase, tag, todo, mixing, out, model, agent)
            if config.deployed_agent and tag != "expert":  # so that a resumed run does not run them again
                empty = sorted((set(todo) - store.episode_ids(tag)) | _empty_episodes(out, tag))
                write_json(out / f"empty-{tag}.json", {"episode_ids": empty})


def _empty_episodes(out: Path, tag: str) -> set[int]:
    """The episodes of collection ``tag`` that recorded no frame (the deployed agent's model saw none)."""
    path = out / f"empty-{tag}.json"
    if not path.is_file():
        return set()
    return {int(i) for i in read_json_object(path, "empty episodes").get("episode_ids", [])}


def _expert_share(config: TrainConfig, phase: Phase, train_ids: list[int]) -> list[int]:
    """In a run with no teacher forcing (from ``init``), the expert's episodes that join DAgger iteration
    i's aggregate: the i-th slice of ``dagger_expert_episodes`` of one seeded order of the train episodes,
    so that the aggregate holds the expert's states beside the policy's, as a teacher stage's would."""
    order = np.random.default_rng(np.random.SeedSequence([config.seed, 19])).permutation(train_ids).tolist()
    n = min(config.dagger_expert_episodes, len(order))
    start = ((phase.iteration - 1) * n) % len(order)
    return sorted((order + order)[start : start + n])


def _render(
    store, config: TrainConfig, phase: Phase, tag: str, ids, mixing: float, out: Path, model, agent=None
) -> None:
    """Run the episodes ``ids`` (the expert's for the "expert" tag, else beta ``mixing`` of the policy
    ``model``) and add them to the store under ``tag``."""
    from signnav.training.data import iter_sequences

    expert = tag == "expert"
    factory = None
    deployed = config.deployed_agent and not expert
    if mixing < 1.0 or deployed:
        from signnav.models import save_checkpoint

        policy_path = out / f"policy-{tag}.safetensors"
        if not policy_path.exists():  # the policy of this iteration: the weights as it starts
            save_checkpoint(policy_path, model)
        factory = (
            CheckpointAgent(str(policy_path), agent)
            if deployed
            else CheckpointPolicy(str(policy_path), config.unstick)
        )
    stream = iter_sequences(
        config.data,
        "train",
        ids,
        store.sim if expert else _collection_sim(store.sim, config, phase),
        workers=config.workers,
        seed=config.seed if expert else config.seed + phase.iteration,
        beta=mixing,
        policy_factory=factory,
        off_path_m=None if expert else config.dagger_off_path_m,
        agent=deployed,
    )
    store.add(stream, tag=tag)


def _collection_sim(sim, config: TrainConfig, phase: Phase):
    """The simulator a phase collects with: the store's, and in DAgger with ``dagger_step_limit``, a step
    limit of that many times the expert's action count (a SimConfig whose limit is the larger of
    ``max_steps``, here 1, and ``step_limit_factor`` times that count)."""
    if phase.kind != "dagger" or config.dagger_step_limit is None:
        return sim
    return replace(sim, max_steps=1, step_limit_factor=float(config.dagger_step_limit))


@dataclass(frozen=True)
class CheckpointPolicy:
    """Makes, in a worker, the batched START policy of a checkpoint (picklable); ``unstick``: with the wall
    reflex."""

    path: str
    unstick: bool = False

    def __call__(self):
        from signnav.models import load_checkpoint
        from signnav.models.policy import BatchStartPolicy

        return BatchStartPolicy(load_checkpoint(self.path)[0], unstick=self.unstick)


@dataclass(frozen=True)
class CheckpointAgent:
    """Makes, in a worker, the deployed agent of a checkpoint (``make(path)``: the START agent with its
    behaviours at their defaults, as ``signnav eval --agent start --checkpoint PATH`` runs it; picklable)."""

    path: str
    make: Callable[[str], Any]

    def __call__(self):
        return self.make(self.path)


def _batches(store, config: TrainConfig, phase: Phase, progress: dict[str, Any], replica: tuple[int, int]):
    from signnav.training.batches import EpisodeBatches

    if progress.get("batches") is not None:
        return EpisodeBatches.from_state(store, progress["batches"], prefetch=True, replica=replica)
    context = config.model_config().history_length - 1
    max_len = _piece_length(store, config)
    seed = int(np.random.SeedSequence([config.seed, 23, phase.iteration, phase.epoch]).generate_state(1)[0])
    limits = None
    if phase.kind == "dagger" and config.dagger_expert_episodes is not None:
        limits = {"expert": config.dagger_expert_episodes}
    return EpisodeBatches(
        store,
        config.batch_frames,
        max_len,
        seed,
        context,
        config.inflection_coefficient,
        epochs=1,
        prefetch=True,
        tag_limits=limits,
        replica=replica,
        episodes=_episode_filter(config),
        mirror=config.mirror,
    )


def _stage_updates(store, config: TrainConfig, phase: Phase, world: int = 1) -> int:
    """The updates of the teacher-forcing stage (a replica's, under DDP: one a round of ``world`` batches),
    over which the learning rate decays."""
    from signnav.training.batches import EpisodeBatches

    if phase.kind != "teacher":
        return 1
    context = config.model_config().history_length - 1
    only = _episode_filter(config)
    max_len = _piece_length(store, config)
    batches = EpisodeBatches(store, config.batch_frames, max_len, 0, context, 1.0, 1, episodes=only)
    return batches.batches_in_epoch(0) // world * config.teacher_epochs


def _piece_length(store, config: TrainConfig) -> int:
    """``max_len``, or for a model with ``hint_memory`` the store's longest episode: the memory of a piece cut
    from an episode's middle would start empty, where the running policy's holds the hints seen before."""
    if not config.model_config().hint_memory:
        return config.max_len
    return max([config.max_len, *(entry.length for entry in store.entries)])


def _episode_filter(config: TrainConfig) -> list[int] | None:
    """The train episodes a run's batches may use: all those stored, unless ``train_episodes`` names fewer
    (a store made by a run over more episodes, or shared with one, holds others)."""
    return None if config.train_episodes is None else _train_ids(config)


def _update(
    model, optimizer, batch: dict[str, torch.Tensor], lr: float, config: TrainConfig, bf16: bool
) -> float:
    """One optimiser step on ``batch`` (under bfloat16 autocast with ``bf16``); the loss."""
    from signnav.models import StartInputs, action_loss

    model.train()
    inputs = StartInputs(
        **{k: batch[k] for k in ("rgb", "depth", "hint", "hint_box", "hint_visible", "prev_action", "mask")}
    )
    for group in optimizer.param_groups:
        group["lr"] = lr
    with torch.autocast("cpu", dtype=torch.bfloat16, enabled=bf16):
        logits = model(inputs)
    alternatives = batch["alternatives"] if config.alternative_labels else None
    loss = action_loss(logits.float(), batch["actions"], batch["weights"], batch["loss_mask"], alternatives)
    optimizer.zero_grad(set_to_none=True)
    loss.backward()
    torch.nn.utils.clip_grad_norm_(model.parameters(), config.grad_clip)
    optimizer.step()
    return float(loss.detach())


def _finish_phase(
    out: Path, config: TrainConfig, phase: Phase, model, progress: dict[str, Any], writer, agent=None
) -> None:
    """Score the policy on val_seen; keep it if it is the best so far (and the best of teacher forcing)."""
    from signnav.models import save_checkpoint

    started = time.perf_counter()
    scores = score_policy(
        model,
        config.data,
        "val_seen",
        config.val_episodes,
        _sim(config),
        config.seed,
        config.workers,
        out,
        unstick=config.unstick,
        agent=agent if config.deployed_agent else None,
    )
    record = {
        "phase": phase.name,
        "updates": progress["updates"],
        **scores,
        "seconds": round(time.perf_counter() - started, 1),
    }
    with open(out / "history.jsonl", "a", encoding="utf-8") as log:
        log.write(json.dumps(record) + "\n")
    if writer is not None:
        for key in ("sr", "spl"):
            writer.add_scalar(f"val_seen/{key}", scores[key], progress["updates"])
    key = (scores["sr"], scores["spl"])
    extra = {
        "phase": phase.name,
        "updates": progress["updates"],
        "val_seen": scores,
        "train": config.to_dict(),
    }
    best = progress.get("best")
    if best is None or key > (best["sr"], best["spl"]):
        progress["best"] = {"phase": phase.name, **scores}
        save_checkpoint(out / "best.safetensors", model, extra)
    # The best of each stage too, so that the two can be scored side by side (the paper's Table IV) even when
    # one stage's best is the run's best.
    stage = "best_teacher" if phase.kind == "teacher" else "best_dagger"
    kept = progress.get(stage)
    if kept is None or key > (kept["sr"], kept["spl"]):
        progress[stage] = {"phase": phase.name, **scores}
        save_checkpoint(out / f"{phase.kind}.safetensors", model, extra)


def _record_piece(out: Path, updates: int, bf16: bool, config: TrainConfig, world: int) -> None:
    """Add this process's piece of the run to ``RUN/pieces.jsonl``, so that a run made in many resumed pieces
    says how many, when, and on what machine each ran (:func:`signnav.machine.describe`; the float is decided
    by each piece's CPU when ``bf16`` is None, so pieces on different machines may differ in it). Under DDP
    the first process's machine stands for all. A torn last line (a stop while writing) is passed over."""
    import datetime

    from signnav.machine import describe

    path = out / "pieces.jsonl"
    earlier = _pieces(out)
    record = {
        "piece": max((p.get("piece", 0) for p in earlier), default=0) + 1,
        "began": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "from_update": updates,
        "bf16": bf16,
        "threads": config.threads,
        "processes": world,
        **describe(),  # with torch's CPU capability, torch being loaded
    }
    torn = path.is_file() and path.stat().st_size > 0 and not path.read_bytes().endswith(b"\n")
    with open(path, "a", encoding="utf-8") as log:
        log.write(("\n" if torn else "") + json.dumps(record) + "\n")


def _pieces(out: Path) -> list[dict[str, Any]]:
    """The pieces recorded in ``RUN/pieces.jsonl`` (lines that are not a whole record passed over)."""
    path = out / "pieces.jsonl"
    pieces = []
    for line in path.read_text(encoding="utf-8").splitlines() if path.is_file() else []:
        try:
            piece = json.loads(line)
        except json.JSONDecodeError:
            continue
        if isinstance(piece, dict):
            pieces.append(piece)
    return pieces


def _keep_best_dagger(out: Path, progress: dict[str, Any]) -> None:
    """A run begun before ``dagger.safetensors`` was kept: where the run's best is a DAgger phase, that is
    also the best DAgger phase so far, so its copy starts the file (otherwise the best DAgger weights so far
    were not kept, and the file starts with the next DAgger phase)."""
    best = progress.get("best")
    if "best_dagger" in progress or not best or not str(best.get("phase", "")).startswith("dagger"):
        return
    if (out / "best.safetensors").is_file() and not (out / "dagger.safetensors").exists():
        atomic_write_bytes(out / "dagger.safetensors", (out / "best.safetensors").read_bytes())
        progress["best_dagger"] = dict(best)


def _tensorboard(out: Path):
    try:
        from torch.utils.tensorboard import SummaryWriter
    except ImportError:
        return None
    return SummaryWriter(str(out / "tensorboard"))
