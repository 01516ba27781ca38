# The pipeline: each stage is one thin script in pipeline/ calling cafe_ad; params.yaml holds
# every knob. `dvc repro` runs what changed; `dvc exp run -S section.key=value` tries a change.
# Stages marked persist resume after a crash: they keep finished pieces whose fingerprint
# (the params and inputs that made them) still matches, and redo the rest.
stages:
  synth:
    # The synthetic nuPlan-format root (maps + log DBs). With a real nuPlan root configured
    # (data.nuplan_root or NUPLAN_DATA_ROOT) it writes only data/nuplan/SOURCE.json.
    cmd: python pipeline/synth.py
    deps:
      - pipeline/synth.py
      - cafe_ad/synth
      - cafe_ad/nuplan
      - cafe_ad/stages/synth.py
    params:
      - data
      - synth
    outs:
      - data/nuplan:
          persist: true

  extract:
    cmd: python pipeline/extract.py
    deps:
      - pipeline/extract.py
      - cafe_ad/stages/extract.py
      - cafe_ad/scenarios
      - cafe_ad/nuplan
      - data/nuplan
    params:
      - data
      - scenario
      - extract
    outs:
      - data/scenarios/scenarios.parquet
      - data/scenarios/logs.parquet
    metrics:
      - reports/scenario_stats.json:
          cache: false
    plots:
      - reports/long_tail.png:
          cache: false

  split:
    cmd: python pipeline/split.py
    deps:
      - pipeline/split.py
      - cafe_ad/stages/split.py
      - cafe_ad/scenarios
      - data/scenarios/scenarios.parquet
    params:
      - split
    outs:
      - data/split/split.parquet
      - data/split/scenario_types.json
      - data/split/dominant_types.json
    metrics:
      - reports/split.json:
          cache: false

  cache:
    cmd: python pipeline/cache.py
    deps:
      - pipeline/cache.py
      - cafe_ad/stages/cache.py
      - cafe_ad/features
      - cafe_ad/nuplan
      - data/nuplan
      - data/split/split.parquet
    params:
      - data
      - cache
    outs:
      - data/cache:
          persist: true

  train:
    # One planner variant per matrix item: `dvc repro` trains the whole APT x CSFI ablation.
    matrix:
      variant: [pluto, apt, csfi, cafe]
    cmd: python pipeline/train.py --variant ${item.variant}
    deps:
      - pipeline/train.py
      - cafe_ad/stages/train.py
      - cafe_ad/training
      - cafe_ad/model
      - cafe_ad/features
      - data/cache
      - data/split/scenario_types.json
      - data/split/dominant_types.json
    params:
      - model
      - train
      - cache.out_dir
      - cache.sample_rate_hz
      - cache.history_s
      - cache.cost_map
    outs:
      - data/train/${item.variant}:
          persist: true  # resumes from last.ckpt when the fingerprint matches
    metrics:
      - reports/train/${item.variant}.json:
          cache: false
    plots:
      - reports/train/${item.variant}/plots/metrics:
          cache: false
          x: step
