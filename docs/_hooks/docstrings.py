"""MkDocs hook: the docstrings as the site shows them.

* The docstrings' Sphinx roles (``:class:`~myolearn.learn.Horde```): mkdocstrings renders docstrings as Markdown,
  where a role is left as ``:class:`` and a code span. Each becomes the code span (the last name only when the
  target starts with ``~``), linked through mkdocs-autorefs when the target is documented on the site; an optional
  reference, so a target that is not documented (a relative name) stays plain code.
* :data:`PENDING`: docstrings whose layout the numpy parser cannot read yet (a paragraph after the
  ``Parameters`` section), each with the fix asked for. Their warnings are shown as INFO, so the strict build
  still fails on any other docstring; remove an entry once its docstring is fixed.
"""

from __future__ import annotations

import html
import logging
import re
from typing import Any

ROLE = re.compile(r":(?:class|func|meth|mod|data|attr|exc|obj|const):<code>(~?)([^<]+)</code>")

#: file -> the fix asked for (a ``Notes`` heading, or the paragraph moved above ``Parameters``)
PENDING: dict[str, str] = {}


class _Pending(logging.Filter):
    def filter(self, record: logging.LogRecord) -> bool:
        msg = record.getMessage()
        if (
            record.levelno == logging.WARNING
            and "Could not parse line" in msg
            and any(f"{path}:" in msg for path in PENDING)
        ):
            record.levelno, record.levelname = logging.INFO, "INFO"
        return True


logging.getLogger("mkdocs.plugins.griffe").addFilter(_Pending())


def _link(m: re.Match) -> str:
    short, target = m.group(1) == "~", html.unescape(m.group(2)).strip()
    shown = target.rsplit(".", 1)[-1] if short else target.lstrip(".")
    ident = target.lstrip("~")
    if not ident.startswith("myolearn."):
        return f"<code>{html.escape(shown)}</code>"
    return f'<autoref identifier="{html.escape(ident)}" optional><code>{html.escape(shown)}</code></autoref>'


def on_page_content(content: str, page: Any, config: Any, files: Any) -> str:
    return ROLE.sub(_link, content)
