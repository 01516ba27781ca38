# cafe-ad parameters: every knob of the pipeline, with its default, lives here and only here.
# The code reads each section into a frozen dataclass that rejects unknown and missing keys.
# Profiles in profiles/ override parts of this file: `cafe-ad params --profile tiny|paper`.
# Change one knob for one experiment with `dvc exp run -S section.key=value`.

data:
  # A real nuPlan data root (the folder holding nuplan-v1.1/ and maps/), or null to use the
  # synthetic world that the synth stage writes. NUPLAN_DATA_ROOT, NUPLAN_MAPS_ROOT and
  # NUPLAN_DB_FILES are honoured too (see cafe_ad/nuplan/roots.py for the precedence).
  nuplan_root: null
  synthetic_root: data/nuplan     # written by the synth stage
  maps_version: nuplan-maps-v1.0  # the map root's json file name, without .json
  db_glob: nuplan-v1.1/splits/*/*.db

scenario:
  # The devkit's scenario window (nuplan_scenario_mapping.yaml gives every type [15.0, -3.0]).
  duration_s: 15.0        # window length
  offset_s: -3.0          # window start relative to the tagged frame
  subsample_ratio: 0.5    # 20 Hz lidar_pc rows -> 10 Hz

# --- synth: the synthetic nuPlan-format world (cafe_ad/synth) ---
synth: {}

# --- extract: scenario metadata and long-tail statistics (cafe_ad/scenarios) ---
extract: {}

# --- split: train/val/test tokens, type ids, dominant-type mask (cafe_ad/scenarios) ---
split: {}

# --- cache: PLUTO-style features in Parquet shards (cafe_ad/features) ---
cache: {}
