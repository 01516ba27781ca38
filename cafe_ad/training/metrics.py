"""Open-loop validation metrics: displacement errors of the plan and the classifier's accuracy.

- ADE@h / FDE@h of the *selected* candidate (argmax of the R x M logits, as ``plan()``): mean
  ego displacement over the valid future steps up to horizon h, and the displacement at the
  step of h (only samples whose step h is valid count).
- minADE: over every candidate of a present reference line, the smallest 8 s ADE.
- classifier accuracy overall and per scenario type (CSFI variants).
- the mode choice against its training target (r*, m*) (``losses.assign_modes``), over samples
  with a reference line: ``mode_accuracy`` (argmax = target), ``mode_ce`` (cross-entropy of the
  target candidate, the validation ``cls`` term), ``target_mode_entropy`` (the entropy of the
  target longitudinal modes m* of these samples: a classifier that ignores the scene and predicts
  their frequencies scores about this ``mode_ce``), and (``mode_shares``, lists kept out of the
  flat metrics) the shares of target and chosen modes. A ``mode_ce`` near the entropy and chosen
  shares piled on one mode say the planner learned the mode prior, not the scene.
- ``samples``: how many validation samples the metrics cover (the whole split unless
  ``train.limit_val_batches`` caps it), and per scenario type the sample count and the ADE / FDE
  at the longest horizon (``ade_8s/<type>``, ``fde_8s/<type>``, ``samples/<type>``).

Metric sums and counts accumulate in ``OpenLoopAccumulator`` (tensors, so a DDP all-reduce of
the sums is exact) and turn into a flat ``{name: float}`` with ``compute_from()``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import IntEnum

import torch
import torch.nn.functional as F

from cafe_ad.model.planner_model import PlannerOutput, TrajectoryChannel

XY = slice(TrajectoryChannel.X, TrajectoryChannel.Y + 1)
SAMPLES = "samples"  # the sample-count metric (a total, not a mean)


class PerType(IntEnum):
    """Rows of ``OpenLoopAccumulator.type_sums`` (per-type sums at the longest horizon)."""

    SAMPLES = 0
    ADE_SUM = 1
    ADE_COUNT = 2
    FDE_SUM = 3
    FDE_COUNT = 4
    SIZE = 5


def horizon_steps(horizons_s: tuple[float, ...], dt_s: float, future_steps: int) -> list[int]:
    """Number of future steps within each horizon (1 s at 10 Hz -> 10), capped at the future."""
    return [min(future_steps, int(round(h / dt_s))) for h in horizons_s]


def displacement(pred_xy: torch.Tensor, target_xy: torch.Tensor) -> torch.Tensor:
    """(..., T) Euclidean distance of (..., T, 2) predictions to (..., T, 2) targets."""
    return torch.linalg.vector_norm(pred_xy - target_xy, dim=-1)


def ade_fde(
    err: torch.Tensor, valid: torch.Tensor, steps: int
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
    """Per-sample sums for ADE / FDE over the first ``steps`` steps of (B, T) errors.

    Returns (ade_sum (B,), ade_count (B,), fde (B,), fde_valid (B,)): ADE = sum / count over the
    valid steps; FDE is the error at step ``steps`` (index steps - 1) where that step is valid.
    """
    v = valid[:, :steps].to(err.dtype)
    last = steps - 1
    return (err[:, :steps] * v).sum(1), v.sum(1), err[:, last] * valid[:, last], valid[:, last]


def selected_trajectory(out: PlannerOutput) -> torch.Tensor:
    """(B, T, 6) the argmax candidate over R x M."""
    b, r, m = out.logits.shape
    best = out.logits.reshape(b, -1).argmax(dim=1)
    return out.trajectory.reshape(b, r * m, *out.trajectory.shape[3:])[torch.arange(b), best]


def min_ade(
    trajectory: torch.Tensor, line_present: torch.Tensor, target_xy: torch.Tensor, valid: torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor]:
    """(B,) smallest ADE over the candidates of present lines, and (B,) "has one".

    Args: trajectory (B, R, M, T, >=2); line_present (B, R) bool; target_xy (B, T, 2); valid (B, T).
    """
    err = displacement(trajectory[..., XY], target_xy[:, None, None])  # (B, R, M, T)
    v = valid[:, None, None].to(err.dtype)
    ade = (err * v).sum(-1) / v.sum(-1).clamp(min=1)
    ade = ade.masked_fill(~line_present[:, :, None], float("inf"))
    best = ade.flatten(1).min(dim=1).values
    ok = line_present.any(dim=1) & valid.any(dim=1)
    return torch.where(ok, best, torch.zeros_like(best)), ok


@dataclass(frozen=True)
class ModeTarget:
    """The classification target of a batch (``losses.assign_modes``).

    Attributes:
        line: (B,) int64 r*. mode: (B,) int64 m*. has_line: (B,) bool, the sample has a line.
    """

    line: torch.Tensor
    mode: torch.Tensor
    has_line: torch.Tensor


@dataclass
class OpenLoopAccumulator:
    """Running sums of the open-loop metrics.

    Attributes:
        horizons_s: the ADE / FDE horizons; steps: their step counts.
        n_types: scenario types (the labels' range; 0 = no per-type metrics).
        sums: name -> 0-dim tensor sum; counts: name -> 0-dim tensor count.
        type_correct / type_total: (n_types,) per-type classifier counts (classifier variants).
        type_sums: (PerType.SIZE, n_types) float64 per-type sums of the longest horizon (rows
            ``PerType``): samples, ADE sum, ADE step count, FDE sum, FDE count.
        mode_counts: (2, M) float64 counts of the target (row 0) and chosen (row 1) modes.
    """

    horizons_s: tuple[float, ...]
    steps: list[int]
    n_types: int
    sums: dict[str, torch.Tensor] = field(default_factory=dict)
    counts: dict[str, torch.Tensor] = field(default_factory=dict)
    type_correct: torch.Tensor | None = None
    type_total: torch.Tensor | None = None
    type_sums: torch.Tensor | None = None
    mode_counts: torch.Tensor | None = None

    def _add(self, name: str, total: torch.Tensor, count: torch.Tensor) -> None:
        total, count = total.detach().double().sum(), count.detach().double().sum()
        self.sums[name] = self.sums.get(name, 0.0) + total
        self.counts[name] = self.counts.get(name, 0.0) + count

    def update(
        self,
        out: PlannerOutput,
        target_xy: torch.Tensor,
        valid: torch.Tensor,
        line_present: torch.Tensor,
        labels: torch.Tensor | None,
        target: ModeTarget | None = None,
    ) -> None:
        """Add one batch: ``target_xy`` (B, T, 2) and ``valid`` (B, T) of the ego's future, and
        the mode-choice metrics where ``target`` (the loss's r*, m*) is given."""
        err = displacement(selected_trajectory(out)[..., XY], target_xy)
        self._add(SAMPLES, torch.ones(err.shape[0]), torch.ones(()))
        for h, s in zip(self.horizons_s, self.steps):
            a_sum, a_cnt, fde, f_ok = ade_fde(err, valid, s)
            self._add(f"ade_{h:g}s", a_sum, a_cnt)
            self._add(f"fde_{h:g}s", fde, f_ok)
        if labels is not None and self.n_types:
            a_sum, a_cnt, fde, f_ok = ade_fde(err, valid, max(self.steps))  # the longest horizon
            rows = torch.stack([torch.ones_like(a_sum), a_sum, a_cnt, fde, f_ok.to(fde.dtype)]).double()
            if self.type_sums is None:
                self.type_sums = torch.zeros(PerType.SIZE, self.n_types, dtype=torch.float64, device=labels.device)
            self.type_sums.index_add_(1, labels, rows.detach())
        best, ok = min_ade(out.trajectory, line_present, target_xy, valid)
        self._add("min_ade", best, ok)
        if target is not None:
            self._add_modes(out.logits, target)
        if out.scenario_logits is not None and labels is not None and self.n_types:
            correct = out.scenario_logits.argmax(dim=1) == labels
            self._add("classifier_accuracy", correct, torch.ones_like(correct))
            dev = labels.device
            if self.type_correct is None:
                self.type_correct = torch.zeros(self.n_types, dtype=torch.float64, device=dev)
                self.type_total = torch.zeros(self.n_types, dtype=torch.float64, device=dev)
            self.type_correct.index_add_(0, labels, correct.double())
            self.type_total.index_add_(0, labels, torch.ones_like(labels, dtype=torch.float64))

    def _add_modes(self, logits: torch.Tensor, target: ModeTarget) -> None:
        b, r, m = logits.shape
        flat = logits.reshape(b, r * m)
        index = target.line * m + target.mode
        has = target.has_line
        ce = F.cross_entropy(flat, index, reduction="none")
        chosen = flat.argmax(dim=1)
        self._add("mode_accuracy", (chosen == index) & has, has)
        self._add("mode_ce", ce * has, has)
        if self.mode_counts is None:
            self.mode_counts = torch.zeros(2, m, dtype=torch.float64, device=logits.device)
        w = has.double()
        self.mode_counts[0].index_add_(0, target.mode, w)
        self.mode_counts[1].index_add_(0, chosen % m, w)

    def state(self) -> dict[str, torch.Tensor]:
        """Every sum and count as one flat dict of tensors (for an all-reduce)."""
        out = {f"sum/{k}": torch.as_tensor(v) for k, v in self.sums.items()}
        out.update({f"count/{k}": torch.as_tensor(v) for k, v in self.counts.items()})
        if self.type_correct is not None:
            out["type_correct"], out["type_total"] = self.type_correct, self.type_total
        if self.type_sums is not None:
            out["type_sums"] = self.type_sums
        if self.mode_counts is not None:
            out["mode_counts"] = self.mode_counts
        return out

    @staticmethod
    def compute_from(
        state: dict[str, torch.Tensor], type_names: list[str] | None = None, horizon_s: float | None = None
    ) -> dict[str, float]:
        """``{metric: value}``; per type (seen types only): ``classifier_accuracy/<type>``, and with
        ``horizon_s`` (the longest horizon) ``samples/<type>``, ``ade_<h>s/<type>``, ``fde_<h>s/<type>``.
        ``samples`` is the sample count itself, not a mean."""
        out = {}
        for key, total in state.items():
            if key.startswith("sum/"):
                name = key[4:]
                count = float(state[f"count/{name}"])
                if name == SAMPLES:
                    out[name] = float(total)
                elif count > 0:
                    out[name] = float(total) / count
        if "type_sums" in state and horizon_s is not None:
            t = state["type_sums"].double().cpu()
            names = type_names or [str(i) for i in range(t.shape[1])]
            for i in torch.nonzero(t[PerType.SAMPLES] > 0).flatten().tolist():
                out[f"{SAMPLES}/{names[i]}"] = float(t[PerType.SAMPLES, i])
                if t[PerType.ADE_COUNT, i] > 0:
                    out[f"ade_{horizon_s:g}s/{names[i]}"] = float(t[PerType.ADE_SUM, i] / t[PerType.ADE_COUNT, i])
                if t[PerType.FDE_COUNT, i] > 0:
                    out[f"fde_{horizon_s:g}s/{names[i]}"] = float(t[PerType.FDE_SUM, i] / t[PerType.FDE_COUNT, i])
        shares = mode_shares(state)
        if shares["target"]:
            p = torch.tensor(shares["target"], dtype=torch.float64)
            p = p[p > 0]
            out["target_mode_entropy"] = float(-(p * p.log()).sum())
        if "type_total" in state:
            names = type_names or [str(i) for i in range(len(state["type_total"]))]
            for i, (c, n) in enumerate(zip(state["type_correct"].tolist(), state["type_total"].tolist())):
                if n > 0:
                    out[f"classifier_accuracy/{names[i]}"] = c / n
        return out


def mode_shares(state: dict[str, torch.Tensor]) -> dict[str, list[float]]:
    """``{"target": [share of m* = m], "chosen": [share of the chosen m]}`` of an accumulator
    ``state`` (empty lists without mode metrics)."""
    counts = state.get("mode_counts")
    if counts is None or float(counts[0].sum()) == 0:
        return {"target": [], "chosen": []}
    shares = (counts.double().cpu() / counts[0].sum().double().cpu()).tolist()
    return {"target": shares[0], "chosen": shares[1]}
