"""``TrainConfig``: a START training run (teacher forcing with inflection weighting, then DAgger), validated
once, saved in the run folder and in every checkpoint."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any, Literal

from signnav.errors import SignnavError

Stage = Literal["all", "teacher", "dagger"]
# Fields that change how a run is carried out, not what it computes: a resumed run may change them.
HOW_IT_RUNS: tuple[str, ...] = (
    "workers",
    "max_updates",
    "progress",
    "out",
    "threads",
    "stage",
    "checkpoint_every",
)
STAGES: tuple[str, ...] = ("all", "teacher", "dagger")
# Fields that only DAgger reads: they may change when a run resumes, until its DAgger stage has begun.
DAGGER_FIELDS: tuple[str, ...] = (
    "dagger_iterations",
    "dagger_p",
    "dagger_episodes",
    "dagger_epochs",
    "dagger_updates",
    "dagger_lr_scale",
    "dagger_expert_episodes",
    "dagger_step_limit",
    "dagger_off_path_m",
    "dagger_warmup_updates",
)


@dataclass(frozen=True)
class TrainConfig:
    """How START is trained.

    Attributes:
        data: the dataset folder (its train split is learnt from, val_seen chooses the model).
        out: the run folder (resumed when it holds this same run).
        model: the START preset ("small" trains on a CPU, "paper" is the paper's size).
        model_overrides: fields of the preset changed (e.g. ``{"history_length": 12}``).
        stage: "all" (teacher forcing, then DAgger), "teacher" or "dagger" (from the run's teacher stage).
        oracle_overrides: fields of the expert (:class:`~signnav.sim.oracle.OracleConfig`) changed for this
            run's labels, teacher forcing's and DAgger's (e.g. ``{"lookahead_m": 1.0, "heading_slack":
            0.1745}``, radians as OracleConfig has them). The default expert follows the reference path
            closely (0.25 m look-ahead, no heading slack) and so changes action at about 62 % of its steps,
            zigzagging in 15-degree turns about a path the observations do not show; with a 1 m look-ahead
            and 10 degrees of slack it changes at about 30 % and takes a fifth fewer steps, its NDTW 0.92
            instead of 0.97 (32 val_seen episodes; benchmarks/README.md "START").
        init: a START checkpoint whose weights the run starts from instead of random ones (fine-tuning, e.g.
            DAgger alone on a dataset of your own building with ``teacher_epochs=0``); its model config must
            be the run's.
        train_episodes: train episodes used, spread over the split (None: all of them).
        teacher_epochs: passes over the expert's episodes.
        dagger_iterations: DAgger iterations (the paper: 10); a run may be resumed with more (or fewer,
            not below the iteration it has begun), and computes the same earlier iterations.
        dagger_p: iteration i executes the expert's action with probability ``dagger_p ** i`` (VLN-CE: 0.75).
        dagger_episodes: train episodes run by the policy-and-expert mixture per iteration.
        dagger_epochs: passes over the aggregated data per iteration.
        dagger_updates: at most this many updates per DAgger epoch (None: the whole pass; under DDP an
            update takes a round of one batch a replica). An epoch's batches are in random order, so its
            first updates train on a uniform sample of the aggregate: a budget that does not grow with the
            aggregate as a whole pass does.
        dagger_expert_episodes: at most this many of the expert's (teacher forcing's) episodes join each
            DAgger epoch's aggregate, a new random subset every iteration (None: all of them). The teacher
            stage holds far more episodes than an iteration adds (8,000 against 800 on lsi), which would
            leave an iteration's own states a tenth of what it trains on; with a subset of an iteration's
            size the expert's data weighs as one iteration's, as in VLN-CE, whose every iteration (the
            first, teacher forcing, included) collects the same number of episodes. In a run with no
            teacher forcing (``teacher_epochs=0``, from ``init``), each iteration first renders this many
            new expert episodes into the run's store (a seeded slice of the train split per iteration), so
            that DAgger from a checkpoint still trains on the expert's states beside its own.
        dagger_step_limit: a DAgger episode ends after this many times the expert's action count for it
            (:func:`signnav.sim.simulator.oracle_step_count`), if the policy has not stopped before (None:
            the simulator's step limit, 500 actions). A policy that is lost walks until the limit, so its
            collections fill with long walks far from the reference path: in a run without a limit, 417 of
            an iteration's 800 episodes ran 400 actions or more, 75 % of its steps, and the next policy
            scored 0.08 on val_seen (benchmarks/README.md "DAgger continued from the shipped checkpoint").
            With 3, an episode keeps its first mistakes and some of the way back from them.
        dagger_off_path_m: a DAgger episode ends after the step that takes the agent more than this many
            metres from the episode's reference path (None: it walks on until it stops or reaches the step
            limit). The aggregate then holds the policy's mistakes and the expert's labels near the path,
            not its way back from far off it. From the shipped file at beta 0.42 it hardly matters: 5 of
            800 walks went more than 1.5 m off (benchmarks/README.md "DAgger's first iteration from a
            trained file").
        lr: AdamW's peak learning rate (teacher forcing; DAgger uses ``dagger_lr_scale`` times it).
        dagger_lr_scale: DAgger's learning rate, as a fraction of ``lr``.
        weight_decay: AdamW's decoupled weight decay.
        warmup_updates: linear warm-up of the learning rate.
        dagger_warmup_updates: linear warm-up of DAgger's learning rate over the DAgger stage's first updates
            (0: none, DAgger starts at its full rate). For DAgger from a trained checkpoint (``init``), whose
            optimizer starts empty: AdamW's first steps move every parameter by about the learning rate,
            whatever its gradient. From the shipped file it did not keep DAgger's first iteration from
            falling (val_seen 200 SR 0.515 with 100, against 0.78 before; ``ema_decay=0.995`` held it at
            0.76 for one iteration and fell to 0.69 in the second: benchmarks/README.md "DAgger's first
            iteration from a trained file").
        grad_clip: gradients are clipped to this global norm.
        batch_frames: steps in a batch (whole episodes, padded).
        max_len: an episode longer than this is cut into pieces (each later piece with k - 1 steps of
            context). A model with ``hint_memory`` trains on whole episodes whatever this is: its memory
            reaches back to an episode's first step, as it does when the policy runs.
        inflection_coefficient: the weight of a step whose expert action differs from the previous step's;
            None: the inverse frequency of such steps in the training data (Wijmans et al. 2019).
        ema_decay: keep an exponential moving average of the weights, ``ema = decay * ema + (1 - decay) *
            weights`` after every update (None: none). When kept, the average is the policy that is scored
            on val_seen, saved as ``best``/``teacher`` and that collects DAgger's episodes; the weights
            trained go on as before. 0.995 averages over about the last 200 updates (a DAgger iteration is
            150 of them with ``dagger_updates=150``). The mean of two DAgger iterations' weights scored
            above both, and with 0.995 and ``dagger_step_limit=3`` DAgger rose for three iterations where
            it had swung (benchmarks/README.md "DAgger continued from the shipped checkpoint").
        unstick: run the wall reflex (:class:`~signnav.models.policy.WallReflex`, the START agent's
            ``unstick``) wherever the policy drives: in DAgger's collection and in the val_seen scoring, so
            that the policy visits, and is chosen on, the states the deployed agent does (not the loops at a
            wall of a model that never learnt to leave one). False: the bare model, as the paper's.
        deployed_agent: collect DAgger's episodes, and score val_seen, with the START agent as ``signnav
            eval --agent start`` runs it (:class:`~signnav.agents.start.StartAgent`, its behaviours around
            the model at their defaults: the rule agent exploring until the first hint, looking again, the
            wall reflex, the hand-over), not the bare policy: DAgger then learns at the states the deployed
            robot visits. Each episode records only the frames that went into the model's history, up to the
            hand-over (:func:`~signnav.training.data.run_agent_episode`); an episode the model saw no frame of
            adds nothing. ``unstick`` is then the agent's (on). Episodes run one at a time (the model is not
            batched); 800 lsi train episodes took about 6 minutes on 2 workers, as the batched policy's. The
            agents are a stage above training: ``signnav train`` hands the run the START agent; from Python,
            ``train(config, agent=StartAgent)``.
        alternative_labels: count the expert's second opinion (:meth:`~signnav.sim.oracle.Oracle.alternative`,
            recorded at every step of the run's store) as right too: a step where it differs from the
            expert's action costs -log(p(a*) + p(a')) (:func:`~signnav.models.action_loss`). The default
            expert's turns are often one of two equally good actions (turn now or a step later): in 40 lsi
            train episodes branched at every step, 68-73 % of its LEFT and RIGHT labels had another action as
            good, and a teacher-forced model's accuracy on them was 0.74 against the expert's pick and 0.95
            counting any as-good action (``benchmarks/label_ambiguity.py``). It has not helped: in DAgger
            from a checkpoint trained without it, on the same data, val_seen SR after one iteration was 0.53
            against 0.6225 (400 episodes); from nothing, 0.04 against 0.24 after two teacher epochs (100).
            False: the expert's action alone, as the paper's.
        mirror: the share of training pieces (teacher forcing's and DAgger's), drawn afresh each epoch, taught
            as the building's mirror image: frames and hint crops flipped left to right, the hint's box with
            them, LEFT and RIGHT swapped in the labels and past actions (:class:`~signnav.training.batches.
            EpisodeBatches`). A left arrow's mirror image is a right arrow, so a mirrored episode is one of a
            mirrored building. In stage 1's DAgger the policy's turns swung from side to side, more each
            iteration, until it spun in place (benchmarks/README.md "Why iterations 8-10 collapse"); with
            0.5 each stored piece is as likely to be taught turning one way as the other. Measured once, on
            stage 6's recipe from the shipped file (encoders frozen): its best iteration read 0.723 on 400
            val_seen episodes against the file's 0.772 (benchmarks/README.md "Mirror training from the
            shipped file"); on stage 1, where the swing was seen, not yet. 0: none, as the paper's.
        train_only: train only the parameters whose names begin with one of these (e.g. ``("memory_",
            "no_memory")``, or ``--set train_only=memory_,no_memory``: the hint memory's, for a checkpoint
            reconfigured with ``hint_memory``); the rest
            are kept as they are (frozen, no weight decay). Empty: all of them. A prefix that names no
            parameter of the model is an error when the run starts.
        bf16: train under ``torch.autocast(dtype=bfloat16)``: True, False, or None (the default) for where
            the CPU computes bfloat16 in hardware (AMX or AVX512-BF16: about 1.6 times float32's speed), and
            float32 elsewhere (an AVX2-only CPU emulates bfloat16, many times slower; see
            :mod:`signnav.models.precision`).
        seed: the same seed gives the same run.
        workers: processes that render the episodes (collection, evaluation).
        threads: torch's threads in the training process.
        val_episodes: val_seen episodes, spread over the split, that choose the model after each epoch.
        checkpoint_every: updates between checkpoints.
        max_updates: stop after this many updates in this process (one piece of a long run), None: run to
            the end. A run that is stopped, or killed, resumes from its last checkpoint to the same result.
        progress: show progress bars.
    """

    data: str
    out: str
    model: str = "small"
    model_overrides: dict[str, Any] = field(default_factory=dict)
    oracle_overrides: dict[str, Any] = field(default_factory=dict)
    stage: Stage = "all"
    init: str | None = None
    train_episodes: int | None = None
    teacher_epochs: int = 6
    dagger_iterations: int = 10
    dagger_p: float = 0.75
    dagger_episodes: int = 800
    dagger_epochs: int = 1
    dagger_updates: int | None = None
    dagger_expert_episodes: int | None = None
    dagger_step_limit: float | None = None
    dagger_off_path_m: float | None = None
    lr: float = 5e-4
    dagger_lr_scale: float = 0.3
    weight_decay: float = 0.05
    warmup_updates: int = 100
    dagger_warmup_updates: int = 0
    grad_clip: float = 1.0
    batch_frames: int = 1024
    max_len: int = 96
    inflection_coefficient: float | None = None
    ema_decay: float | None = None
    unstick: bool = False
    deployed_agent: bool = False
    alternative_labels: bool = False
    mirror: float = 0.0
    train_only: tuple[str, ...] = ()
    bf16: bool | None = None
    seed: int = 0
    workers: int = 2
    threads: int = 2
    val_episodes: int = 100
    checkpoint_every: int = 50
    max_updates: int | None = None
    progress: bool = True

    def __post_init__(self) -> None:
        from signnav.models import PRESETS

        object.__setattr__(self, "data", str(Path(self.data)))
        object.__setattr__(self, "out", str(Path(self.out)))
        if self.init is not None:
            object.__setattr__(self, "init", str(Path(self.init)))
        if self.model not in PRESETS:
            raise SignnavError(f"unknown START preset {self.model!r}; presets are {', '.join(PRESETS)}")
        if not isinstance(self.model_overrides, dict):
            raise SignnavError("model_overrides must be a dict of StartConfig fields")
        if self.stage not in STAGES:
            raise SignnavError(f"stage must be one of {', '.join(STAGES)}, got {self.stage!r}")
        for name in (
            "teacher_epochs",
            "dagger_iterations",
            "dagger_epochs",
            "warmup_updates",
            "dagger_warmup_updates",
            "val_episodes",
        ):
            _integer(name, getattr(self, name), 0)
        for name in ("dagger_episodes", "batch_frames", "max_len", "workers", "threads", "checkpoint_every"):
            _integer(name, getattr(self, name), 1)
        for name in ("train_episodes", "max_updates", "dagger_updates", "dagger_expert_episodes"):
            if getattr(self, name) is not None:
                _integer(name, getattr(self, name), 1)
        for name, low, high in (
            ("dagger_p", 0.0, 1.0),
            ("dagger_lr_scale", 0.0, 10.0),
            ("lr", 1e-7, 1.0),
            ("mirror", 0.0, 1.0),
        ):
            if not (_number(getattr(self, name)) and low <= getattr(self, name) <= high):
                raise SignnavError(f"{name} must be in [{low}, {high}], got {getattr(self, name)}")
        for name in ("unstick", "deployed_agent", "alternative_labels"):
            if not isinstance(getattr(self, name), bool):
                raise SignnavError(f"{name} must be true or false, got {getattr(self, name)!r}")
        if self.bf16 is not None and not isinstance(self.bf16, bool):
            raise SignnavError(f"bf16 must be true, false or null (as the CPU allows), got {self.bf16!r}")
        if isinstance(self.train_only, str):
            object.__setattr__(self, "train_only", tuple(p for p in self.train_only.split(",") if p))
        if not isinstance(self.train_only, (list, tuple)) or not all(
            isinstance(prefix, str) and prefix for prefix in self.train_only
        ):
            raise SignnavError(
                f"train_only must be a list of parameter-name prefixes, got {self.train_only!r}"
            )
        object.__setattr__(self, "train_only", tuple(self.train_only))
        if self.weight_decay < 0 or self.grad_clip <= 0:
            raise SignnavError("weight_decay must be >= 0 and grad_clip > 0")
        if self.dagger_step_limit is not None and not (
            _number(self.dagger_step_limit) and 1.0 <= self.dagger_step_limit <= 100.0
        ):
            raise SignnavError(
                f"dagger_step_limit must be in [1, 100] or None, got {self.dagger_step_limit!r}"
            )
        if self.dagger_off_path_m is not None and not (
            _number(self.dagger_off_path_m) and 0.0 < self.dagger_off_path_m <= 100.0
        ):
            raise SignnavError(
                f"dagger_off_path_m must be in (0, 100] m or None, got {self.dagger_off_path_m!r}"
            )
        if self.inflection_coefficient is not None and not 1.0 <= self.inflection_coefficient <= 100.0:
            raise SignnavError(
                f"inflection_coefficient must be in [1, 100], got {self.inflection_coefficient}"
            )
        if self.ema_decay is not None and not (_number(self.ema_decay) and 0.0 < self.ema_decay < 1.0):
            raise SignnavError(f"ema_decay must be in (0, 1) or None, got {self.ema_decay!r}")
        from signnav.datasets.build import check_seed

        check_seed(self.seed)
        self.model_config()  # an unknown or out-of-range model field fails here
        self.oracle_config()

    def oracle_config(self):
        """The expert of this run (the default OracleConfig with ``oracle_overrides``)."""
        from signnav.sim.oracle import OracleConfig

        if not isinstance(self.oracle_overrides, dict):
            raise SignnavError("oracle_overrides must be a dict of OracleConfig fields")
        try:
            return OracleConfig(**self.oracle_overrides)
        except TypeError:
            known = ", ".join(f.name for f in fields(OracleConfig))
            unknown = ", ".join(sorted(set(self.oracle_overrides) - {f.name for f in fields(OracleConfig)}))
            raise SignnavError(f"oracle_overrides: unknown field(s) {unknown}; fields are {known}") from None
        except ValueError as error:
            raise SignnavError(f"oracle_overrides: {error}") from None

    def model_config(self):
        """The START config of this run."""
        from signnav.models import start_config

        try:
            return start_config(self.model, **self.model_overrides)
        except (TypeError, ValueError) as error:
            raise SignnavError(f"model_overrides: {error}") from None

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> TrainConfig:
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise SignnavError(f"unknown training config field(s): {', '.join(unknown)}")
        return cls(**data)

    def run_key(self) -> dict[str, Any]:
        """What must match for a run to resume an earlier one (all but how it is run)."""
        data = self.to_dict()
        for name in HOW_IT_RUNS:
            data.pop(name)
        return data


def _number(value: Any) -> bool:
    """Whether ``value`` is an int or a float (not a bool)."""
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _integer(name: str, value: Any, least: int) -> None:
    if isinstance(value, bool) or not isinstance(value, int) or value < least:
        raise SignnavError(f"{name} must be an integer >= {least}, got {value!r}")
