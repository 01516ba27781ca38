"""The browser's index: failing metrics, which scenarios get a page, the breakdown per planner."""

from __future__ import annotations

import numpy as np
import pandas as pd

from cafe_ad.browse.index import PageKey, failing_metrics, index_rows, metric_breakdown, select_pages
from cafe_ad.browse.scene import delta, delta_line

METRICS = ["no_ego_at_fault_collisions", "ego_progress_along_expert_route"]


def _results() -> pd.DataFrame:
    rows = []
    # (planner, split, token, type, score, collisions, progress)
    for planner, split, token, typ, score, col, prog in [
        ("idm", "hard", "a1", "turn", 0.2, 0.0, 0.9),
        ("idm", "random", "a1", "turn", 0.2, 0.0, 0.9),
        ("pdm", "hard", "a1", "turn", 0.9, 1.0, 0.9),
        ("idm", "hard", "b1", "turn", 0.5, 1.0, 0.5),
        ("idm", "hard", "c1", "stop", 0.7, 1.0, np.nan),
        ("pdm", "hard", "c1", "stop", 1.0, 1.0, 1.0),
        ("idm", "hard", "d1", "stop", np.nan, np.nan, np.nan),
    ]:
        rows.append(
            {
                "planner": planner,
                "split": split,
                "observation": "reactive",
                "token": token,
                "scenario_type": typ,
                "log_name": "log",
                "status": "failed" if np.isnan(score) else "ok",
                "score": score,
                METRICS[0]: col,
                METRICS[1]: prog,
            }
        )
    return pd.DataFrame(rows)


def test_failing_metrics_are_the_scored_ones_below_the_threshold():
    fails = failing_metrics(_results(), METRICS, fail_below=1.0)
    assert fails[0] == METRICS  # collisions 0, progress 0.9
    assert fails[2] == [METRICS[1]]
    assert fails[4] == []  # progress unscored (NaN) is not a failure
    assert failing_metrics(_results(), METRICS, fail_below=0.6)[3] == [METRICS[1]]


def test_pages_are_worst_first_one_type_at_a_time_and_capped():
    keys = {PageKey("reactive", t, typ) for t, typ in [("a1", "turn"), ("b1", "turn"), ("c1", "stop"), ("d1", "stop")]}
    chosen = select_pages(_results(), keys, max_pages=3)
    # worst: d1 (failed, 0) in stop, a1 (0.2) in turn; then the next of each type in turn
    assert [k.token for k in chosen] == ["d1", "a1", "c1"]
    assert select_pages(_results(), keys, max_pages=0) == []
    assert len(select_pages(_results(), keys, max_pages=10)) == 4
    assert select_pages(_results(), {PageKey("reactive", "b1", "turn")}, 5) == [PageKey("reactive", "b1", "turn")]


def test_index_has_one_row_per_run_and_links_only_written_pages():
    page = PageKey("reactive", "a1", "turn")
    rows = index_rows(_results(), {"reactive": METRICS}, 1.0, [page])
    assert len(rows) == len(_results())
    linked = [r for r in rows if r["page"]]
    assert {(r["planner"], r["split"]) for r in linked} == {("idm", "hard"), ("idm", "random"), ("pdm", "hard")}
    assert all(r["page"] == "scenarios/reactive/a1_turn.html" for r in linked)
    failed = next(r for r in rows if r["token"] == "d1")
    assert failed["score"] is None and failed["status"] == "failed"


def test_breakdown_holds_each_planner_once_with_every_metric():
    out = metric_breakdown(_results(), PageKey("reactive", "a1", "turn"), METRICS)
    assert set(out) == {"idm", "pdm"}
    assert out["idm"] == {"status": "ok", "score": 0.2, "metrics": [0.0, 0.9]}
    assert metric_breakdown(_results(), PageKey("reactive", "c1", "stop"), METRICS)["idm"]["metrics"] == [1.0, None]


def _undelta(encoded, n):  # what player.js does
    out, last = [], 0
    for v in encoded:
        last = last if v is None else last + v
        out.append(None if v is None else last)
    return out + [last] * (n - len(out))


def test_delta_encoding_round_trips_with_gaps_and_trimmed_tails():
    series = [5, 7, None, 6, 6, 6, 6]
    enc = delta(series, trim=True)
    assert enc == [5, 2, None, -1]  # the stopped tail is dropped
    assert _undelta(enc, len(series)) == series
    assert _undelta(delta([3, 3, 3], trim=True), 3) == [3, 3, 3]
    line = [10, 20, 11, 22, 13, 21]
    assert delta_line(line) == [10, 20, 1, 2, 2, -1]


def test_index_lists_only_the_metrics_of_each_runs_observation_model():
    """An open-loop row lists its failing open-loop metrics only, a closed-loop row its CLS ones."""
    ols = "planner_expert_average_l2_error_within_bound"
    table = pd.concat(
        [_results().assign(**{ols: 0.0}), _results().assign(observation="open_loop", **{ols: 0.2})], ignore_index=True
    )
    rows = index_rows(table, {"reactive": METRICS, "open_loop": [ols]}, 1.0, [])
    closed = [r for r in rows if r["observation"] == "reactive"]
    opened = [r for r in rows if r["observation"] == "open_loop"]
    assert len(closed) == len(opened) == len(_results())
    assert all(ols not in r["failing"] for r in closed)
    assert all(r["failing"] == [ols] for r in opened)
    assert any(METRICS[0] in r["failing"] for r in closed)
