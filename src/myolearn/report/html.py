"""A run's report: ``report.html`` (figures inline), the PNGs, ``metrics.json`` and ``config.json``.

The page is self-contained (the figures are inline PNGs, the style is in the
page): its sections come in the order they were added (the experiment driver
adds the summary tables, the claims, the figures, then the checkpoints),
followed by the parameters (``config.json``) and the fidelity notes.
"""

from __future__ import annotations

import base64
import datetime
import html
import json
import shutil
import subprocess
import sys
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from ..claims import Claim  # noqa: E402

__all__ = [
    "Report",
    "prepare_out",
    "paper_here_rows",
    "provenance",
    "is_quick",
    "quick_label",
    "RUN_FILES",
    "PAPER_HERE_HEADING",
    "QUICK_LABEL",
]
#: the prefix of a quick run's claims: checks of the code at a shorter protocol, not the paper's results
QUICK_LABEL = "[quick-run check] "

#: what a run writes into its folder (a folder holding any of them is a run folder)
RUN_FILES = ("report.html", "metrics.json", "config.json", "checkpoints")
#: the heading of the table each report opens with
PAPER_HERE_HEADING = "Paper / here: each claim, the paper's number, the threshold used and what this run measured"

_CSS = """
body{font-family:system-ui,sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;color:#222;line-height:1.45}
h1{font-size:1.6em} h2{font-size:1.25em;border-bottom:1px solid #ddd;padding-bottom:.2em;margin-top:1.6em}
table{border-collapse:collapse;margin:.6em 0;font-size:.92em} td,th{border:1px solid #ccc;padding:.25em .6em;
text-align:left;vertical-align:top} th{background:#f3f3f3}
.held{color:#11772c;font-weight:600} .not{color:#b3261e;font-weight:600}
figure{margin:1em 0} figcaption{font-size:.9em;color:#555} img{max-width:100%;border:1px solid #eee}
code,pre{background:#f6f6f6;font-size:.9em} pre{padding:.6em;overflow-x:auto}
"""


def _fmt(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:.4g}"
    if isinstance(v, (list, tuple)) and len(v) <= 8 and all(isinstance(x, (int, float)) for x in v):
        return "[" + ", ".join(_fmt(x) for x in v) + "]"
    if isinstance(v, dict):
        return "; ".join(f"{k}: {_fmt(x)}" for k, x in v.items())
    return html.escape(str(v))


def prepare_out(out: str | Path, force: bool = False) -> Path:
    """The run folder ``out``, checked before a run: a folder that holds another run (any of
    :data:`RUN_FILES`) is refused with :class:`FileExistsError` unless ``force``; with ``force`` that run's
    files (:data:`RUN_FILES` and its ``*.png``) are removed first, so nothing of it is left beside the new
    one. Other files are left alone. A file (not a folder) at ``out`` is refused even with ``force``."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise FileExistsError(f"--out {out}: a file, not a folder")
    found = [f for f in RUN_FILES if (out / f).exists()] if out.is_dir() else []
    if found and not force:
        raise FileExistsError(
            f"--out {out}: holds another run ({', '.join(found)}); give --force to replace it, or another folder"
        )
    for f in found:
        path = out / f
        shutil.rmtree(path) if path.is_dir() else path.unlink()
    if found:
        for png in out.glob("*.png"):
            png.unlink()
    return out


def provenance(argv: list[str] | None = None, quick: bool | None = None) -> dict[str, Any]:
    """Where a report comes from: the package version, the git commit (and whether the checkout had changes)
    when the package runs from a git checkout, the date (UTC, ISO 8601), the command line and whether it was
    a quick run."""
    from .. import __version__

    here = Path(__file__).resolve().parent
    commit, dirty = None, None
    try:
        top = subprocess.run(["git", "-C", str(here), "rev-parse", "HEAD"], capture_output=True, text=True, timeout=10)
        if top.returncode == 0:
            commit = top.stdout.strip()
            st = subprocess.run(
                ["git", "-C", str(here), "status", "--porcelain", "--untracked-files=no"],
                capture_output=True,
                text=True,
                timeout=10,
            )
            dirty = bool(st.stdout.strip()) if st.returncode == 0 else None
    except (OSError, subprocess.SubprocessError):  # no git: not a checkout we can name
        pass
    return {
        "version": __version__,
        "commit": commit,
        "uncommitted_changes": dirty,
        "date": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
        "command": " ".join(sys.argv if argv is None else argv),
        "quick": quick,
    }


def is_quick(cfg: Any) -> bool:
    """Whether a replication's configuration is a quick run (``--quick``) or otherwise shorter than the
    paper's protocol: any key its ``QUICK`` changes differs from the paper's (the default) value."""
    quick = getattr(type(cfg), "QUICK", None)
    if not quick:
        return False
    paper, got = type(cfg)().to_json(), cfg.to_json()
    return any(got.get(k) != paper.get(k) for k in quick)


def quick_label(claims: list[Any], quick: bool) -> list[Any]:
    """The claims (each a :class:`~myolearn.claims.Claim` or its JSON), each labelled :data:`QUICK_LABEL`
    when ``quick`` (once: a claim labelled already is kept); each comes back as it was given, Claim or JSON."""
    if not quick:
        return claims
    return [
        c.labelled(QUICK_LABEL) if isinstance(c, Claim) else Claim.from_json(c).labelled(QUICK_LABEL).to_json()
        for c in claims
    ]


def _claim(c: Claim | Mapping[str, Any], i: int) -> Claim:
    return Claim.from_json(c, where=f"claims[{i}]")


def paper_here_rows(claims: list[Claim | Mapping[str, Any]]) -> list[dict[str, Any]]:
    """The "paper / here" table: per claim (a :class:`~myolearn.claims.Claim` or its JSON), the paper's number
    (:attr:`~myolearn.claims.Claim.paper`, else ``values["paper"]``), the threshold used
    (:attr:`~myolearn.claims.Claim.threshold`, else ``values["threshold"]``), what was measured
    (``values["here"]``, else the values but those two), the verdict and, when any claim has one, its negative
    control's verdict."""
    claims = [_claim(c, i) for i, c in enumerate(claims)]
    controls = any(c.control is not None for c in claims)
    rows = []
    for c in claims:
        v = dict(c.values)
        paper, threshold = v.pop("paper", "(not stated)"), v.pop("threshold", "(none)")
        here = v.pop("here", None)
        row = {
            "claim": c.claim,
            "paper": paper if c.paper is None else c.paper,
            "threshold": threshold if c.threshold is None else c.threshold,
            "here": here if here is not None else v,
            "held": c.verdict,
        }
        if controls:
            row["negative control"] = "(none)" if c.control is None else f"{c.control.verdict}: {c.control.claim}"
        rows.append(row)
    return rows


def _extra_cell(c: Claim, key: str) -> str:
    """A claim's optional field as the claims table shows it (``(none)`` when unset)."""
    v = getattr(c, key)
    if v is None:
        return "(none)"
    if key == "control":
        return f"{v.verdict}: {html.escape(v.claim)} <code>{html.escape(json.dumps(v.values, default=float))}</code>"
    return _fmt(v)


@dataclass
class Report:
    """Collects figures, tables and claims, then writes the run folder ``out`` (created if needed).

    ``title`` is the page's heading, ``paper`` its first paragraph (the paper
    and what stands for its data).
    """

    title: str
    out: Path
    paper: str = ""
    sections: list[tuple[str, str]] = field(default_factory=list)
    figures: list[tuple[str, str]] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.out = Path(self.out)
        self.out.mkdir(parents=True, exist_ok=True)

    def figure(self, fig: Any, name: str, caption: str) -> Path:
        """Save a matplotlib figure as ``out/name.png`` (110 dpi), close it and add it to the report; returns
        the PNG's path."""
        path = self.out / f"{name}.png"
        fig.savefig(path, dpi=110, bbox_inches="tight")
        plt.close(fig)
        self.figures.append((name, caption))
        self.sections.append(("figure", name))
        return path

    def text(self, heading: str, body_html: str) -> None:
        """Add a section of HTML (not escaped) under ``heading``."""
        self.sections.append((heading, body_html))

    def table(self, heading: str, rows: list[dict[str, Any]]) -> None:
        """Add a table under ``heading``: one row a dict, the first row's keys the columns (floats to 4
        significant digits; no rows: nothing is added)."""
        if not rows:
            return
        cols = list(rows[0])
        head = "".join(f"<th>{html.escape(c)}</th>" for c in cols)
        body = "".join("<tr>" + "".join(f"<td>{_fmt(r.get(c, ''))}</td>" for c in cols) + "</tr>" for r in rows)
        self.sections.append((heading, f"<table><tr>{head}</tr>{body}</table>"))

    def claims(self, claims: list[Claim | Mapping[str, Any]]) -> None:
        """Add the paper's claims (each a :class:`~myolearn.claims.Claim` or its JSON): the claim, its verdict
        and its values shown as JSON; the paper's number, the threshold and the negative control as columns
        when any claim has them."""
        claims = [_claim(c, i) for i, c in enumerate(claims)]
        extra = [k for k in ("paper", "threshold", "control") if any(getattr(c, k) is not None for c in claims)]
        rows = []
        for c in claims:
            cls = "held" if c.verdict == "held" else "not"
            vals = html.escape(json.dumps(c.values, default=float))
            cells = "".join(f"<td>{_extra_cell(c, k)}</td>" for k in extra)
            rows.append(
                f"<tr><td>{html.escape(c.claim)}</td><td class='{cls}'>"
                f"{c.verdict}</td><td><code>{vals}</code></td>{cells}</tr>"
            )
        head = "".join(f"<th>{'negative control' if k == 'control' else k}</th>" for k in extra)
        self.sections.append(
            (
                "The paper's claims, checked",
                f"<table><tr><th>claim</th><th>result</th><th>measured</th>{head}</tr>" + "".join(rows) + "</table>",
            )
        )

    def write(self, metrics: dict[str, Any], config: dict[str, Any], notes: list[str]) -> Path:
        """Write ``report.html``, ``metrics.json`` and ``config.json``; returns the HTML path. The
        provenance (:func:`provenance`, quick from ``metrics["quick"]``) is added to ``metrics`` (in place)
        and shown under the title."""
        prov = metrics.setdefault("provenance", provenance(quick=metrics.get("quick")))
        (self.out / "metrics.json").write_text(json.dumps(metrics, indent=2, default=float) + "\n")
        (self.out / "config.json").write_text(json.dumps(config, indent=2, default=float) + "\n")
        parts = [f"<h1>{html.escape(self.title)}</h1>"]
        if self.paper:
            parts.append(f"<p>{html.escape(self.paper)}</p>")
        parts.append("<p class='prov'>" + "; ".join(f"{html.escape(k)}: {_fmt(v)}" for k, v in prov.items()) + "</p>")
        for heading, body in self.sections:
            if heading == "figure":
                cap = dict(self.figures)[body]
                data = base64.b64encode((self.out / f"{body}.png").read_bytes()).decode()
                parts.append(
                    f"<figure><img alt='{html.escape(body)}' src='data:image/png;base64,{data}'>"
                    f"<figcaption>{html.escape(cap)}</figcaption></figure>"
                )
            else:
                parts.append(f"<h2>{html.escape(heading)}</h2>{body}")
        parts.append("<h2>Parameters</h2><pre>" + html.escape(json.dumps(config, indent=2, default=float)) + "</pre>")
        parts.append("<h2>Fidelity notes</h2><ul>" + "".join(f"<li>{html.escape(n)}</li>" for n in notes) + "</ul>")
        page = (
            f"<!doctype html><html><head><meta charset='utf-8'><title>{html.escape(self.title)}</title>"
            f"<style>{_CSS}</style></head><body>{''.join(parts)}</body></html>"
        )
        path = self.out / "report.html"
        path.write_text(page)
        return path
