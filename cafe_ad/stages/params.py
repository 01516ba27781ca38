"""``cafe-ad params --profile NAME``: merge profiles/NAME.yaml into params.yaml, comments kept."""

from __future__ import annotations

import argparse
from pathlib import Path

from cafe_ad.config import DEFAULT_PARAMS, OPEN_MAPPINGS, PROFILES_DIR, ParamsError, apply_profile, read_yaml


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--profile", required=True, help="profile name: a file in profiles/ (tiny, paper)")
    p.add_argument("--params", type=Path, default=DEFAULT_PARAMS, help="params file to rewrite")
    p.add_argument("--profiles-dir", type=Path, default=PROFILES_DIR)


def check_profile_planners(profile: Path) -> None:
    """A profile's keys in the OPEN_MAPPINGS must be planners the evaluate stage knows (a typo
    would otherwise select nothing and leave that planner on its default runs)."""
    from cafe_ad.sim.evaluation import EVAL_PLANNERS

    doc = read_yaml(profile)
    for prefix in OPEN_MAPPINGS:
        node = doc
        for part in prefix.rstrip(".").split("."):
            node = node.get(part, {}) if isinstance(node, dict) else {}
        unknown = sorted(set(node) - set(EVAL_PLANNERS))
        if unknown:
            raise ParamsError(
                f"{profile}: unknown planner(s) {unknown} in {prefix.rstrip('.')} (known: {sorted(EVAL_PLANNERS)})"
            )


def run(args: argparse.Namespace) -> int:
    check_profile_planners(Path(args.profiles_dir) / f"{args.profile}.yaml")
    apply_profile(args.params, args.profile, args.profiles_dir)
    print(f"{args.params}: applied profile '{args.profile}'")
    return 0
