"""Who may use the console: loopback addresses, and the token (where it may come from, how it is kept out
of everything else; issue 20).

A token is read from a file (``myolearn live --token-file PATH``,
``build_session(cfg, token_file=PATH)``) or from the environment variable
:data:`ENV`, never from the command line: a process's arguments are
readable by every user (``ps``, ``/proc/PID/cmdline``). A token file must
be the owner's alone (no permission for group or others, as ``chmod 600``
leaves it): another is refused. The config's ``console.token`` is
accepted too (the config file is then a secret), but it is never
recorded: the session's metadata (``session.json``, checkpoints, the
page's hello) carries ``null`` in its place (:func:`redact_config`).
(A variable is visible in ``/proc/PID/environ`` of the process it was
given to, to its user and root only; the CLI removes it from its
environment before it starts any process.)

Order, first found wins: ``--token-file``, :data:`ENV`, ``console.token``;
none: a random token on a loopback address (the console refuses to start
on any other).
"""

from __future__ import annotations

import ipaddress
import os
import re
import stat
from collections.abc import Mapping
from pathlib import Path
from typing import Any

__all__ = ["ENV", "TOKEN", "TokenError", "is_loopback", "read_token_file", "resolve_token", "redact", "redact_config"]

ENV = "MYOLEARN_CONSOLE_TOKEN"
TOKEN = re.compile(r"[A-Za-z0-9_.~-]{8,256}")
REDACTED = "<redacted>"


def is_loopback(host: str) -> bool:
    """Whether ``host`` is a loopback address (127.0.0.0/8, ::1) or ``localhost``."""
    if host.strip().lower() == "localhost":
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False


class TokenError(ValueError):
    """A token file or variable that cannot be used (missing, shared with others, not a token)."""


def check_token(token: str, where: str) -> str:
    """``token`` if it is 8-256 URL-safe characters, else :class:`TokenError` naming ``where`` (not the token)."""
    if not TOKEN.fullmatch(token):
        raise TokenError(
            f"the console token from {where} must be 8-256 URL-safe characters (letters, digits, '-', '_', '.', '~')"
        )
    return token


def read_token_file(path: str | os.PathLike) -> str:
    """The token in the file ``path`` (one line; surrounding whitespace ignored).

    Refused (:class:`TokenError`): a missing or unreadable file, one that is
    not a regular file, one with any permission for group or others (the
    message says ``chmod 600``), one that is not a single token.
    """
    p = Path(path)
    try:
        st = os.stat(p)
    except OSError as e:
        raise TokenError(f"console token file {p}: {e.strerror}") from None
    if not stat.S_ISREG(st.st_mode):
        raise TokenError(f"console token file {p}: not a regular file")
    if st.st_mode & 0o077:
        raise TokenError(
            f"console token file {p} is open to group or others (mode {stat.S_IMODE(st.st_mode):04o}): "
            f"make it yours alone (chmod 600 {p})"
        )
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as e:
        raise TokenError(f"console token file {p}: cannot be read ({type(e).__name__})") from None
    return check_token(text.strip(), f"file {p}")


def resolve_token(
    token_file: str | os.PathLike | None = None,
    environ: Mapping[str, str] | None = None,
    config_token: str | None = None,
) -> tuple[str | None, str]:
    """(the token, where it came from) by the order in the module docstring; (None, "generated") for none."""
    environ = os.environ if environ is None else environ
    if token_file is not None:
        return read_token_file(token_file), f"--token-file {token_file}"
    if environ.get(ENV):
        return check_token(environ[ENV].strip(), f"${ENV}"), f"${ENV}"
    if config_token is not None:
        return check_token(config_token, "console.token"), "console.token"
    return None, "generated"


def redact(x: Any, token: str) -> Any:
    """``x`` (JSON values) with every occurrence of ``token`` in its strings replaced by ``<redacted>``."""
    if isinstance(x, str):
        return x.replace(token, REDACTED) if token in x else x
    if isinstance(x, Mapping):
        return {redact(k, token): redact(v, token) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [redact(v, token) for v in x]
    return x


def redact_config(cfg: Mapping[str, Any]) -> dict[str, Any]:
    """A live configuration's JSON with ``console.token`` set to None (what the session records)."""
    out = dict(cfg)
    console = out.get("console")
    if isinstance(console, Mapping) and console.get("token") is not None:
        out["console"] = {**console, "token": None}
    return out
