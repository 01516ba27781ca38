"""Two published studies on the same world, paired over the scenarios both ran.

    .venv/bin/python benchmarks/compare_studies.py reports/study-A reports/study-B

Reads each folder's scenario_scores.csv (benchmarks/study.py writes it) and prints, for every run
(seed, planner, observation, split) both hold, B - A (CLS x100) with its paired bootstrap
interval over the shared scenarios (``analyze.bootstrap`` and the failed-run rule of this
checkout's params.yaml). A run with fewer shared scenarios than either study's is flagged: the
worlds or the mined sets differ and the pairing covers only part of them.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from cafe_ad.analysis.config import AnalyzeConfig  # noqa: E402
from cafe_ad.analysis.scenario_scores import SCENARIO_SCORES_FILE as SCORES  # noqa: E402
from cafe_ad.analysis.scenario_scores import paired_across, read_scenario_scores  # noqa: E402
from cafe_ad.config import load_section  # noqa: E402
from cafe_ad.sim.metrics.config import failed_as_zero  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("baseline", type=Path, help="a published study folder (A)")
    ap.add_argument("compared", type=Path, help="a published study folder (B)")
    ap.add_argument("--params", type=Path, default=REPO / "params.yaml")
    args = ap.parse_args()
    for folder in (args.baseline, args.compared):
        if not (folder / SCORES).exists():
            raise SystemExit(f"{folder}: no {SCORES} (published before the study kept its scenario scores)")
    a, b = (read_scenario_scores(folder / SCORES) for folder in (args.baseline, args.compared))
    boot = load_section(AnalyzeConfig, "analyze", args.params).bootstrap
    table = paired_across(a, b, failed_as_zero(args.params), boot)
    print(f"B - A, CLS x100, {boot.confidence:.0%} paired bootstrap over shared scenarios")
    print(f"  A = {args.baseline}\n  B = {args.compared}")
    for row in table.itertuples(index=False):
        full = min(row.n_baseline, row.n_compared)
        note = "" if row.n >= full else f"  (only {row.n} of {full} scenarios shared)"
        print(
            f"  seed {row.seed} {row.planner:<14} {row.observation:<11} {row.split:<10} "
            f"A {row.baseline_score:5.1f}  B {row.compared_score:5.1f}  "
            f"B-A {row.difference:+5.1f} [{row.low:+.1f}, {row.high:+.1f}] n={row.n}: {row.reading}{note}"
        )
    if table.empty:
        print("  no run in both studies")
    return 0


if __name__ == "__main__":
    sys.exit(main())
