"""What every loader shares: where the shared recordings are, a path that must exist."""

from __future__ import annotations

import os
from pathlib import Path


def data_root() -> Path:
    """``$MYOLEARN_DATA``, else ``shared/data`` two levels above this package's source checkout."""
    env = os.environ.get("MYOLEARN_DATA")
    if env:
        return Path(env)
    here = Path(__file__).resolve()
    for parent in here.parents:
        cand = parent.parent / "shared" / "data"
        if (parent / "pyproject.toml").exists() and cand.is_dir():
            return cand
    return Path.cwd().parent / "shared" / "data"


def _need(path: str | Path) -> Path:
    p = Path(path)
    if not p.exists():
        raise FileNotFoundError(f"{p}: no such file or folder")
    return p
