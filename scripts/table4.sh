#!/usr/bin/env bash
# The paper's Table IV on the lsi preset: stage 1's teacher-forcing-only checkpoint beside the same run's
# DAgger checkpoint, the shipped file and the rule agent, on the same episodes (seed 0) of val_seen (where
# choices are made) and val_unseen (reported). Needs stage 1 of scripts/train_start_small.sh, which leaves
# RUNS/start-small/teacher.safetensors and dagger.safetensors (the best teacher-forced and the best DAgger
# weights on val_seen).
# Every evaluation resumes where it was stopped, so run the script again after a stop; finished runs are
# read back, not run again. Tables go to RUNS/eval/table4/{split}.md.
#
#   bash scripts/table4.sh                          # all 800 val_unseen and all 3,200 val_seen episodes
#   EPISODES=400 SPLITS=val_seen bash scripts/table4.sh
set -euo pipefail
cd "$(dirname "$0")/.."
runs=${RUNS:-runs}
python=${PYTHON:-.venv/bin/python}
stage1=$runs/start-small
for file in "$runs/lsi/manifest.json" "$stage1/teacher.safetensors" "$stage1/dagger.safetensors"; do
  if [ ! -f "$file" ]; then
    echo "table4: $file is missing; run stage 1 of scripts/train_start_small.sh first" >&2
    exit 2
  fi
done
mkdir -p "$runs/eval/table4"
episodes=()
[ -z "${EPISODES:-}" ] || episodes=(--episodes "$EPISODES")
for split in ${SPLITS:-val_unseen val_seen}; do
  table=$runs/eval/table4/$split.md
  "$python" benchmarks/start_vs_rule.py --data "$runs/lsi" --split "$split" --workers "${WORKERS:-2}" \
    "${episodes[@]}" --start "teacher=$stage1/teacher.safetensors" --start "dagger=$stage1/dagger.safetensors" \
    --start shipped=src/signnav/checkpoints/start-small.safetensors --out "$runs/eval/table4" > "$table.tmp"
  mv "$table.tmp" "$table"
  cat "$table"
done
