#!/usr/bin/env bash
# Every sweep behind the docs' tables, in the order they were run (docs/reproduce.md):
#
#     bash docs/campaign.sh              # from the repository's root, after pip install -e '.[test]'
#     bash docs/campaign.sh --list       # the sweep directories and their files, nothing run
#
# Runs are written to sweeps/NAME. saht sweep skips the runs a directory already holds, so the
# script can be stopped and started again. Some directories share runs with another (symlinks
# to the finished runs, not second runs). Run it from a clean checkout: each run records the
# commit it ran at, which docs/check_run_order.py compares with the hypotheses' commit.
set -euo pipefail
cd "$(dirname "$0")/.."
S=examples/sweeps
LIST=false
[ "${1:-}" = "--list" ] && LIST=true

run() {  # NAME SPEC [sweep options...]
  local name=$1 spec=$2
  shift 2
  if $LIST; then echo "sweeps/$name  $S/$spec $*"; return; fi
  saht sweep --file "$S/$spec" --out "sweeps/$name" --workers 2 --no-progress --no-figures "$@"
}

share() {  # FROM TO GLOB: the finished runs of sweeps/FROM matching GLOB also count in sweeps/TO
  if $LIST; then echo "sweeps/$2  shares sweeps/$1/runs/$3"; return; fi
  mkdir -p "sweeps/$2/runs"
  for r in sweeps/"$1"/runs/$3; do
    if [ -f "$r/summary.json" ]; then ln -sfn "$(realpath "$r")" "sweeps/$2/runs/$(basename "$r")"; fi
  done
}

# Confirmatory (docs/hypotheses/NAME.json): every learner, matched budgets, the same perception.
run playground-fair-reset10 playground-fair-reset10.json
run playground-fair-random playground-fair-random.json
run yumi-table-fair yumi-table-fair.json
run playground-fair-reset1 playground-fair-reset1.json
# Exploratory, after yumi-table-fair showed saht far above SGIM-PB: its evaluation switches on the
# YuMi table, 5 seeds each, beside its default runs (seeds 0-4) of yumi-table-fair.
share yumi-table-fair saht-yumi-switches 'yumi-table__saht__[0-4]__*'
for f in eval-recall eval-competence repair-off; do
  run saht-yumi-switches "saht-yumi-$f.json" --workers 1
done
# Exploratory: CHIME and saht on the YuMi table with the tip's height observable (touch_height).
run yumi-touch-height yumi-touch-height.json --workers 1
# Exploratory: the open-loop learners without context at the fixed reset (one worker, beside
# playground-fair-reset1), then SGIM-PB without the length cost beside its runs of yumi-table-fair.
run playground-blind-reset10 playground-blind-reset10.json --workers 1
share yumi-table-fair yumi-gamma-fair 'yumi-table__sgim-pb__*'
run yumi-gamma-fair yumi-table-fair-gamma1.json --workers 1
run arm-matched simple-arm-matched.json
run arm-matched simple-arm-matched.json --learners chime,saht --workers 1  # the planners, beside the next sweep
# saht recalling every test goal (eval_choice=recall), 3 seeds, beside the default of playground-fair-reset10.
run saht-recall-fair saht-recall-fair-reset10.json
# The common experiment (the paper's closing wish): the three setups' fair runs in one directory
share arm-matched common-fair '*'
share yumi-table-fair common-fair '*'
share playground-fair-reset10 common-fair '*'
# Exploratory: the open-loop learners without context, per start regime.
run playground-blind-reset1 playground-blind-reset1.json
run playground-blind-random playground-blind-random.json
# Exploratory: the Gymnasium worlds (each episode from one fixed reset), one worker beside the ablations.
run gym-pendulum gym-pendulum-matched.json --workers 1
run gym-reacher gym-reacher-matched.json --workers 1
# saht's ablations: one switch off per file, 5 seeds, 25,000 primitives.
for f in default recall-off repair-off macros-off module-interest goal-predictor-off eval-competence \
  teacher-transitions-off; do
  run saht-ablations-fair "saht-ablation-fair-$f.json"
done
# The noisy YuMi table ran first (a session's machine was shut down while the distractors ran
# beside it; their runs were lost and rerun whole in the next session, in this order).
run yumi-table-noisy-fair yumi-table-noisy-fair.json
run playground-distractors-fair playground-distractors-fair.json
run playground-noisy-fair playground-noisy-fair.json
run yumi-table-physics-fair yumi-table-physics-fair.json
# Single learners and the peers.
run playground-sac-her-fair playground-sac-her-fair.json
run arm-tools arm-tools-matched.json
run arm-tools-planners arm-tools-matched-planners.json --seeds 0-9
run priors chime-priors-playground-all.json
share priors priors-single '*'
run priors chime-priors-playground-none.json
run arm-imgep-long arm-tools-matched.json --learners amb,rmb,frgb --seeds 0-2 --primitives 20000 --eval-every-primitives 5000
for p in no-bottom-up no-heading no-keep-away no-kind-coding no-one-route; do
  run priors-single "chime-priors-playground-$p.json"
done
run priors-distractors chime-priors-playground-distractors-all.json
share priors-distractors priors-distractors-single '*'
run priors-distractors chime-priors-playground-distractors-none.json
for p in no-bottom-up no-heading no-keep-away no-kind-coding no-one-route; do
  run priors-distractors-single "chime-priors-playground-distractors-$p.json"
done
