"""Compare ``reports/`` of a commit with a run's folder: which files are byte-identical, which
differ, and for JSON / Markdown which keys or lines differ (a refactor must leave the reports as
they were). Usage, from the repository: ``python benchmarks/compare_reports.py <commit> <run root>``."""

import json
import subprocess
import sys
from pathlib import Path

old_rev, new_root = sys.argv[1], Path(sys.argv[2])
repo = "."
old_files = subprocess.run(
    ["git", "-C", repo, "ls-tree", "-r", "--name-only", old_rev, "reports"], capture_output=True, text=True
).stdout.split()
new_files = sorted(str(p.relative_to(new_root)) for p in (new_root / "reports").rglob("*") if p.is_file())
same, diff, only_old, only_new = (
    [],
    [],
    sorted(set(old_files) - set(new_files)),
    sorted(set(new_files) - set(old_files)),
)


def old_bytes(f):
    return subprocess.run(["git", "-C", repo, "show", f"{old_rev}:{f}"], capture_output=True).stdout


def flat(d, p=""):
    out = {}
    if isinstance(d, dict):
        for k, v in d.items():
            out.update(flat(v, f"{p}{k}."))
    elif isinstance(d, list) and len(d) < 50 and all(not isinstance(x, (dict, list)) for x in d):
        out[p.rstrip(".")] = d
    elif isinstance(d, list):
        for i, v in enumerate(d):
            out.update(flat(v, f"{p}{i}."))
    else:
        out[p.rstrip(".")] = d
    return out


for f in sorted(set(old_files) & set(new_files)):
    a, b = old_bytes(f), (new_root / f).read_bytes()
    if a == b:
        same.append(f)
        continue
    diff.append(f)
print(f"identical: {len(same)}; differ: {len(diff)}; only old: {len(only_old)}; only new: {len(only_new)}")
print("only old:", only_old)
print("only new:", only_new)
for f in diff:
    print(f"\n== {f}")
    a, b = old_bytes(f), (new_root / f).read_bytes()
    if f.endswith(".json"):
        fa, fb = flat(json.loads(a)), flat(json.loads(b))
        keys = sorted(set(fa) | set(fb))
        d = [
            (k, fa.get(k, "<absent>"), fb.get(k, "<absent>"))
            for k in keys
            if fa.get(k, "<absent>") != fb.get(k, "<absent>")
        ]
        for k, x, y in d[:25]:
            print(f"  {k}: {x!r} -> {y!r}")
        if len(d) > 25:
            print(f"  ... {len(d)} keys differ")
    elif f.endswith((".md", ".csv", ".txt")):
        la, lb = a.decode().splitlines(), b.decode().splitlines()
        import difflib

        dl = [l for l in difflib.unified_diff(la, lb, lineterm="", n=0) if not l.startswith(("---", "+++"))]
        for l in dl[:40]:
            print("  " + l[:220])
        if len(dl) > 40:
            print(f"  ... {len(dl)} diff lines")
    else:
        print(f"  binary: {len(a)} -> {len(b)} bytes")
