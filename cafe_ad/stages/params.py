"""``cafe-ad params --profile NAME``: merge profiles/NAME.yaml into params.yaml, comments kept."""

from __future__ import annotations

import argparse
from pathlib import Path

from cafe_ad.config import DEFAULT_PARAMS, PROFILES_DIR, apply_profile


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--profile", required=True, help="profile name: a file in profiles/ (tiny, paper)")
    p.add_argument("--params", type=Path, default=DEFAULT_PARAMS, help="params file to rewrite")
    p.add_argument("--profiles-dir", type=Path, default=PROFILES_DIR)


def run(args: argparse.Namespace) -> int:
    apply_profile(args.params, args.profile, args.profiles_dir)
    print(f"{args.params}: applied profile '{args.profile}'")
    return 0
