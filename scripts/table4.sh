#!/usr/bin/env bash
# The paper's Table IV on the lsi preset: stage 1's teacher-forcing-only checkpoint beside the same run's
# DAgger checkpoint, the shipped file and the rule agent, on the same episodes (seed 0) of val_seen (where
# choices are made) and val_unseen (reported). Needs stage 1 of scripts/train_start_small.sh, finished, which
# leaves RUNS/start-small/teacher.safetensors and dagger.safetensors (the best teacher-forced and the best
# DAgger phase's weights on val_seen). Every evaluation resumes where it was stopped, so run the script again
# after a stop; finished runs are read back, not run again. Tables go to RUNS/eval/table4/{split}.md, the two
# rows named by their phases (teacher-e4, dagger-2-e0), so that after more DAgger iterations the new best
# is scored in a folder of its own instead of being refused.
# RUNS (default runs) is relative to the project root. The paper trains ten DAgger iterations, the script's
# stage 1 two; the Table IV in benchmarks/README.md took that run on to ten first, with stage 1's command
# and `--set dagger_iterations=10` (it resumes after the second), which rewrites the run's best.safetensors:
# do it once the script's later stages, which start from that file, are done.
# TEACHER=NAME=PATH or DAGGER=NAME=PATH scores another file in that row, named NAME: a phase chosen on more
# val_seen episodes than the run scored (the run's policy-dagger-K.safetensors holds the weights after DAgger
# iteration K-1, the phase dagger-(K-1)-e0 of a run with one epoch an iteration).
#
#   bash scripts/table4.sh                          # all 800 val_unseen and all 3,200 val_seen episodes
#   EPISODES=400 SPLITS=val_seen bash scripts/table4.sh
#   DAGGER=dagger-6-e0=runs/start-small/policy-dagger-7.safetensors bash scripts/table4.sh
set -euo pipefail
cd "$(dirname "$0")/.."
runs=${RUNS:-runs}
python=${PYTHON:-.venv/bin/python}
stage1=$runs/start-small
for file in "$runs/lsi/manifest.json" "$stage1/config.json" "$stage1/progress.json"; do
  if [ ! -f "$file" ]; then
    echo "table4: $file is missing; run stage 1 of scripts/train_start_small.sh first" >&2
    exit 2
  fi
done
# Stage 1 must have finished (training rewrites both checkpoints while it runs); the phases its two files are
# from, as progress.json names them (older runs without them: teacher, dagger), name their rows.
rows=$("$python" -c '
import json, sys
from pathlib import Path
from signnav.training.config import TrainConfig
from signnav.training.train import plan
run = Path(sys.argv[1])
config = TrainConfig.from_dict(json.loads((run / "config.json").read_text())["config"])
progress = json.loads((run / "progress.json").read_text())
done, phases = progress["phase"], len(plan(config))
if done < phases:
    sys.exit(f"table4: {run} has finished {done} of its {phases} phases; run stage 1 of "
             "scripts/train_start_small.sh again to finish it")
print(*(str((progress.get("best_" + name) or {}).get("phase") or name) for name in ("teacher", "dagger")))
' "$stage1")
for pair in teacher:TEACHER dagger:DAGGER; do
  name=${pair%%:*} upper=${pair#*:}
  if [ -z "${!upper:-}" ] && [ ! -f "$stage1/$name.safetensors" ]; then
    echo "table4: $stage1/$name.safetensors is missing: that run kept no such weights (a run made before" \
      "signnav kept dagger.safetensors, whose best phase is teacher forcing, has none)" >&2
    exit 2
  fi
done
read -r teacher_row dagger_row <<< "$rows"
teacher=$teacher_row=$stage1/teacher.safetensors
dagger=$dagger_row=$stage1/dagger.safetensors
for choice in TEACHER DAGGER; do
  given=${!choice:-}
  [ -n "$given" ] || continue
  if [[ "$given" != ?*=?* ]] || [ ! -f "${given#*=}" ]; then
    echo "table4: $choice=$given must be NAME=PATH naming a checkpoint file" >&2
    exit 2
  fi
  if [ "$choice" = TEACHER ]; then teacher=$given; else dagger=$given; fi
done
mkdir -p "$runs/eval/table4"
episodes=()
[ -z "${EPISODES:-}" ] || episodes=(--episodes "$EPISODES")
for split in ${SPLITS:-val_unseen val_seen}; do
  table=$runs/eval/table4/$split.md
  # ${episodes[@]+...}: an empty array under set -u, which bash before 4.4 calls unbound
  "$python" benchmarks/start_vs_rule.py --data "$runs/lsi" --split "$split" --workers "${WORKERS:-2}" \
    ${episodes[@]+"${episodes[@]}"} --start "$teacher" --start "$dagger" \
    --start shipped=src/signnav/checkpoints/start-small.safetensors \
    --out "$runs/eval/table4" > "$table.tmp"
  mv "$table.tmp" "$table"
  cat "$table"
done
