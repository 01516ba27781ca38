"""``cafe-ad sql "SELECT ..."``: query the stage outputs with DuckDB (views from ``cafe_ad.db``).

Prints an aligned plain-text table, or writes the result with ``--csv`` / ``--parquet``.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Any, Sequence

import duckdb

from cafe_ad.db import connect
from cafe_ad.io import atomic_path

FLOAT_DIGITS = 4  # significant decimals printed for floats
MAX_PRINT_ROWS = 200  # longer results are cut (write --csv for all of them)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("query", help="SQL over the views scenarios, logs, split, types, dominant, ...")
    p.add_argument("--root", type=Path, default=Path("."), help="repository root holding the outputs")
    out = p.add_mutually_exclusive_group()
    out.add_argument("--csv", type=Path, help="write the result as CSV instead of printing it")
    out.add_argument("--parquet", type=Path, help="write the result as Parquet instead of printing it")
    p.add_argument("--attach-logs", action="store_true", help="attach the raw log databases (SQLite)")


def _cell(v: Any) -> str:
    if v is None:
        return "NULL"
    if isinstance(v, float):
        return "NaN" if math.isnan(v) else f"{v:.{FLOAT_DIGITS}f}"
    return str(v)


def format_table(columns: Sequence[str], rows: Sequence[Sequence[Any]]) -> str:
    """Plain aligned text: header, dashes, rows; numbers right-aligned."""
    cells = [[_cell(v) for v in r] for r in rows]
    numeric = [
        all(isinstance(r[i], (int, float)) and not isinstance(r[i], bool) for r in rows if r[i] is not None)
        and bool(rows)
        for i in range(len(columns))
    ]
    width = [max([len(c)] + [len(r[i]) for r in cells]) for i, c in enumerate(columns)]

    def line(values: Sequence[str]) -> str:
        return "  ".join(v.rjust(w) if num else v.ljust(w) for v, w, num in zip(values, width, numeric)).rstrip()

    out = [line(list(columns)), "  ".join("-" * w for w in width)]
    out += [line(r) for r in cells]
    return "\n".join(out)


def run(args: argparse.Namespace) -> int:
    con = connect(args.root, attach_logs=args.attach_logs)
    try:
        rel = con.sql(args.query)
    except duckdb.Error as err:
        print(f"cafe-ad sql: {err}", file=sys.stderr)
        return 1
    if rel is None:
        return 0
    for target, fmt in ((args.csv, "csv"), (args.parquet, "parquet")):
        if target is not None:
            with atomic_path(target) as tmp:
                if fmt == "csv":
                    rel.write_csv(str(tmp))
                else:
                    rel.write_parquet(str(tmp))
            print(f"sql: wrote {target}")
            return 0
    rows = rel.fetchmany(MAX_PRINT_ROWS + 1)
    print(format_table(rel.columns, rows[:MAX_PRINT_ROWS]))
    if len(rows) > MAX_PRINT_ROWS:
        print(f"... (more than {MAX_PRINT_ROWS} rows; use --csv to get them all)")
    return 0
