"""``cafe-ad <command>``: one command per pipeline stage, plus ``sql`` and ``params``.

Each command lives in its own module with ``add_arguments(parser)`` and ``run(args) -> int``;
this table is the only place that lists them, so adding a stage is one line here.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import sys
from typing import Optional, Sequence

# command -> (module, one-line help)
COMMANDS: dict[str, tuple[str, str]] = {
    "params": ("cafe_ad.stages.params", "apply a parameter profile to params.yaml"),
    "synth": ("cafe_ad.stages.synth", "write the synthetic nuPlan-format world"),
    "extract": ("cafe_ad.stages.extract", "scenario metadata and long-tail statistics"),
    "split": ("cafe_ad.stages.split", "train/val/test split, type ids and dominant-type mask"),
    "curate": ("cafe_ad.stages.curate", "one curated training split (uniform, type_cap, balanced, dedup, hard)"),
    "sql": ("cafe_ad.stages.sql", "query every stage output with DuckDB"),
    "cache": ("cafe_ad.stages.cache", "build the feature cache (Parquet shards)"),
    "mine": ("cafe_ad.stages.mine", "Test14-hard / Test14-random splits (PDM-Closed mining)"),
    "evaluate": ("cafe_ad.stages.evaluate", "closed-loop simulation with nuPlan's scoring"),
    "train": ("cafe_ad.stages.train", "train one planner variant (pluto, apt, csfi, cafe)"),
    "analyze": ("cafe_ad.stages.analyze", "relevance, pruning, stationary-progress and long-tail analyses"),
    "report": ("cafe_ad.stages.report", "write reports/README.md: the paper-style tables and figures"),
    "browse": ("cafe_ad.stages.browse", "write reports/browser/: a static site replaying the simulated scenarios"),
}


def build_parser(command: Optional[str] = None) -> argparse.ArgumentParser:
    """The full parser; only ``command``'s module is imported (the training stack alone takes
    seconds to import, and ``cafe-ad sql`` or ``extract`` must not pay for it)."""
    parser = argparse.ArgumentParser(prog="cafe-ad", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    for name, (module, help_text) in COMMANDS.items():
        p = sub.add_parser(name, help=help_text, description=help_text)
        p.set_defaults(_module=module)
        if name == command:
            importlib.import_module(module).add_arguments(p)
    return parser


def configure_logging() -> None:
    """Library code logs (``logging.getLogger(__name__)``); the command line shows INFO and above
    on stderr. A no-op when logging is already configured (pytest, a host program)."""
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(message)s")


def main(argv: Optional[Sequence[str]] = None) -> int:
    configure_logging()
    argv = list(sys.argv[1:] if argv is None else argv)
    command = argv[0] if argv and argv[0] in COMMANDS else None
    args = build_parser(command).parse_args(argv)
    return int(importlib.import_module(args._module).run(args) or 0)


if __name__ == "__main__":
    sys.exit(main())
