#!/usr/bin/env bash
# Makes the shipped START checkpoint (src/signnav/checkpoints/start-small.safetensors) again, from nothing:
# the lsi dataset, then the six stages it was made in (src/signnav/checkpoints/README.md says when and how
# long). Every stage is seeded and resumes from its last checkpoint, so after a stop (or the end of a
# session) run the script again and it goes on where it was; a finished stage is skipped.
#
#   bash scripts/train_start_small.sh            # run folders under runs/
#   RUNS=/scratch/me bash scripts/train_start_small.sh
#   RUNS=runs/other INIT=runs/start-small/table4-dagger-6.safetensors DATA=runs/lsi \
#       bash scripts/train_start_small.sh   # stages 2-6 from a stage-1 file made elsewhere
#
# The result is RUNS/start-memtemp/best.safetensors; copy it over the shipped file to replace it.
set -euo pipefail
cd "$(dirname "$0")/.."
signnav=.venv/bin/signnav
python=.venv/bin/python
runs=${RUNS:-runs}
data=${DATA:-$runs/lsi}
init=${INIT:-}
common=(--data "$data" --workers 2 --threads 2)
if [ -n "$init" ] && [ ! -f "$init" ]; then
    echo "train_start_small: INIT=$init is not a file" >&2
    exit 2
fi

[ -f "$data/manifest.json" ] || "$signnav" dataset build --preset lsi --seed 0 --out "$data" --workers 2

# 1. Six epochs of teacher forcing with inflection weighting, then DAgger iterations 1 and 2 (p = 0.75,
#    the expert's episodes in each DAgger epoch capped at 800): the first shipped checkpoint.
#    With INIT set, stage 1 is skipped and stage 2 starts from that file.
if [ -z "$init" ]; then
    "$signnav" train --config small "${common[@]}" --out "$runs/start-small" \
        --set dagger_iterations=2 --set dagger_updates=150 --set dagger_expert_episodes=800
    init=$runs/start-small/best.safetensors
fi

# 2. DAgger continued from it: three iterations, beta = 0.42^i, no expert episodes.
"$signnav" train --config small --init "$init" "${common[@]}" \
    --out "$runs/start-dagger" --set teacher_epochs=0 --set dagger_p=0.42 --set dagger_iterations=3 \
    --set dagger_updates=150 --set val_episodes=200

# 3. The mean of the weights after those three iterations (the policies that collected iterations 2 and 3,
#    and the run's last weights).
last=$(ls "$runs"/start-dagger/last-*.safetensors)
[ -f "$runs/start-dagger/average-1-3.safetensors" ] || "$python" scripts/average_checkpoints.py \
    "$runs/start-dagger/policy-dagger-2.safetensors" "$runs/start-dagger/policy-dagger-3.safetensors" "$last" \
    --out "$runs/start-dagger/average-1-3.safetensors"

# 4. DAgger from the mean, with a moving average of the weights (what is scored, kept and collects) and
#    DAgger episodes cut at three times the expert's action count. The run that made the shipped file went
#    on to five iterations (val_seen SR 0.525, 0.60, 0.615, 0.49, 0.42) and kept the third: three give the
#    same best.safetensors.
"$signnav" train --config small --init "$runs/start-dagger/average-1-3.safetensors" "${common[@]}" \
    --out "$runs/start-ema" --set teacher_epochs=0 --set dagger_p=0.42 --set dagger_iterations=3 \
    --set dagger_updates=150 --set val_episodes=200 --set ema_decay=0.995 --set dagger_step_limit=3.0

# 5. A memory of the last hint seen (hint_memory, its output scale starting at zero) added to that file and
#    trained alone, the rest frozen, without the moving average: two DAgger iterations (the run that made the
#    shipped file went on to four, val_seen SR 0.635, 0.745, 0.74, 0.615, and kept the second; DAgger's lr is
#    constant, so two should give the same best.safetensors: reasoned, not run).
[ -f "$runs/init-memory.safetensors" ] || "$python" scripts/reconfigure_checkpoint.py \
    "$runs/start-ema/best.safetensors" --set hint_memory=true --new-weights --out "$runs/init-memory.safetensors"
"$signnav" train --init "$runs/init-memory.safetensors" "${common[@]}" --out "$runs/start-memory" \
    --set teacher_epochs=0 --set dagger_p=0.42 --set dagger_iterations=2 --set dagger_updates=150 \
    --set val_episodes=200 --set dagger_step_limit=3.0 --set unstick=true --set lr=0.001 \
    --set train_only=memory_,no_memory

# 6. The memory, the temporal transformer and the action head trained together at a low lr (DAgger's 9e-5):
#    two iterations, val_seen SR 0.48 then 0.78; the second is the shipped file.
"$signnav" train --init "$runs/start-memory/best.safetensors" "${common[@]}" --out "$runs/start-memtemp" \
    --set teacher_epochs=0 --set dagger_p=0.42 --set dagger_iterations=2 --set dagger_updates=150 \
    --set val_episodes=200 --set dagger_step_limit=3.0 --set unstick=true --set lr=0.0003 \
    --set train_only=memory_,no_memory,temporal_,head.
echo "done: $runs/start-memtemp/best.safetensors"
