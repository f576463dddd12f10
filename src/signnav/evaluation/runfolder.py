"""The folder of an evaluation: ``run.json`` (what ran, and on which machines), ``config.json``,
``episodes.jsonl`` (one record per finished episode, appended as they finish), ``summary.json``,
``report.md``, ``pictures/``.

An interrupted evaluation resumes from its records when run again with the same configuration. A folder
holding anything else (a dataset, a user's files) is refused unless ``overwrite`` is set; a dataset folder is
always refused.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from signnav.agents.start import BEHAVIOURS, EARLIER_BEHAVIOURS
from signnav.errors import SignnavError
from signnav.evaluation.config import EvalConfig, same_folder
from signnav.evaluation.records import RECORD_FIELDS
from signnav.fileio import atomic_write_bytes, make_folder, read_json_object, write_json
from signnav.machine import NOT_RECORDED

RUN_FILE = "run.json"
EPISODES_FILE = "episodes.jsonl"


class RunFolder:
    """The output folder of one evaluation."""

    def __init__(self, config: EvalConfig) -> None:
        self.config = config
        self.path = Path(config.out)
        self.machines: list[dict[str, Any]] = []  # what ran its episodes (signnav.machine.describe), in order
        self._digest: str | None = None  # the checkpoint's sha256, read once per evaluation
        self._partner_digests: list[str | None] | None = None  # an ensemble's other checkpoints

    @property
    def log(self) -> Path:
        return self.path / EPISODES_FILE

    def prepare(self, selected: Iterable[int] | None = None) -> dict[int, dict[str, Any]]:
        """Create the folder, or resume it: the finished episodes' records of an earlier run of the same
        evaluation, by episode id. ``selected``: the episode ids this run is of; a folder holding finished
        episodes outside them is refused (the records are rewritten as the selection's, so they would be
        lost), unless ``overwrite``."""
        out = self.path
        if out.exists() and not out.is_dir():
            raise SignnavError(f"{out} exists and is not a folder")
        if same_folder(out, self.config.data) or (out / "manifest.json").exists():
            raise SignnavError(f"{out} is a dataset folder; write the evaluation to another folder")
        earlier = self.read_run()
        key = {"agent_options": {}, **(earlier.get("key") or {})}  # runs saved before agent options had none
        if earlier:  # a START run saved before its behaviours were resolved ran the defaults of then
            key = start_behaviours(key, EARLIER_BEHAVIOURS)
        given = self.run_key()
        recorded = key.get("checkpoint_sha256")
        if recorded is None:  # runs saved before the checkpoint's contents were recorded
            given.pop("checkpoint_sha256", None)
        if "ensemble_sha256" not in key:  # nor an ensemble's
            given.pop("ensemble_sha256", None)
        if self.config.overwrite:
            self.log.unlink(missing_ok=True)
            earlier = {}
        elif earlier and recorded is not None and recorded != given.get("checkpoint_sha256"):
            raise SignnavError(
                f"{out}: its episodes ran another {self.config.checkpoint} (the file has changed since); "
                "use another folder or overwrite"
            )
        elif earlier and key.get("ensemble_sha256") != given.get("ensemble_sha256"):
            raise SignnavError(
                f"{out}: its episodes ran other ensemble checkpoints (a file has changed since); "
                "use another folder or overwrite"
            )
        elif earlier and key != given:
            raise SignnavError(
                f"{out}: holds another evaluation ({earlier.get('key')}); use another folder or overwrite"
            )
        elif not earlier and out.exists() and any(out.iterdir()):
            raise SignnavError(
                f"{out}: holds files that are not an evaluation; use another folder or overwrite"
            )
        # A line cut short, or not a whole record, is passed over: that episode runs again.
        done = {int(r["episode_id"]): r for r in read_records(self.path)} if self.log.exists() else {}
        if earlier and selected is not None:
            wanted = set(selected)
            outside = len(done.keys() - wanted)
            if outside:
                raise SignnavError(
                    f"{out}: holds {outside} finished episodes outside this selection of {len(wanted)} "
                    "(other --episodes or --offset), which rewriting its records would lose; use another "
                    "folder (or overwrite to discard them)"
                )
        make_folder(out, "evaluation folder")
        self.machines = list(earlier.get("machines") or [])
        if earlier and "machines" not in earlier and self.log.exists():  # run before machines were named
            self.machines = [{"cpu": NOT_RECORDED}]
        self.save_run(float(earlier.get("seconds", 0.0)))
        write_json(out / "config.json", self.config.to_dict())
        if done:
            self.write_records(list(done.values()))  # drop the bad lines so that new lines start clean
        return done

    def read_run(self) -> dict[str, Any]:
        path = self.path / RUN_FILE
        if not path.exists():
            return {}
        try:
            return read_json_object(path, "run file")
        except SignnavError as error:
            raise SignnavError(f"{error}; overwrite to start the evaluation again") from None

    def run_key(self) -> dict[str, Any]:
        """What must match for a run to resume an earlier one here: the config's key and, for a checkpoint,
        a digest of its contents (read once, when the evaluation begins), so that episodes of weights
        rewritten since (a training run's ``best.safetensors``) are neither read back nor mixed with new
        ones. The same for the checkpoints of an ensemble (the agent option ``ensemble``, a list of paths)."""
        key = start_behaviours(self.config.run_key(), BEHAVIOURS)
        checkpoint = self.config.checkpoint
        if self._digest is None and checkpoint is not None and Path(checkpoint).is_file():
            self._digest = hashlib.sha256(Path(checkpoint).read_bytes()).hexdigest()
        if self._digest is not None:
            key["checkpoint_sha256"] = self._digest
        partners = (self.config.agent_options or {}).get("ensemble")
        if isinstance(partners, (list, tuple)):
            if self._partner_digests is None:
                self._partner_digests = [
                    hashlib.sha256(Path(p).read_bytes()).hexdigest() if Path(p).is_file() else None
                    for p in partners
                ]
            key["ensemble_sha256"] = self._partner_digests
        return key

    def save_run(self, seconds: float) -> None:
        run = {
            "key": self.run_key(),
            "config": self.config.to_dict(),
            "seconds": round(seconds, 3),
            "machines": self.machines,
        }
        write_json(self.path / RUN_FILE, run)

    def write_records(self, records: list[dict[str, Any]]) -> None:
        text = "".join(json.dumps(r, separators=(",", ":")) + "\n" for r in records)
        atomic_write_bytes(self.log, text.encode())


def start_behaviours(key: dict[str, Any], defaults: dict[str, Any]) -> dict[str, Any]:
    """A START run's key with the behaviours around its model (``look_for_sign``, ``explore``, ...) taken
    out of its agent options and resolved against ``defaults``, so that an option left at its default and
    the same value given are the same run, and a change of the defaults is another; other keys as they
    are. A key resolved already, before a behaviour was added, gets that one from its agent options where it
    was given (then an option like any other), else from ``defaults``."""
    if key.get("agent") != "start":
        return key
    options = dict(key.get("agent_options") or {})
    known = dict(key.get("behaviours") or {})
    behaviours = {
        name: known[name] if name in known else options.pop(name, default)
        for name, default in defaults.items()
    }
    return {**key, "agent_options": options, "behaviours": behaviours}


def read_config(folder: str | Path) -> EvalConfig:
    """The configuration an evaluation folder was run with (its ``config.json``), to replay its episodes as
    it ran them; a key that is not a field of today's :class:`EvalConfig` is passed over.

    Raises:
        SignnavError: no readable ``config.json``, or one that is not an evaluation's.
    """
    path = Path(folder) / "config.json"
    try:
        fields = json.loads(path.read_text())
    except (OSError, ValueError) as error:
        raise SignnavError(f"{folder}: no readable config.json ({error})") from None
    names = {field.name for field in dataclasses.fields(EvalConfig)}
    if not isinstance(fields, dict) or not {"agent", "data", "split"} <= set(fields):
        raise SignnavError(f"{path} is not a signnav eval config")
    try:
        return EvalConfig(**{k: v for k, v in fields.items() if k in names and k != "out"}, out=str(folder))
    except TypeError as error:
        raise SignnavError(f"{path} is not a signnav eval config ({error})") from None


def read_records(folder: str | Path) -> list[dict[str, Any]]:
    """The records of an evaluation folder's ``episodes.jsonl``, one per episode, in the order first written.

    Only read, never rewritten. A line that is not a whole record (not JSON, a field of ``RECORD_FIELDS``
    missing, an episode id that is not an integer; such as the last line of a run stopped while writing it)
    is passed over; where an episode has several records (a resumed run), the last is kept. The evaluation's
    resume reads the folder with it too, so a script sees the episodes a resume would keep.

    Raises:
        SignnavError: the folder has no ``episodes.jsonl``.
    """
    path = Path(folder) / EPISODES_FILE
    if not path.is_file():
        raise SignnavError(f"{folder}: no {EPISODES_FILE} here (not a `signnav eval --out` folder)")
    records: dict[int, dict[str, Any]] = {}
    for line in path.read_text(encoding="utf-8", errors="replace").splitlines():
        record = _parse_record(line)
        if record is not None:
            records[int(record["episode_id"])] = record
    return list(records.values())


def _parse_record(line: str) -> dict[str, Any] | None:
    try:
        record = json.loads(line)
    except ValueError:
        return None
    if not isinstance(record, dict) or any(key not in record for key in RECORD_FIELDS):
        return None
    if isinstance(record["episode_id"], bool) or not isinstance(record["episode_id"], int):
        return None
    return record
