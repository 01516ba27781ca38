# The pipeline: each stage is one thin script in pipeline/ calling cafe_ad; params.yaml holds
# every knob. `dvc repro` runs what changed; `dvc exp run -S section.key=value` tries a change.
# Stages marked persist resume after a crash: they keep finished pieces whose fingerprint
# (the params and inputs that made them) still matches, and redo the rest.
# Each stage names as deps every module its code reaches through its imports, plumbing aside
# (config, io, outputs, execution: tests/test_fingerprints.py checks it), so a code change reruns it.
stages:
  synth:
    # The synthetic nuPlan-format root (maps + log DBs). With a real nuPlan root configured
    # (data.nuplan_root or NUPLAN_DATA_ROOT) it writes only data/nuplan/SOURCE.json.
    cmd: python pipeline/synth.py
    deps:
      - pipeline/synth.py
      - cafe_ad/synth
      - cafe_ad/idm.py
      - cafe_ad/geometry.py
      - cafe_ad/constants.py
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
      - cafe_ad/geometry.py
      - cafe_ad/outputs.py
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
      - cafe_ad/nuplan
      - cafe_ad/outputs.py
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

  curate:
    # One curated training split per strategy (curate.strategies; the matrix reads that list, so a
    # profile choosing other strategies gets other stages): the split's log assignment and val/test
    # rows, the training rows chosen by the strategy. One item per strategy: `dvc repro` redoes
    # only what changed. `hard` simulates a pool of candidates with its proxy (PDM-Closed, CLS-NR).
    matrix:
      strategy: ${curate.strategies}
    cmd: python pipeline/curate.py --strategy ${item.strategy}
    deps:
      - pipeline/curate.py
      - cafe_ad/stages/curate.py
      - cafe_ad/constants.py
      - cafe_ad/features
      - cafe_ad/geometry.py
      - cafe_ad/model
      - cafe_ad/nuplan
      - cafe_ad/outputs.py
      - cafe_ad/curation
      - cafe_ad/scenarios
      - cafe_ad/sim
      - cafe_ad/idm.py
      - data/nuplan
      - data/scenarios/scenarios.parquet
      - data/scenarios/logs.parquet
      - data/split/split.parquet
      - reports/split.json
    params: [curate, split, extract.static_types, sim, planners, metrics, scenario, data]
    outs:
      - data/curate/${item.strategy}

  cache:
    cmd: python pipeline/cache.py
    deps:
      - pipeline/cache.py
      - cafe_ad/stages/cache.py
      - cafe_ad/outputs.py
      - cafe_ad/features
      - cafe_ad/geometry.py
      - cafe_ad/constants.py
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
      - cafe_ad/curation
      - cafe_ad/geometry.py
      - cafe_ad/nuplan
      - cafe_ad/scenarios
      - cafe_ad/outputs.py
      - cafe_ad/training
      - cafe_ad/model
      - cafe_ad/features
      - data/cache
      - data/split/scenario_types.json
      - data/split/dominant_types.json
    params:
      - model
      - train
      - cache  # the whole section: model.pt carries it (the features the model was trained on)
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

  train_curated:
    # The planners trained on each curated split (curate.runs: strategies x variants): the train
    # stage's steps and seed on the strategy's training tokens, CSFI with the split's own dominant
    # mask, into <curate.runs.root>/<strategy>/ (cafe_ad/curation/runs.py).
    matrix:
      strategy: ${curate.runs.strategies}
      variant: ${curate.runs.variants}
    cmd: python pipeline/train.py --variant ${item.variant} --curated ${item.strategy}
    deps:
      - pipeline/train.py
      - cafe_ad/stages/train.py
      - cafe_ad/curation
      - cafe_ad/geometry.py
      - cafe_ad/nuplan
      - cafe_ad/scenarios
      - cafe_ad/curation/runs.py
      - cafe_ad/outputs.py
      - cafe_ad/training
      - cafe_ad/model
      - cafe_ad/features
      - data/cache
      - data/split/scenario_types.json
      - data/curate/${item.strategy}
    params: [model, train, cache, curate.runs, curate.out_dir]
    outs:
      - data/curated_runs/${item.strategy}/train/${item.variant}:
          persist: true
    metrics:
      - data/curated_runs/${item.strategy}/reports/${item.variant}.json:
          cache: false

  mine:
    # Test14-hard / Test14-random on any data: challenge-type scenarios of the test split, N per
    # type simulated with PDM-Closed and the K worst kept; K random per type. Absent or short
    # types are listed in reports/mine.json, never padded. Also the stationary set: static-type
    # test scenarios whose expert moves off (the stationary-progress analysis).
    cmd: python pipeline/mine.py
    deps:
      - pipeline/mine.py
      - cafe_ad/sim
      - cafe_ad/idm.py
      - cafe_ad/stages/mine.py
      - cafe_ad/constants.py
      - cafe_ad/features
      - cafe_ad/geometry.py
      - cafe_ad/model
      - cafe_ad/nuplan
      - cafe_ad/scenarios
      - cafe_ad/outputs.py
      - data/split/split.parquet
      - data/scenarios/scenarios.parquet
      - data/scenarios/logs.parquet
      - data/nuplan
    params: [mine, metrics, sim, planners, scenario, data, extract.static_types]
    outs:
      - data/mine/test14_hard.parquet
      - data/mine/test14_random.parquet
      - data/mine/stationary_moving.parquet
      - data/mine/pool_results.parquet
    metrics:
      - reports/mine.json:
          cache: false

  evaluate:
    # Rule-based planners in closed loop with nuPlan's scoring, on the mined splits (the two
    # Test14 splits and the stationary set):
    # CLS-NR (nonreactive agents), CLS-R (reactive) and nuPlan's open-loop score OLS (the ego
    # replays the log; the Test14 splits). One process per planner.
    matrix:
      planner: [log_replay, idm, pdm_closed]
    cmd: python pipeline/evaluate.py --planner ${item.planner}
    deps:
      - pipeline/evaluate.py
      - cafe_ad/sim
      - cafe_ad/idm.py
      - cafe_ad/stages/evaluate.py
      - cafe_ad/constants.py
      - cafe_ad/curation
      - cafe_ad/features
      - cafe_ad/geometry.py
      - cafe_ad/model
      - cafe_ad/nuplan
      - cafe_ad/scenarios
      - cafe_ad/outputs.py
      - data/mine/test14_hard.parquet
      - data/mine/test14_random.parquet
      - data/mine/stationary_moving.parquet
      - data/nuplan
    params: [evaluate, metrics, sim, planners, scenario, data, history]
    outs:
      - data/histories/${item.planner}  # compact simulation histories (the browse stage's input)
      - data/eval/${item.planner}_nonreactive_hard.parquet
      - data/eval/${item.planner}_reactive_hard.parquet
      - data/eval/${item.planner}_nonreactive_random.parquet
      - data/eval/${item.planner}_reactive_random.parquet
      - data/eval/${item.planner}_nonreactive_stationary.parquet
      - data/eval/${item.planner}_open_loop_hard.parquet
      - data/eval/${item.planner}_open_loop_random.parquet
    metrics:
      - reports/eval/${item.planner}_nonreactive_hard.json:
          cache: false
      - reports/eval/${item.planner}_reactive_hard.json:
          cache: false
      - reports/eval/${item.planner}_nonreactive_random.json:
          cache: false
      - reports/eval/${item.planner}_reactive_random.json:
          cache: false
      - reports/eval/${item.planner}_nonreactive_stationary.json:
          cache: false
      - reports/eval/${item.planner}_open_loop_hard.json:
          cache: false
      - reports/eval/${item.planner}_open_loop_random.json:
          cache: false

  evaluate_learned:
    # The learned planners without post-processing: Table I, the stationary set, the long tail.
    matrix:
      planner: [pluto, cafe]
    cmd: python pipeline/evaluate.py --planner ${item.planner}
    deps:
      - pipeline/evaluate.py
      - cafe_ad/sim
      - cafe_ad/idm.py
      - cafe_ad/stages/evaluate.py
      - cafe_ad/constants.py
      - cafe_ad/curation
      - cafe_ad/geometry.py
      - cafe_ad/nuplan
      - cafe_ad/scenarios
      - cafe_ad/outputs.py
      - cafe_ad/model
      - cafe_ad/features
      - data/mine/test14_hard.parquet
      - data/mine/test14_random.parquet
      - data/mine/stationary_moving.parquet
      - data/nuplan
      - data/train
    params: [evaluate, metrics, sim, planners, scenario, data, train.out_dir, history]  # features: the model.pt's own
    outs:
      - data/histories/${item.planner}
      - data/eval/${item.planner}_nonreactive_hard.parquet
      - data/eval/${item.planner}_reactive_hard.parquet
      - data/eval/${item.planner}_nonreactive_random.parquet
      - data/eval/${item.planner}_reactive_random.parquet
      - data/eval/${item.planner}_nonreactive_stationary.parquet
      - data/eval/${item.planner}_open_loop_hard.parquet
      - data/eval/${item.planner}_open_loop_random.parquet
    metrics:
      - reports/eval/${item.planner}_nonreactive_hard.json:
          cache: false
      - reports/eval/${item.planner}_reactive_hard.json:
          cache: false
      - reports/eval/${item.planner}_nonreactive_random.json:
          cache: false
      - reports/eval/${item.planner}_reactive_random.json:
          cache: false
      - reports/eval/${item.planner}_nonreactive_stationary.json:
          cache: false
      - reports/eval/${item.planner}_open_loop_hard.json:
          cache: false
      - reports/eval/${item.planner}_open_loop_random.json:
          cache: false

  evaluate_ablation:
    # The APT x CSFI ablation arms: Test14-hard, CLS-NR and CLS-R (Table II, the long tail);
    # evaluate.planner_splits / planner_observations say so, cafe_ad/outputs.py resolves the same.
    matrix:
      planner: [apt, csfi]
    cmd: python pipeline/evaluate.py --planner ${item.planner}
    deps:
      - pipeline/evaluate.py
      - cafe_ad/sim
      - cafe_ad/idm.py
      - cafe_ad/stages/evaluate.py
      - cafe_ad/constants.py
      - cafe_ad/curation
      - cafe_ad/geometry.py
      - cafe_ad/nuplan
      - cafe_ad/scenarios
      - cafe_ad/outputs.py
      - cafe_ad/model
      - cafe_ad/features
      - data/mine/test14_hard.parquet
      - data/nuplan
      - data/train
    params: [evaluate, metrics, sim, planners, scenario, data, train.out_dir, history]  # features: the model.pt's own
    outs:
      - data/histories/${item.planner}
      - data/eval/${item.planner}_nonreactive_hard.parquet
      - data/eval/${item.planner}_reactive_hard.parquet
    metrics:
      - reports/eval/${item.planner}_nonreactive_hard.json:
          cache: false
      - reports/eval/${item.planner}_reactive_hard.json:
          cache: false

  evaluate_hybrid:
    # The learned planners with PLUTO's post-processing: Table I (Test14-hard and -random).
    matrix:
      planner: [pluto_hybrid, cafe_hybrid]
    cmd: python pipeline/evaluate.py --planner ${item.planner}
    deps:
      - pipeline/evaluate.py
      - cafe_ad/sim
      - cafe_ad/idm.py
      - cafe_ad/stages/evaluate.py
      - cafe_ad/constants.py
      - cafe_ad/curation
      - cafe_ad/geometry.py
      - cafe_ad/nuplan
      - cafe_ad/scenarios
      - cafe_ad/outputs.py
      - cafe_ad/model
      - cafe_ad/features
      - data/mine/test14_hard.parquet
      - data/mine/test14_random.parquet
      - data/nuplan
      - data/train
    params: [evaluate, metrics, sim, planners, scenario, data, train.out_dir, history]  # features: the model.pt's own
    outs:
      - data/histories/${item.planner}
      - data/eval/${item.planner}_nonreactive_hard.parquet
      - data/eval/${item.planner}_reactive_hard.parquet
      - data/eval/${item.planner}_nonreactive_random.parquet
      - data/eval/${item.planner}_reactive_random.parquet
      - data/eval/${item.planner}_open_loop_hard.parquet
      - data/eval/${item.planner}_open_loop_random.parquet
    metrics:
      - reports/eval/${item.planner}_nonreactive_hard.json:
          cache: false
      - reports/eval/${item.planner}_reactive_hard.json:
          cache: false
      - reports/eval/${item.planner}_nonreactive_random.json:
          cache: false
      - reports/eval/${item.planner}_reactive_random.json:
          cache: false
      - reports/eval/${item.planner}_open_loop_hard.json:
          cache: false
      - reports/eval/${item.planner}_open_loop_random.json:
          cache: false

  evaluate_curated:
    # The curated planners in closed loop (curate.runs: strategies x planners, on its splits and
    # observation models), each under <curate.runs.root>/<strategy>/eval/<planner>/ in the
    # evaluate stage's layout.
    matrix:
      strategy: ${curate.runs.strategies}
      planner: ${curate.runs.planners}
    cmd: python pipeline/evaluate.py --planner ${item.planner} --curated ${item.strategy} --no-progress
    deps:
      - pipeline/evaluate.py
      - cafe_ad/sim
      - cafe_ad/idm.py
      - cafe_ad/stages/evaluate.py
      - cafe_ad/constants.py
      - cafe_ad/curation
      - cafe_ad/geometry.py
      - cafe_ad/nuplan
      - cafe_ad/scenarios
      - cafe_ad/curation/runs.py
      - cafe_ad/outputs.py
      - cafe_ad/model
      - cafe_ad/features
      - data/mine/test14_hard.parquet
      - data/mine/test14_random.parquet
      - data/mine/stationary_moving.parquet
      - data/nuplan
      - data/curated_runs/${item.strategy}/train
    params: [evaluate, metrics, sim, planners, scenario, data, history, curate.runs]
    outs:
      - data/curated_runs/${item.strategy}/eval/${item.planner}

  analyze:
    # Relevance quantiles, pruning statistics, progress on stationary scenarios, long tail vs score.
    cmd: python pipeline/analyze.py
    deps:
      - pipeline/analyze.py
      - cafe_ad/analysis
      - cafe_ad/stages/analyze.py
      - cafe_ad/constants.py
      - cafe_ad/features
      - cafe_ad/geometry.py
      - cafe_ad/nuplan
      - cafe_ad/sim
      - cafe_ad/training
      - cafe_ad/outputs.py
      - cafe_ad/model
      - data/train/pluto
      - data/train/apt
      - data/train/csfi
      - data/train/cafe
      - data/eval
      - data/cache
      - data/split/split.parquet
      - data/split/dominant_types.json
      - data/scenarios/scenarios.parquet
    params:
      - analyze
      - extract.static_types
      - cache  # the whole section: a model trained on other features is refused
      - train.out_dir
      - evaluate.failed_scenarios
    outs:
      - data/analysis
    plots:
      - reports/analysis:
          cache: false
    metrics:
      - reports/analysis.json:
          cache: false

  report:
    # reports/README.md: the paper-style tables and figures, regenerated by every repro; and
    # reports/notebooks/: the analysis notebooks executed on this run's outputs, as HTML.
    cmd: python pipeline/report.py
    deps:
      - pipeline/report.py
      - cafe_ad/analysis
      - cafe_ad/stages/report.py
      - cafe_ad/constants.py
      - cafe_ad/curation
      - cafe_ad/features
      - cafe_ad/geometry.py
      - cafe_ad/idm.py
      - cafe_ad/model
      - cafe_ad/nuplan
      - cafe_ad/scenarios
      - cafe_ad/sim
      - cafe_ad/outputs.py
      - notebooks
      - data/eval
      - data/split/dominant_types.json
      - data/mine
      - data/analysis
      - reports/analysis
      - reports/analysis.json
      - reports/split.json
      - reports/scenario_stats.json
      - data/cache
      - data/curate
      - data/curated_runs
    params:
      - report
      - data
      - metrics
      - evaluate  # the notebooks it renders read the whole section (and the README its failed_scenarios)
      - analyze  # ... and this one (the README its seeds and intervals)
      - synth.seed
      - split.seed
      - mine.seed
      - train.seed
      - model.csfi_seed
      - cache.out_dir  # the cache summary's sample count
      - curate.out_dir  # reports/curation.md
      - curate.strategies
      - curate.runs  # the curated planners' closed-loop section of reports/curation.md
      - notebooks
    outs:
      - reports/README.md:
          cache: false
      - reports/curation.md:
          cache: false
      - reports/curation:  # its figures
          cache: false
      - reports/notebooks:  # the notebooks executed on this run, rendered with their figures
          cache: false

  browse:
    # reports/browser/: a static site of the simulated scenarios (open index.html, no server):
    # every evaluated run in a filterable, sortable index; up to browse.max_pages scenario pages
    # replaying two planners side by side from the evaluate stage's compact histories.
    cmd: python pipeline/browse.py
    deps:
      - pipeline/browse.py
      - cafe_ad/browse
      - cafe_ad/stages/browse.py
      - cafe_ad/constants.py
      - cafe_ad/features
      - cafe_ad/geometry.py
      - cafe_ad/idm.py
      - cafe_ad/model
      - cafe_ad/nuplan
      - cafe_ad/sim
      - cafe_ad/sim/history_store.py
      - data/eval
      - data/histories
      - data/nuplan
    params:
      - browse
      - history.out_dir
      - metrics  # the metric names the pages show per observation
      - data
    outs:
      - reports/browser:
          cache: false
