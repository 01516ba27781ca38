"""Resume from an epoch checkpoint continues exactly like the uninterrupted run.

Run A trains 3 epochs (warm-up 1, so epochs 1-2 use CSFI and its generator / pi_o counter).
Run B starts from A's epoch-0 checkpoint in a fresh folder. The next steps' losses and the
final parameters, both optimisers' states and the pi_o counter must be identical.
"""

from __future__ import annotations

import csv
import json
import shutil

import torch

from cafe_ad.cli import main
from tests.support.training import stage_setup


def _losses(reports, variant: str) -> dict[int, float]:
    with open(reports / variant / "plots" / "metrics" / "train" / "loss.tsv") as fh:
        return {int(r["step"]): float(r["loss"]) for r in csv.DictReader(fh, delimiter="\t")}


def test_resume_gives_the_same_next_steps(tmp_path):
    a = stage_setup(tmp_path / "a", optim={"epochs": 3, "warmup_epochs": 1})
    assert main(["train", "--variant", "cafe", "--params", str(a), "--split-root", str(tmp_path / "a")]) == 0
    b = stage_setup(tmp_path / "b", optim={"epochs": 3, "warmup_epochs": 1})
    start = tmp_path / "epoch0.ckpt"
    shutil.copy(tmp_path / "a" / "data" / "train" / "cafe" / "epoch-000.ckpt", start)
    assert (
        main(
            [
                "train",
                "--variant",
                "cafe",
                "--params",
                str(b),
                "--split-root",
                str(tmp_path / "b"),
                "--resume",
                str(start),
            ]
        )
        == 0
    )

    la, lb = (
        _losses(tmp_path / "a" / "reports" / "train", "cafe"),
        _losses(tmp_path / "b" / "reports" / "train", "cafe"),
    )
    resumed = sorted(lb)
    assert len(resumed) == 4 and set(resumed) <= set(la)  # the 2 x 2 steps after epoch 0
    assert [lb[s] for s in resumed] == [la[s] for s in resumed]

    ca = torch.load(tmp_path / "a" / "data" / "train" / "cafe" / "last.ckpt", weights_only=False)
    cb = torch.load(tmp_path / "b" / "data" / "train" / "cafe" / "last.ckpt", weights_only=False)
    assert ca["state_dict"].keys() == cb["state_dict"].keys()
    for k in ca["state_dict"]:
        assert torch.equal(ca["state_dict"][k], cb["state_dict"][k]), k
    for oa, ob in zip(ca["optimizer_states"], cb["optimizer_states"]):
        for pa, pb in zip(oa["state"].values(), ob["state"].values()):
            assert all(torch.equal(pa[k], pb[k]) for k in pa)
    assert ca["lr_schedulers"] == cb["lr_schedulers"]
    assert ca["cafe_ad"]["relevance_step"] == cb["cafe_ad"]["relevance_step"] == 4
    assert torch.equal(ca["cafe_ad"]["csfi_generator"], cb["cafe_ad"]["csfi_generator"])


def test_a_rerun_after_the_last_epoch_reports_the_same_validation_and_bytes(tmp_path):
    # dvc repro after a crash between fit and the report (or a forced rerun): fit resumes past
    # its last epoch and validates nothing; the report must still hold the validation
    params = stage_setup(tmp_path)
    args = ["train", "--variant", "pluto", "--params", str(params), "--split-root", str(tmp_path)]
    report, model = tmp_path / "reports" / "train" / "pluto.json", tmp_path / "data" / "train" / "pluto" / "model.pt"
    assert main(args) == 0
    first, first_bytes = json.loads(report.read_text()), model.read_bytes()
    assert main(args) == 0
    again = json.loads(report.read_text())
    assert again["resumed_from"] and first["resumed_from"] is None
    assert first["val"]["samples"] > 0
    assert again["val"] == first["val"] and again["val_modes"] == first["val_modes"]
    assert model.read_bytes() == first_bytes  # the same weights give the same file
