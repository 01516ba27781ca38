"""How drivable is the built world? Figures of issue 12 §1 from the extract and split outputs.

Reads ``data/scenarios/scenarios.parquet`` (extract) and ``data/split/split.parquet`` (split) of
the current root and prints, as one json document:

  - turning share: scenarios whose expert future ends more than ``--lateral-m`` (3 m) to the side
    at the descriptors' horizon (8 s; ``future_lateral_m``, ego frame), over the training samples
    (split rows of ``train``) and over all scenarios (one row per token);
  - standing share: samples whose expert moves less than ``descriptors.moving_threshold_m`` (1 m)
    over the horizon (``expert_moves`` false);
  - the static-type share (``extract.static_types``, over tag rows as reports/scenario_stats.json);
  - the count of each turn / lane-change type (all tag rows);
  - the 14 challenge types' scenario counts in the test split (all tags of the test tokens, as the
    mine stage counts them) and which are absent.

    dvc repro synth extract split && python benchmarks/bench_world_figures.py
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
TURN_TYPES = (
    "starting_left_turn",
    "starting_right_turn",
    "starting_u_turn",
    "starting_high_speed_turn",
    "starting_low_speed_turn",
    "starting_protected_cross_turn",
    "starting_protected_noncross_turn",
    "starting_unprotected_cross_turn",
    "starting_unprotected_noncross_turn",
    "starting_straight_traffic_light_intersection_traversal",
    "starting_straight_stop_sign_intersection_traversal",
    "changing_lane",
    "changing_lane_to_left",
    "changing_lane_to_right",
    "changing_lane_with_lead",
    "changing_lane_with_trail",
    "high_lateral_acceleration",
)


def figures(
    scenarios: pd.DataFrame,
    split: pd.DataFrame,
    static_types: tuple[str, ...],
    challenge: tuple[str, ...],
    lateral_m: float,
) -> dict:
    """The figures of the module docstring (plain numbers, json-ready)."""
    per_token = scenarios.drop_duplicates("token").set_index("token")
    train = per_token.loc[split.loc[split["split"] == "train", "token"]]
    turning = lambda t: float((t["future_lateral_m"].abs() > lateral_m).mean()) if len(t) else float("nan")  # noqa: E731
    test_tokens = set(split.loc[split["split"] == "test", "token"])
    test_tags = scenarios[scenarios["token"].isin(test_tokens)]
    challenge_counts = {t: int((test_tags["scenario_type"] == t).sum()) for t in challenge}
    types = scenarios["scenario_type"]
    return {
        "train_samples": int(len(train)),
        "tokens": int(len(per_token)),
        "turning_share_train": turning(train),
        "turning_share_all": turning(per_token),
        "standing_share_train": float((~train["expert_moves"].astype(bool)).mean()),
        "standing_share_all": float((~per_token["expert_moves"].astype(bool)).mean()),
        "static_share_tags": float(types.isin(static_types).mean()),
        "turn_and_lane_change_counts": {t: int((types == t).sum()) for t in TURN_TYPES},
        "challenge_in_test": challenge_counts,
        "challenge_absent_from_test": sorted(t for t, n in challenge_counts.items() if n == 0),
        "test_logs": int(split.loc[split["split"] == "test", "log_name"].nunique()),
    }


def main() -> None:
    from cafe_ad.config import read_yaml

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--lateral-m", type=float, default=3.0)
    args = ap.parse_args()
    params = read_yaml(ROOT / "params.yaml")
    scenarios = pd.read_parquet(ROOT / "data/scenarios/scenarios.parquet")
    split = pd.read_parquet(ROOT / "data/split/split.parquet")
    out = figures(
        scenarios, split, tuple(params["extract"]["static_types"]), tuple(params["mine"]["types"]), args.lateral_m
    )
    print(json.dumps(out, indent=1, default=lambda v: np.asarray(v).tolist()))


if __name__ == "__main__":
    main()
