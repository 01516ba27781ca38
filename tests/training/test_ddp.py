"""Two-process DDP on CPU (gloo), as the train stage runs it: identical weights on every rank,
validation reduced over ranks, CSFI draws of each rank its own, and an exact 2-process resume.

The stage runs as a script in a subprocess (``pipeline/train.py``), because Lightning starts the
other rank by running the same command line again; the ranks' digests come back through the
stage's metrics json (``ddp``, written by ``cafe_ad.training.ddp.RankConsistency``).
"""

from __future__ import annotations

import csv
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import torch

from tests.support.training import stage_setup

ROOT = Path(__file__).resolve().parents[2]
N_VAL = 6  # 3 validation samples per rank


def _train(tmp: Path, params: Path, *extra: str) -> dict:
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]),
        "OMP_NUM_THREADS": "1",
    }
    cmd = [
        sys.executable,
        str(ROOT / "pipeline" / "train.py"),
        "--variant",
        "cafe",
        "--params",
        str(params),
        "--split-root",
        str(tmp),
        *extra,
    ]
    proc = subprocess.run(cmd, cwd=tmp, env=env, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return json.loads((tmp / "reports" / "train" / "cafe.json").read_text())


def _losses(tmp: Path) -> dict[int, float]:
    with open(tmp / "reports" / "train" / "cafe" / "plots" / "metrics" / "train" / "loss.tsv") as fh:
        return {int(r["step"]): float(r["loss"]) for r in csv.DictReader(fh, delimiter="\t")}


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """A: 3 epochs on 2 processes (warm-up 1: epochs 1-2 draw CSFI partners and lambdas).
    B: from A's epoch-0 checkpoint, on 2 processes, in a fresh folder."""
    setup = dict(
        n_train=16,
        n_val=N_VAL,
        accelerator="cpu",
        devices=2,
        limit_val_batches=None,
        optim={"epochs": 3, "warmup_epochs": 1},
    )
    a, b = tmp_path_factory.mktemp("ddp_a"), tmp_path_factory.mktemp("ddp_b")
    ra = _train(a, stage_setup(a, **setup))
    pb = stage_setup(b, **setup)
    start = b / "epoch0.ckpt"
    shutil.copy(a / "data" / "train" / "cafe" / "epoch-000.ckpt", start)
    rb = _train(b, pb, "--resume", str(start))
    return (a, ra), (b, rb)


def test_every_rank_ends_with_the_same_weights_and_its_own_csfi_stream(runs):
    for _, result in runs:
        ddp = result["ddp"]
        assert ddp["world_size"] == 2
        assert ddp["params_identical"] is True
        # BatchNorm running statistics are the only rank-local state (DDP reduces gradients only)
        assert ddp["rank_local_buffers"] and all(".running_" in n for n in ddp["rank_local_buffers"])
        assert ddp["csfi_generators_distinct"] is True


def test_validation_is_reduced_over_the_ranks(runs):
    (_, ra), _ = runs
    assert ra["val"]["samples"] == N_VAL  # each rank saw half; the reported count is the whole split
    assert sum(t["samples"] for t in ra["val_per_type"].values()) == N_VAL


def test_a_resumed_two_process_run_continues_exactly(runs):
    (a, ra), (b, rb) = runs
    la, lb = _losses(a), _losses(b)
    resumed = sorted(lb)
    assert resumed and set(resumed) <= set(la)
    assert [lb[s] for s in resumed] == [la[s] for s in resumed]
    # every rank's final weights and CSFI generator, and rank 0's (the exported) buffers, are the
    # uninterrupted run's. Rank 1's BatchNorm running statistics are not: they are rank-local and
    # not checkpointed (they never reach the weights, and the exported model is rank 0's)
    for key in ("params", "csfi_generator"):
        assert [r[key] for r in rb["ddp"]["ranks"]] == [r[key] for r in ra["ddp"]["ranks"]], key
    assert rb["ddp"]["ranks"][0]["buffers"] == ra["ddp"]["ranks"][0]["buffers"]
    ca = torch.load(a / "data" / "train" / "cafe" / "last.ckpt", weights_only=False)
    cb = torch.load(b / "data" / "train" / "cafe" / "last.ckpt", weights_only=False)
    assert all(torch.equal(ca["state_dict"][k], cb["state_dict"][k]) for k in ca["state_dict"])
    assert len(ca["cafe_ad"]["ranks"]) == 2
