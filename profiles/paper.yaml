# paper: real nuPlan at the paper scale. Set data.nuplan_root (or NUPLAN_DATA_ROOT) first.

# The PLUTO / CAFE-AD planner at the paper's size (pluto_model.yaml; 4,245,503 params with the
# classifier). The paper also uses 48 agents: that is cache.max_agents, not a model key.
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

# Training as released (CAFE-AD trainer; 4x A30 with 32 anchors each = 128 per step).
train:
  optim:
    warmup_epochs: 3
    epochs: 25
  batch_size: 32
  devices: 4
  num_workers: 8
  torch_threads: 0            # GPU machines: torch decides
  limit_train_batches: null
  limit_val_batches: null

# Test14-hard / Test14-random as PlanTF built them: 100 scenarios per type mined with
# PDM-Closed, the 20 worst kept; 20 random per type.
mine:
  pool_per_type: 100
  keep_per_type: 20
  stationary_per_type: 20

# Every curation strategy at the split's size; the hard proxy scores 2000 training candidates
# with PDM-Closed (CLS-NR): ~11 CPU s each on the synthetic world, so ~6 CPU-hours (8 workers).
curate:
  strategies: [uniform, type_cap, balanced, dedup, hard]
  type_cap: 4000
  runs:                   # every strategy, both methods, with and without post-processing, CLS-NR and CLS-R
    strategies: [uniform, type_cap, balanced, dedup, hard]
    variants: [pluto, cafe]
    planners: [pluto, cafe, pluto_hybrid, cafe_hybrid]
    splits: [hard, random]
    observations: [nonreactive, reactive]
  hard:
    proxy_pool: 2000
    workers: 8
