"""``myolearn live`` assembled: a validated live configuration becomes a session with every part and hook.

:mod:`.assembly` holds :class:`LiveConfig` and :func:`build_session` (the
source, arm, controller, reward, task and every hook, the console
included); :mod:`.checks` the checks made before anything moves.
"""

from __future__ import annotations

from .assembly import PRESET_NAMES, LiveConfig, build_session, load_live_config, run_live

__all__ = ["LiveConfig", "load_live_config", "build_session", "run_live", "PRESET_NAMES"]
