"""A run's report: ``report.html`` (figures inline), the PNGs, ``metrics.json`` and ``config.json``.

The page is self-contained (the figures are inline PNGs, the style is in the
page): its sections come in the order they were added (the experiment driver
adds the summary tables, the claims, the figures, then the checkpoints),
followed by the parameters (``config.json``) and the fidelity notes.
"""

from __future__ import annotations

import base64
import html
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

__all__ = ["Report"]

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

    def claims(self, claims: list[dict[str, Any]]) -> None:
        """Add the paper's claims: each ``{"claim": str, "held": bool, "values": {...}}``, its values shown as
        JSON."""
        rows = []
        for c in claims:
            cls = "held" if c["held"] else "not"
            vals = html.escape(json.dumps(c.get("values", {}), default=float))
            rows.append(f"<tr><td>{html.escape(c['claim'])}</td><td class='{cls}'>"
                        f"{'held' if c['held'] else 'not held'}</td><td><code>{vals}</code></td></tr>")
        self.sections.append(("The paper's claims, checked",
                              "<table><tr><th>claim</th><th>result</th><th>measured</th></tr>" + "".join(rows)
                              + "</table>"))

    def write(self, metrics: dict[str, Any], config: dict[str, Any], notes: list[str]) -> Path:
        """Write ``report.html``, ``metrics.json`` and ``config.json``; returns the HTML path."""
        (self.out / "metrics.json").write_text(json.dumps(metrics, indent=2, default=float) + "\n")
        (self.out / "config.json").write_text(json.dumps(config, indent=2, default=float) + "\n")
        parts = [f"<h1>{html.escape(self.title)}</h1>"]
        if self.paper:
            parts.append(f"<p>{html.escape(self.paper)}</p>")
        for heading, body in self.sections:
            if heading == "figure":
                cap = dict(self.figures)[body]
                data = base64.b64encode((self.out / f"{body}.png").read_bytes()).decode()
                parts.append(f"<figure><img alt='{html.escape(body)}' src='data:image/png;base64,{data}'>"
                             f"<figcaption>{html.escape(cap)}</figcaption></figure>")
            else:
                parts.append(f"<h2>{html.escape(heading)}</h2>{body}")
        parts.append("<h2>Parameters</h2><pre>" + html.escape(json.dumps(config, indent=2, default=float)) + "</pre>")
        parts.append("<h2>Fidelity notes</h2><ul>" + "".join(f"<li>{html.escape(n)}</li>" for n in notes) + "</ul>")
        page = f"<!doctype html><html><head><meta charset='utf-8'><title>{html.escape(self.title)}</title>" \
               f"<style>{_CSS}</style></head><body>{''.join(parts)}</body></html>"
        path = self.out / "report.html"
        path.write_text(page)
        return path
