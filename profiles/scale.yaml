# scale: the paper-scale dry run on synthetic data (benchmarks/scale_dry_run.py runs it; docs/scale.md).
# One synthetic root with >= 100,000 training tokens (~145,000 tagged scenarios), the paper's
# 100k training split, the feature cache of every split token, a few optimiser steps of the
# paper-size model, and Test14 mining with the paper's N = 100, K = 20. Sized for the data paths,
# not for a result: nothing downstream of `mine` runs.
synth:
  logs: 146               # 146 x 600 s: ~735 tokens a log (26 of 30 scenes valid), ~107,000 tokens
  log_duration_s: 600.0   # long logs: the devkit's 2 + 2 edge scenes cost 13% instead of 36%
split:
  train_size: 100000      # the paper's 100k
  test_log_fraction: 0.05 # 7 test logs (~5,900 tokens; >= 100 of only 3 challenge types: see mine.pool_split) ...
  val_log_fraction: 0.02  # ... 3 val logs; the rest trains
  test_log_fraction_max: 0.1  # the type cover may take up to 14 test logs
# The paper-size model (profiles/paper.yaml), a few steps of the release's per-device batch.
model:
  dim: 128
  num_heads: 4
  encoder_depth: 4
  decoder_depth: 4
  num_modes: 12
  fourier_frequencies: 64
  points_hidden: [128, 256]
  agent_encoder:
    stem_dim: 32
    level_dims: [32, 64, 128]
    level_depths: [2, 2, 2]
    level_heads: [2, 4, 8]
train:
  optim:
    warmup_epochs: 0      # CSFI from the first step: its cost is part of the figure
    epochs: 1
  batch_size: 32          # the release's anchors per device
  limit_train_batches: 20 # optimiser steps timed (benchmarks/scale_dry_run.py --train-steps)
  limit_val_batches: 2
# Test14 as PlanTF built it: 100 per type mined with PDM-Closed, the 20 worst kept; 20 random.
mine:
  pool_split: train       # the 7 test logs hold < 100 of 11 of the 14 types; the 100k training split holds >= 100 of
                          #   12 (changing_lane 80, near_multiple_vehicles none). Mining's cost is per pool scenario,
                          #   whichever split it comes from: the dry run mines where the paper's N exists
  pool_per_type: 100
  keep_per_type: 20
  stationary_per_type: 0  # the stationary set is the analyses' input, not part of this dry run
