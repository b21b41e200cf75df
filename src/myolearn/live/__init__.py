"""``myolearn live`` assembled: a validated live configuration becomes a session with every part and hook.

:mod:`.config` holds :class:`LiveConfig`; :mod:`.inputs` the input's
builders, one per kind; :mod:`.hooks` the hooks' (the console's, its token
resolved, included); :mod:`.assembly` :func:`build_session`, which builds
them all; :mod:`.checks` the checks made before anything moves.
"""

from __future__ import annotations

from .assembly import build_session, run_live
from .config import PRESET_NAMES, LiveConfig, load_live_config

__all__ = ["LiveConfig", "load_live_config", "build_session", "run_live", "PRESET_NAMES"]
