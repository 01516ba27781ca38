"""The analyze stage's work: every analysis whose inputs exist, the rest recorded as missing.

Inputs are optional by design (a build may train only some variants or evaluate only some
planners): each analysis checks its inputs, writes what it can, and adds a ``missing`` entry
(analysis, input, reason) to the summary for what it cannot. Nothing is filled in.
"""

from __future__ import annotations

import json
import logging
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Optional

import numpy as np
import pandas as pd

from cafe_ad.analysis import long_tail, per_type, plots, pruning, relevance, stationary
from cafe_ad.analysis.config import AnalyzeConfig
from cafe_ad.analysis.models import find_checkpoints, load_model
from cafe_ad.analysis.outputs import ANALYSIS_DIR, FIGURES_DIR, FINAL_EPOCH, figure_path, write_summary, write_table
from cafe_ad.analysis.render import KeptIndices, render_bev
from cafe_ad.analysis.samples import batches, draw_sample, load_samples, read_index
from cafe_ad.features.config import FeatureConfig
from cafe_ad.outputs import SCENARIO_TYPE
from cafe_ad.sim.mining import CHALLENGE_TYPES

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class AnalyzeInputs:
    """Where the upstream outputs are (all relative to the out root unless absolute).

    Attributes:
        train_dir: ``<train_dir>/<variant>/`` checkpoints. eval_dir: evaluate-stage Parquet.
        cache_dir: the feature cache. scenarios: extract-stage metadata. dominant: the split
        stage's dominant-type document. static_types: ``extract.static_types``.
        current_index: H, the current frame of a feature track. failed_as_zero: evaluate's rule.
        cache_features: the features the cached samples were built with; an exported model
            trained on others is refused (None: not checked).
    """

    train_dir: Path
    eval_dir: Path
    cache_dir: Path
    scenarios: Path
    dominant: Path
    static_types: tuple[str, ...]
    current_index: int
    failed_as_zero: bool
    cache_features: Optional[FeatureConfig] = None


@dataclass
class Summary:
    """What the run produced: the summary json, built up by the analyses."""

    missing: list[dict[str, str]] = field(default_factory=list)
    written: list[str] = field(default_factory=list)
    results: dict[str, Any] = field(default_factory=dict)

    def miss(self, analysis: str, what: str, reason: str) -> None:
        log.info("analyze: %s: skipped %s: %s", analysis, what, reason)
        self.missing.append({"analysis": analysis, "input": str(what), "reason": reason})

    def document(self) -> dict[str, Any]:
        return _finite({"missing": self.missing, "written": sorted(self.written), **self.results})


def _finite(obj: Any) -> Any:
    """NaN / inf -> None, so the summary is strict JSON (DVC metrics)."""
    if isinstance(obj, dict):
        return {str(k): _finite(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_finite(v) for v in obj]
    if isinstance(obj, (float, np.floating)):
        return float(obj) if math.isfinite(obj) else None
    if isinstance(obj, np.integer):
        return int(obj)
    return obj


class Analyzer:
    """Runs the analyses of one stage invocation (holds the shared sample and models)."""

    def __init__(self, cfg: AnalyzeConfig, inputs: AnalyzeInputs, out_root: Path):
        self.cfg, self.inputs, self.root = cfg, inputs, Path(out_root)
        self.summary = Summary()
        self._samples: Optional[list] = None
        self._types: Optional[pd.DataFrame] = None

    def _p(self, path: Path) -> Path:
        return path if Path(path).is_absolute() else self.root / path

    def _write(self, name: str, frame: pd.DataFrame) -> None:
        self.summary.written.append(str(write_table(self.root, name, frame).relative_to(self.root)))

    def _figure(self, name: str) -> Path:
        path = self.root / figure_path(name)
        self.summary.written.append(str(figure_path(name)))
        return path

    # -- shared inputs ------------------------------------------------------------------------
    def dominant_doc(self, analysis: str) -> Optional[dict]:
        path = self._p(self.inputs.dominant)
        if not path.exists():
            self.summary.miss(analysis, path, "the split stage's dominant-type document is missing")
            return None
        return json.loads(path.read_text())

    def sample(self, analysis: str) -> Optional[list]:
        """The fixed evaluation sample (loaded once)."""
        if self._samples is not None:
            return self._samples
        cache = self._p(self.inputs.cache_dir)
        index = read_index(cache) if cache.exists() else pd.DataFrame()
        if index.empty:
            self.summary.miss(analysis, cache, "no feature cache samples")
            return None
        rows = draw_sample(index, self.cfg.sample)
        if rows.empty:
            self.summary.miss(analysis, cache, f"no cache samples in splits {list(self.cfg.sample.splits)}")
            return None
        self._samples = load_samples(cache, rows)
        self.summary.results["sample"] = {
            "num_samples": len(rows),
            "num_types": int(rows[SCENARIO_TYPE].nunique()),
            "splits": list(self.cfg.sample.splits),
            "per_type": self.cfg.sample.per_type,
            "seed": self.cfg.sample.seed,
        }
        return self._samples

    def eval_table(self, analysis: str, planner: str, observation: str, split: str) -> Optional[pd.DataFrame]:
        path = self._p(self.inputs.eval_dir) / f"{planner}_{observation}_{split}.parquet"
        if not path.exists():
            self.summary.miss(analysis, path, "the evaluate stage did not produce this run")
            return None
        return pd.read_parquet(path)

    def checkpoints(self, analysis: str, variant: str):
        ck = find_checkpoints(self._p(self.inputs.train_dir), variant)
        if ck.final is None:
            self.summary.miss(analysis, self._p(self.inputs.train_dir) / variant, "no checkpoint of this variant")
            return None
        return ck

    def model(self, analysis: str, path: Path):
        """The model of a checkpoint, or None (recorded as missing) when it cannot be analysed."""
        try:
            return load_model(path, self.cfg.device, self.inputs.cache_features)
        except ValueError as err:
            self.summary.miss(analysis, path, str(err))
            return None

    # -- relevance ----------------------------------------------------------------------------
    def run_relevance(self) -> None:
        rc = self.cfg.relevance
        samples, dom = self.sample("relevance"), self.dominant_doc("relevance")
        if samples is None or dom is None:
            return
        names = sorted({(s.meta.type_id, s.meta.scenario_type) for s in samples})
        ids, types = [i for i, _ in names], [t for _, t in names]
        dominant = [t in set(dom["dominant_types"]) for t in types]
        channels, jaccards, stabilities, result = [], [], [], {}
        for variant in rc.variants:
            ck = self.checkpoints("relevance", variant)
            if ck is None:
                continue
            per_epoch = []
            final_path = ck.final
            for epoch, path in [
                *ck.epochs,
                *([] if ck.final in {p for _, p in ck.epochs} else [(FINAL_EPOCH, ck.final)]),
            ]:
                model = self.model("relevance", path)
                if model is None:
                    break
                if getattr(model, "classifier", None) is None:
                    self.summary.miss("relevance", path, f"variant {variant!r} has no scenario classifier")
                    break
                contrib = relevance.collect_contributions(
                    model, batches(samples, self.cfg.sample.batch_size), self.cfg.device
                )
                t = relevance.channel_table(contrib, types, ids, dominant, rc.quantiles)
                t.insert(0, "variant", variant)
                t.insert(1, "checkpoint", path.name)
                t.insert(2, "epoch", epoch)
                t.insert(3, "is_final", path == final_path)
                channels.append(t)
                if epoch != FINAL_EPOCH:
                    per_epoch.append((epoch, t))
            final = [t for t in channels if t["variant"].iat[0] == variant and t["is_final"].iat[0]]
            if not final:
                continue
            j = relevance.jaccard_table(final[0], rc.quantiles)
            jaccards.append(j.assign(variant=variant))
            stab = relevance.stability_table(per_epoch, rc.quantiles)
            stabilities.append(stab.assign(variant=variant))
            result[variant] = {
                "checkpoint": final_path.name,
                "epochs": [e for e, _ in per_epoch],
                "overlap": relevance.overlap_summary(final[0], rc.quantiles),
                "mean_stability_vs_last": (
                    stab[stab["reference"] == "last"]
                    .groupby("quantile")["jaccard"]
                    .mean()
                    .rename(lambda q: f"{q:g}")
                    .to_dict()
                ),
            }
            q = rc.heatmap_quantile
            plots.contribution_heatmap(
                final[0],
                q,
                self._figure(f"relevance_contribution_{variant}"),
                f"{variant}: channel contribution per scenario type (* dominant)",
            )
            plots.jaccard_heatmap(
                j,
                q,
                self._figure(f"relevance_jaccard_{variant}"),
                f"{variant}: Jaccard of relevant channels at pi_o = {q:g}",
            )
        if channels:
            self._write("relevance_channels", pd.concat(channels, ignore_index=True))
            self._write("relevance_jaccard", pd.concat(jaccards, ignore_index=True))
            self._write("relevance_stability", pd.concat(stabilities, ignore_index=True))
        self.summary.results["relevance"] = result

    # -- pruning ------------------------------------------------------------------------------
    def run_pruning(self) -> None:
        samples = self.sample("pruning")
        if samples is None:
            return
        groups, agents, maps, result = [], [], [], {}
        example_done = False
        for variant in self.cfg.pruning.variants:
            ck = self.checkpoints("pruning", variant)
            if ck is None:
                continue
            model = self.model("pruning", ck.final)
            if model is None:
                continue
            if not model.variant.apt:
                self.summary.miss("pruning", ck.final, f"variant {variant!r} has no APT-Encoder")
                continue
            traces = []
            for i, batch in enumerate(batches(samples, self.cfg.sample.batch_size)):
                batch = batch.to(self.cfg.device)
                tr = pruning.trace_batch(model, batch)
                traces.append(tr)
                groups.append(pruning.group_rows(tr, batch).assign(variant=variant, batch=i))
                agents.append(pruning.agent_rows(tr, batch, self.inputs.current_index).assign(variant=variant, batch=i))
                maps.append(pruning.map_rows(tr, batch).assign(variant=variant, batch=i))
            fr = pruning.kept_fractions(pd.concat([g for g in groups if g["variant"].iat[0] == variant]))
            overall = fr[fr[SCENARIO_TYPE] == "all"]
            result[variant] = {
                "checkpoint": ck.final.name,
                "kept_fraction_valid": {
                    f"layer{int(r.layer)}_{r.group}": float(r.kept_fraction_valid) for r in overall.itertuples()
                },
            }
            if not example_done:  # one example picture, from the first variant analysed
                example_done = True
                self._pruning_example(
                    variant,
                    traces,
                    pd.concat([a for a in agents if a["variant"].iat[0] == variant], ignore_index=True),
                    samples,
                )
        if not groups:
            self.summary.results["pruning"] = result
            return
        g, a, m = (pd.concat(x, ignore_index=True) for x in (groups, agents, maps))
        self._write("pruning_groups", g)
        self._write("pruning_agents", a)
        self._write("pruning_map", m)
        first = a["variant"].iat[0]
        plots.kept_fraction_bars(
            pruning.kept_fractions(g[g["variant"] == first]),
            self._figure("pruning_kept_fraction"),
            f"{first}: kept fraction per APT layer and group",
        )
        plots.kept_pruned_distance(
            a[a["variant"] == first],
            self.cfg.pruning.distance_bins_m,
            self._figure("pruning_agent_distance"),
            f"{first}: kept vs pruned agents",
        )
        plots.route_pruned_bars(
            pruning.route_pruning(m[m["variant"] == first]),
            self._figure("pruning_map_route"),
            f"{first}: map polygons pruned, on vs off route",
        )
        self.summary.results["pruning"] = result

    def _pruning_example(self, variant: str, traces: list, agents: pd.DataFrame, samples: list) -> Optional[dict]:
        """Render the sample whose nearest pruned agent is closest: a distractor (not lead, not
        interacting) dropped by the last pruning layer."""
        last = agents["layer"].max() if len(agents) else None
        cand = agents[
            (agents["layer"] == last)
            & agents["rank"].ge(0)
            & ~agents["kept"]
            & ~agents["is_lead"]
            & ~agents["is_interacting"]
        ]
        if cand.empty:
            self.summary.miss("examples", "pruning", "no pruned distractor agent in the sample")
            return None
        row = cand.sort_values(["distance_m", "token"]).iloc[0]
        pos = [s.meta.token for s in samples].index(row["token"])
        batch, k = divmod(pos, self.cfg.sample.batch_size)
        tr, sample = traces[batch], samples[pos]
        kept = KeptIndices(*(pruning.final_kept(tr, g, k) for g in pruning.Group))
        render_bev(
            sample,
            self._figure("example_pruning"),
            self.cfg.render,
            self.inputs.current_index,
            kept=kept,
            title=f"{variant}: {sample.meta.scenario_type} {sample.meta.token}, pruned agent at "
            f"{row['distance_m']:.1f} m",
        )
        info = {
            "variant": variant,
            "token": sample.meta.token,
            "agent_index": int(row["index"]),
            "distance_m": float(row["distance_m"]),
        }
        self.summary.results.setdefault("examples", {})["pruning"] = info
        return info

    # -- evaluation-based analyses ------------------------------------------------------------
    def run_stationary(self) -> None:
        run = self.cfg.stationary
        path = self._p(self.inputs.scenarios)
        if not path.exists():
            self.summary.miss("stationary", path, "the extract stage's scenario metadata is missing")
            return
        meta = pd.read_parquet(path, columns=["token", "expert_moves"])
        tables = {}
        for label, planner in run.planners.items():
            t = self.eval_table("stationary", planner, run.observation, run.split)
            if t is not None:
                tables[label] = stationary.select_stationary(t, meta, self.inputs.static_types)
        if not tables:
            return
        parts = [stationary.progress_summary(tables, self.cfg.bootstrap)]
        labels = list(run.planners)
        if len(labels) >= 2 and labels[0] in tables and labels[1] in tables:
            parts.append(
                stationary.paired_difference(
                    tables[labels[0]], tables[labels[1]], labels[0], labels[1], self.cfg.bootstrap
                )
            )
        table = pd.concat(parts, ignore_index=True)
        self._write("stationary_progress", table)
        overall = table[table[SCENARIO_TYPE] == stationary.ALL_TYPES]
        self.summary.results["stationary"] = {
            f"{r.planner}|{r.metric}": {"estimate": r.estimate, "low": r.low, "high": r.high, "n": int(r.n)}
            for r in overall.itertuples()
        }
        for metric in stationary.METRICS:
            plots.progress_bars(
                table[~table["planner"].str.contains(" - ")],
                metric,
                self._figure(f"stationary_{metric}"),
                f"stationary scenarios, expert moves: {metric}",
            )
        self._stationary_examples(tables)

    def _stationary_examples(self, tables: dict[str, pd.DataFrame]) -> None:
        cache = self._p(self.inputs.cache_dir)
        index = read_index(cache) if cache.exists() else pd.DataFrame()
        tokens = sorted(set.intersection(*(set(t["token"]) for t in tables.values())))
        rows = index[index["token"].isin(tokens)].sort_values("token") if len(index) else index
        if rows.empty:
            self.summary.miss("examples", cache, "no stationary scenario of the evaluation in the feature cache")
            return
        sample = load_samples(cache, rows.head(1))[0]
        from cafe_ad.features.dataset import collate_samples

        for variant in tables:
            ck = self.checkpoints("examples", variant)
            if ck is None:
                continue
            model = self.model("examples", ck.final)
            if model is None:
                continue
            plan, _ = model.plan(collate_samples([sample]).to(self.cfg.device))
            render_bev(
                sample,
                self._figure(f"example_stationary_{variant}"),
                self.cfg.render,
                self.inputs.current_index,
                plan=plan[0].cpu().numpy(),
                title=f"{variant}: {sample.meta.scenario_type} {sample.meta.token}",
            )
            self.summary.results.setdefault("examples", {})[f"stationary_{variant}"] = {"token": sample.meta.token}

    def run_long_tail(self) -> None:
        run = self.cfg.long_tail
        dom = self.dominant_doc("long_tail")
        if dom is None:
            return
        tables = {
            v: t
            for v, p in run.planners.items()
            if (t := self.eval_table("long_tail", p, run.observation, run.split)) is not None
        }
        if not tables:
            return
        table = long_tail.long_tail_table(
            tables, dom["train_counts"], dom["dominant_types"], self.inputs.failed_as_zero
        )
        self._write("long_tail", table)
        gaps = long_tail.score_gaps(table)
        self.summary.results["long_tail"] = {
            "gaps": gaps,
            "baseline": self.cfg.baseline_variant,
            "compared": self.cfg.compared_variant,
            "gap_change": long_tail.gap_change(gaps, self.cfg.baseline_variant, self.cfg.compared_variant),
        }
        plots.long_tail_scatter(table, self._figure("long_tail_score"))

    def run_per_type(self) -> None:
        run = self.cfg.per_type
        tables = {
            (label, split): t
            for split in run.splits
            for label, p in run.planners.items()
            if (t := self.eval_table("per_type", p, run.observation, split)) is not None
        }
        if not tables:
            return
        table = per_type.per_type_table(tables, CHALLENGE_TYPES, self.inputs.failed_as_zero, self.cfg.bootstrap)
        self._write("per_type_scores", table)
        self.summary.results["per_type"] = {
            "observation": run.observation,
            "absent_types": per_type.absent_types(table),
        }
        conf = 100 * self.cfg.bootstrap.confidence
        title = f"Per-type score, {run.observation} (n: scenarios of the type; bars: {conf:.0f}% bootstrap over them)"
        plots.per_type_dots(table, self._figure("per_type_score"), title)


def run_analyze(cfg: AnalyzeConfig, inputs: AnalyzeInputs, out_root: Path) -> dict:
    """Every analysis; writes the summary json and returns it."""
    for folder in (ANALYSIS_DIR, FIGURES_DIR):  # DVC's directory outputs exist even when nothing could run
        (Path(out_root) / folder).mkdir(parents=True, exist_ok=True)
    a = Analyzer(cfg, inputs, out_root)
    a.run_relevance()
    a.run_pruning()
    a.run_stationary()
    a.run_long_tail()
    a.run_per_type()
    doc = a.summary.document()
    write_summary(out_root, doc)
    return doc
