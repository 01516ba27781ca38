# study: the experiment whose differences can be read (benchmarks/study.py runs it: `make study`).
# A synthetic world of >= 20,000 training tokens, Test14-hard and -random with K = 10 per type
# where the test logs hold them, a stationary set of up to 20 per static type, pluto and cafe trained with
# 3 seeds (the seeds: benchmarks/study.py --seeds), closed-loop CLS-NR without and with
# post-processing. Sized for 2 CPU cores in at most 150 minutes with the trainings two at a time
# (make study: --jobs 2): that is what fixes the training budget (2,000 optimiser steps of 4
# anchors a model), not what the learning curve asks for. The planning heads regress along the
# reference line (model.trajectory_frame; PLUTO's own ego frame is the overlay
# benchmarks/overlays/study_2000_steps.yaml): at this budget the ego-frame heads turn about a
# third as far as the expert and the planners leave the road in closed loop.
# What it leaves out to fit: CLS-R and the open-loop score (CLS-NR is the study's measure), the
# APT and CSFI ablation arms (Table II), the hybrids on Test14-hard.
synth:
  logs: 34                # 34 x 600 s: ~800 tokens a log; 5 test, 1 val, 28 train logs
  log_duration_s: 600.0   # long logs: the devkit's 2 + 2 edge scenes cost 13% instead of 36%
split:
  train_size: 100000      # every train token (more than there are)
  test_log_fraction: 0.15 # 5 test logs: K = 10 of most challenge types
  val_log_fraction: 0.03  # 1 val log ...
  val_size: 512           # ... of which a fixed uniform sample validates (every epoch, every model)
  test_log_fraction_max: 0.25  # the type cover may add test logs for a missing type
train:
  optim:
    warmup_epochs: 1      # the CSFI-free phase: the first half
    epochs: 2
  limit_train_batches: 1000  # 2 x 1000 = 2,000 optimiser steps of 4 anchors (8,000 anchors, ~35% of one pass)
model:
  trajectory_frame: reference_line  # arc length and offset along each candidate's line (cafe_ad/model/line_frame.py)
mine:
  pool_per_type: 15       # N = 15 simulated with PDM-Closed per type, the K = 10 worst kept
  keep_per_type: 10       # Test14-random: 10 random per type
  stationary_per_type: 20  # static-type scenarios whose expert moves off, per type (53 in all: most types have fewer)
evaluate:
  planner_splits:         # CLS-NR only (planner_observations); the hybrids on Test14-random
    pluto_hybrid: [random]
    cafe_hybrid: [random]
  planner_observations:
    log_replay: [nonreactive]
    idm: [nonreactive]
    pdm_closed: [nonreactive]
    pluto: [nonreactive]
    cafe: [nonreactive]
    pluto_hybrid: [nonreactive]
    cafe_hybrid: [nonreactive]
report:
  metrics_observation: nonreactive
  interval_observations: [nonreactive]
  pairs:
    - [pluto, cafe]
    - [pluto_hybrid, cafe_hybrid]
notebooks:                # the study runs no curate stage: no curation notebook
  names: [relevance_quantiles, pruning_statistics, long_tail]
