# tiny: the end-to-end test profile. Every stage runs on a handful of short logs, in minutes.
# Apply with `cafe-ad params --profile tiny` (rewrites params.yaml; `git checkout params.yaml`
# returns to the default).
synth:
  logs: 3
  log_duration_s: 160.0   # 8 scenes of 20 s; the devkit's scene rule keeps the middle 4
extract:
  workers: 2
split:
  train_size: 2000
cache:
  workers: 2
train:                    # every variant trains 2 epochs of 2 batches: warm-up, then CSFI
  optim:
    warmup_epochs: 1
    epochs: 2
  batch_size: 2
  num_workers: 0
  limit_train_batches: 2
  limit_val_batches: null  # the whole (small) val split
mine:                     # 2 challenge types, 2 scenarios each mined, the worst 1 kept (and 1 random):
                          # every evaluate stage runs 2 + 2 Test14 scenarios (the suite's time is in them)
  types: [starting_left_turn, following_lane_with_lead]
  pool_per_type: 2
  keep_per_type: 1
  stationary_per_type: 1
curate:                   # every strategy, on 40 of the train logs' scenarios; `hard` scores 3 with PDM-Closed
  strategies: [uniform, type_cap, balanced, dedup, hard]
  size: 40
  type_cap: 5
  hard:
    proxy_pool: 3
