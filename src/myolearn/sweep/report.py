"""``myolearn sweep report DIR``: sensitivity plots and a summary page of a sweep (``DIR/report/``).

From ``DIR/results.parquet`` (:mod:`.sweep_table`):

* one figure per metric (``sens_<metric>.png``): the metric against each
  parameter that varies, every run a grey point, the mean over seeds at
  each value with the spread over seeds (one standard deviation of the
  seeds of the same configuration, averaged over the configurations at that
  value) as error bars; when exactly one other parameter varies, one line
  per its value;
* ``claims.png``: the fraction of runs holding each claim against each
  parameter;
* ``heatmap_<a>_<b>.png``: for the first two varying parameters, the mean
  of each claim held (0 to 1) over the grid of their values;
* ``report.html``: the runs (done, failed, retried, wall time), the failed
  runs and their errors, a table per parameter (each value's runs, the mean
  and spread of the first metrics, the claims held), the figures.

The metrics drawn are the spec's ``report.metrics`` (fnmatch patterns over
the column names without ``metrics.``), or ``metrics`` given here, or every
number that varies; at most :data:`MAX_FIGURES` figures.
"""

from __future__ import annotations

import fnmatch
import json
import math
import os
import re
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np

from .table import read_table

__all__ = ["write_report", "sensitivity", "MAX_FIGURES"]

#: at most this many metric figures (choose others with ``--metrics``)
MAX_FIGURES = 60
_TABLE_METRICS = 6


def _num(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and not (isinstance(v, float) and math.isnan(v))


def _order(values: list[Any]) -> list[Any]:
    vals = list(dict.fromkeys(values))
    return sorted(vals) if all(_num(v) for v in vals) else sorted(vals, key=str)


def sensitivity(rows: list[dict[str, Any]], param: str, metric: str, others: list[str]) -> dict[Any, dict[str, float]]:
    """For each value of ``param``: ``n`` runs, the ``mean`` of ``metric`` over them, and ``seed_sd``, the standard
    deviation over seeds of runs of the same configuration (the ``others`` parameters equal), averaged over the
    configurations (0 with one seed)."""
    out = {}
    col = f"params.{param}"
    for v in _order([r[col] for r in rows]):
        groups: dict[tuple, list[float]] = defaultdict(list)
        for r in rows:
            if r[col] == v and _num(r.get(metric)):
                groups[tuple(json.dumps(r[f"params.{o}"]) for o in others)].append(float(r[metric]))
        ys = [y for g in groups.values() for y in g]
        if not ys:
            continue
        sds = [float(np.std(g)) for g in groups.values() if len(g) > 1]
        out[v] = {"n": len(ys), "mean": float(np.mean(ys)), "seed_sd": float(np.mean(sds)) if sds else 0.0}
    return out


def _axis(ax: Any, values: list[Any]) -> tuple[Any, bool]:
    """x positions of ``values`` (numbers as they are, on a log axis when positive and spanning 20x; anything
    else as categories) and whether they are categories."""
    if all(_num(v) for v in values):
        if len(values) > 1 and min(values) > 0 and max(values) / min(values) >= 20:
            ax.set_xscale("log")
        return {v: float(v) for v in values}, False
    ax.set_xticks(range(len(values)), [str(v) for v in values])
    return {v: float(i) for i, v in enumerate(values)}, True


def _file(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9._-]+", "_", name)[:120]


def _metric_figure(rows: list[dict[str, Any]], metric: str, studied: list[str], plt: Any) -> Any:
    fig, axes = plt.subplots(1, len(studied), figsize=(4.2 * len(studied) + 0.6, 3.4), squeeze=False)
    for ax, p in zip(axes[0], studied, strict=True):
        others = [o for o in studied if o != p]
        col = f"params.{p}"
        values = _order([r[col] for r in rows])
        pos, _cat = _axis(ax, values)
        pts = [(pos[r[col]], float(r[metric])) for r in rows if _num(r.get(metric))]
        if pts:
            ax.scatter(*zip(*pts, strict=True), s=9, color="0.65", label="each run", zorder=1)
        lines = [None]
        if len(others) == 1 and len(set(json.dumps(r[f"params.{others[0]}"]) for r in rows)) <= 6:
            lines = _order([r[f"params.{others[0]}"] for r in rows])
        for line in lines:
            sub = rows if line is None else [r for r in rows if r[f"params.{others[0]}"] == line]
            s = sensitivity(sub, p, metric, others)
            if not s:
                continue
            xs = [pos[v] for v in s]
            label = "mean over seeds (bars: spread over seeds)" if line is None else f"{others[0]} = {line}"
            ax.errorbar(
                xs,
                [d["mean"] for d in s.values()],
                yerr=[d["seed_sd"] for d in s.values()],
                marker="o",
                ms=4,
                capsize=3,
                lw=1.2,
                label=label,
                zorder=2,
            )
        ax.set_xlabel(p)
        ax.set_ylabel(metric.removeprefix("metrics."), fontsize=8)
    handles, labels = axes[0][0].get_legend_handles_labels()
    fig.legend(
        handles,
        labels,
        loc="upper center",
        bbox_to_anchor=(0.5, 0.0),
        ncol=min(4, len(labels)),
        fontsize=7,
        frameon=False,
    )
    fig.suptitle(metric.removeprefix("metrics."), fontsize=9)
    fig.tight_layout()
    return fig


def _claims_figure(rows: list[dict[str, Any]], claims: list[str], studied: list[str], plt: Any) -> Any:
    fig, axes = plt.subplots(1, len(studied), figsize=(4.2 * len(studied) + 0.6, 3.4), squeeze=False)
    for ax, p in zip(axes[0], studied, strict=True):
        col = f"params.{p}"
        values = _order([r[col] for r in rows])
        pos, _ = _axis(ax, values)
        for c in claims:
            ys = [
                np.mean([bool(r[c]) for r in rows if r[col] == v and r.get(c) is not None] or [np.nan]) for v in values
            ]
            ax.plot([pos[v] for v in values], ys, marker="o", ms=4, lw=1.2, label=c.removeprefix("claims."))
        ax.set_ylim(-0.05, 1.05)
        ax.set_xlabel(p)
        ax.set_ylabel("fraction of runs holding the claim")
    handles, labels = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="upper center", bbox_to_anchor=(0.5, 0.0), ncol=1, fontsize=7, frameon=False)
    fig.tight_layout()
    return fig


def _heatmap(rows: list[dict[str, Any]], claims: list[str], a: str, b: str, plt: Any) -> Any:
    va, vb = _order([r[f"params.{a}"] for r in rows]), _order([r[f"params.{b}"] for r in rows])
    fig, axes = plt.subplots(1, len(claims), figsize=(3.6 * len(claims) + 1.0, 3.4), squeeze=False)
    im = None
    for ax, c in zip(axes[0], claims, strict=True):
        grid = np.full((len(vb), len(va)), np.nan)
        for i, y in enumerate(vb):
            for j, x in enumerate(va):
                held = [
                    bool(r[c]) for r in rows if r[f"params.{a}"] == x and r[f"params.{b}"] == y and r.get(c) is not None
                ]
                if held:
                    grid[i, j] = np.mean(held)
        im = ax.imshow(grid, origin="lower", vmin=0, vmax=1, cmap="viridis", aspect="auto")
        ax.set_xticks(range(len(va)), [f"{v:.3g}" if _num(v) else str(v) for v in va], fontsize=7, rotation=45)
        ax.set_yticks(range(len(vb)), [f"{v:.3g}" if _num(v) else str(v) for v in vb], fontsize=7)
        ax.set_xlabel(a)
        ax.set_ylabel(b)
        ax.set_title(c.removeprefix("claims.")[:40], fontsize=7)
    if im is not None:
        fig.colorbar(im, ax=axes[0].tolist(), label="fraction of runs holding the claim")
    return fig


def write_report(folder: str | os.PathLike, metrics: list[str] | None = None) -> Path:
    """Write ``folder/report/report.html`` and its figures (see the module docstring); returns the page's path.

    Raises FileNotFoundError when the folder has no table yet.
    """
    import matplotlib.pyplot as plt

    from ..report import Report

    folder = Path(folder)
    table = read_table(folder)
    meta = json.loads((table.schema.metadata or {}).get(b"myolearn.sweep", b"{}"))
    rows = table.to_pylist()
    ok = [r for r in rows if r["status"] == "ok"]
    params = [p for p in meta.get("parameters", []) if f"params.{p}" in table.column_names]
    studied = [p for p in params if p != "seed" and len({json.dumps(r[f"params.{p}"]) for r in ok}) > 1]
    patterns = metrics or meta.get("spec", {}).get("report", {}).get("metrics") or ["*"]
    want_claims = metrics is None or "claims" in patterns
    chosen = [
        n
        for n in table.column_names
        if n.startswith("metrics.")
        and any(fnmatch.fnmatchcase(n.removeprefix("metrics."), pat) for pat in patterns)
        and sum(_num(r.get(n)) for r in ok) > 0
        and len({r.get(n) for r in ok}) > 1
    ]
    claims = [n for n in table.column_names if n.startswith("claims.") and n.count(".") == 1] if want_claims else []
    name = meta.get("name") or meta.get("experiment", "")
    rep = Report(
        f"Sweep: {name}",
        folder / "report",
        paper=(
            f"{len(rows)} runs of {meta.get('experiment')} from {meta.get('source')}, over "
            f"{', '.join(params) or 'nothing'}; {len(ok)} finished, {len(rows) - len(ok)} failed. The table: "
            f"{folder / 'results.parquet'} (pandas.read_parquet, polars.read_parquet, duckdb: SELECT * FROM 'file')."
        ),
    )
    rep.table(
        "Runs",
        [
            {
                "runs": len(rows),
                "ok": len(ok),
                "failed": len(rows) - len(ok),
                "retried (worker lost)": sum(bool(r["retried"]) for r in rows),
                "run time, total (s)": sum(r["seconds"] or 0.0 for r in rows),
                "peak memory of a worker (MB)": max((r["peak_rss_mb"] or 0.0 for r in rows), default=0.0),
            }
        ],
    )
    rep.table(
        "Failed runs",
        [
            {"run": r["run_id"], **{p: r[f"params.{p}"] for p in params}, "error": r["error"]}
            for r in rows
            if r["status"] != "ok"
        ],
    )
    summary: dict[str, Any] = {
        "runs": len(rows),
        "ok": len(ok),
        "parameters": params,
        "varying": studied,
        "metrics": chosen,
        "claims": meta.get("claims", {}),
        "sensitivity": {},
    }
    for p in studied:
        others = [o for o in studied if o != p]
        per = {m: sensitivity(ok, p, m, others) for m in chosen}
        summary["sensitivity"][p] = {m: {json.dumps(v): d for v, d in s.items()} for m, s in per.items()}
        table_rows = []
        for v in _order([r[f"params.{p}"] for r in ok]):
            row: dict[str, Any] = {p: v, "runs": sum(r[f"params.{p}"] == v for r in ok)}
            for m in chosen[:_TABLE_METRICS]:
                d = per[m].get(v)
                row[m.removeprefix("metrics.")] = "" if d is None else f"{d['mean']:.4g} +/- {d['seed_sd']:.2g}"
            for c in claims:
                held = [bool(r[c]) for r in ok if r[f"params.{p}"] == v and r.get(c) is not None]
                row[c.removeprefix("claims.")[:40]] = f"{sum(held)}/{len(held)}"
            table_rows.append(row)
        rep.table(f"By {p} (metric: mean +/- spread over seeds; claims: runs holding it)", table_rows)
    if studied:
        if claims:
            rep.figure(
                _claims_figure(ok, claims, studied, plt),
                "claims",
                "The fraction of runs holding each claim, against each parameter.",
            )
        if len(studied) >= 2 and claims:
            a, b = studied[:2]
            rep.figure(
                _heatmap(ok, claims, a, b, plt),
                _file(f"heatmap_{a}_{b}"),
                f"Each claim held (fraction of runs) over {a} and {b}, the other parameters and seeds pooled.",
            )
        for m in chosen[:MAX_FIGURES]:
            rep.figure(
                _metric_figure(ok, m, studied, plt),
                _file(f"sens_{m.removeprefix('metrics.')}"),
                f"{m.removeprefix('metrics.')} against each parameter: every run (grey), the mean over seeds "
                "and the spread over seeds (bars: one standard deviation among seeds of one configuration).",
            )
    notes = [
        f"{len(chosen)} metrics chosen; figures for the first {min(len(chosen), MAX_FIGURES)}."
        if len(chosen) > MAX_FIGURES
        else f"{len(chosen)} metrics drawn.",
        "Only runs that finished are drawn; a failed run's row keeps its error.",
        "Claims' texts: " + "; ".join(f"{k}: {v}" for k, v in meta.get("claims", {}).items()),
    ]
    if not studied:
        notes.append("No parameter other than the seed varies: nothing to draw against.")
    return rep.write(summary, meta.get("spec", {}), notes)
