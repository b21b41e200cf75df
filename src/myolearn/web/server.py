"""The console's server process: Starlette on uvicorn, fed by the loop through shared memory.

Started by :class:`myolearn.web.ConsoleHook` (``python -c "...main()"``)
in a session of its own: it reads its configuration, then the session's
description, as JSON lines on its standard input, answers on the pipe
named ``back`` (``ready`` with the port, ``begun``, or ``error``), and
exits when its standard input closes (the hook closed it, or the loop's
process died). Every ``poll_s`` (10 ms) it copies the loop's new rows and
messages out of the shared rings (:mod:`myolearn.web.ring`); every
``1 / frame_hz`` it sends the new rows, thinned to ``stream_hz``, to every
page as one binary frame (:mod:`myolearn.web.protocol`).

Pages: ``GET /?token=T`` serves the page (and sets a cookie with the token
for its files); every HTTP request without the token (in the query or the
cookie) gets 403, and so does every request whose Host is not the server's
own on a loopback bind (DNS rebinding). ``/ws?token=T`` is the WebSocket:
a wrong token, a missing or foreign Origin or a foreign Host is refused
before the handshake completes (HTTP 403). Each page has a bounded queue;
a page that is slow or frozen (no ``ack`` of the frames for
``client_window_s``, or a full queue) has its frames dropped and counted,
and nothing upstream waits for it.
"""

from __future__ import annotations

import asyncio
import json
import os
import signal
import socket
import sys
import time
from pathlib import Path
from typing import Any
from urllib.parse import parse_qs

from .pages import Console
from .ring import Layout, SharedRegion

STATIC = Path(__file__).with_name("static")
VENDOR = Path(__file__).with_name("vendor")


def build_app(console: Console):
    """The Starlette application: the page, its files, the WebSocket; every HTTP request checked."""
    from starlette.applications import Starlette
    from starlette.responses import FileResponse, PlainTextResponse
    from starlette.routing import Mount, Route, WebSocketRoute
    from starlette.staticfiles import StaticFiles

    cookie = f"myolearn_console_{console.cfg['port']}"
    safe = {
        "Cache-Control": "no-store",
        "Referrer-Policy": "no-referrer",
        "X-Frame-Options": "DENY",
        "X-Content-Type-Options": "nosniff",
        "Content-Security-Policy": "default-src 'self'; img-src 'self' data:; style-src 'self'; "
        "connect-src 'self' ws: wss:; frame-ancestors 'none'",
    }

    async def index(request):
        resp = FileResponse(STATIC / "index.html", headers=safe)
        resp.set_cookie(cookie, console.cfg["token"], httponly=True, samesite="strict", path="/")
        return resp

    async def ws(websocket):
        await console.serve_client(websocket)

    app = Starlette(
        routes=[
            Route("/", index),
            WebSocketRoute("/ws", ws),
            Mount("/static", StaticFiles(directory=STATIC)),
            Mount("/vendor", StaticFiles(directory=VENDOR)),
        ]
    )

    async def guarded(scope, receive, send):
        if scope["type"] == "http":
            headers = {k.decode("latin-1").lower(): v.decode("latin-1") for k, v in scope["headers"]}
            query = parse_qs(scope.get("query_string", b"").decode())
            given = (query.get("token") or [None])[0]
            if given is None:
                for part in headers.get("cookie", "").split(";"):
                    k, _, v = part.strip().partition("=")
                    if k == cookie:
                        given = v
            if not console.host_ok(headers.get("host")) or not console.token_ok(given):
                console.n["http_refused"] += 1
                await PlainTextResponse(
                    "403: this console needs its token (the URL it printed)", status_code=403, headers=safe
                )(scope, receive, send)
                return
        await app(scope, receive, send)

    return guarded


def _bind(host: str, port: int) -> socket.socket:
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    sock = socket.socket(family, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    sock.bind((host, port))
    sock.listen(64)
    sock.set_inheritable(True)
    return sock


def _lower_priority(priority: str | int) -> None:
    if priority == "idle":
        try:
            os.sched_setscheduler(0, os.SCHED_IDLE, os.sched_param(0))
            return
        except (AttributeError, OSError):
            priority = 19
    try:
        os.nice(int(priority))
    except OSError:
        pass


def _say(fd: int, msg: dict[str, Any]) -> None:
    try:
        os.write(fd, (json.dumps(msg) + "\n").encode())
    except OSError:  # the hook has gone
        pass


async def _run(cfg: dict[str, Any], console: Console, sock: socket.socket) -> None:
    import uvicorn

    back = cfg["back"]
    server = uvicorn.Server(
        uvicorn.Config(
            build_app(console),
            log_level="warning",
            access_log=False,
            lifespan="off",
            ws_max_size=4 * 1024,
            ws_per_message_deflate=False,
            timeout_graceful_shutdown=2,
        )
    )
    loop = asyncio.get_running_loop()
    stdin = 0
    os.set_blocking(stdin, False)
    inbox = bytearray(cfg.pop("_rest", b""))

    def on_stdin() -> None:
        try:
            chunk = os.read(stdin, 1 << 20)
        except BlockingIOError:
            return
        if not chunk:  # the hook closed it, or died
            loop.remove_reader(stdin)
            console.stopping.set()
            return
        inbox.extend(chunk)
        while b"\n" in inbox:
            line, _, rest = bytes(inbox).partition(b"\n")
            inbox[:] = rest
            msg = json.loads(line)
            if msg.get("type") == "begin":
                console.tick(time.monotonic())
                console.begin(msg)
                _say(back, {"type": "begun"})

    loop.add_reader(stdin, on_stdin)
    serving = asyncio.create_task(server.serve(sockets=[sock]))
    while not server.started:
        if serving.done():
            serving.result()
            raise RuntimeError("the console's web server stopped while starting")
        await asyncio.sleep(0.005)
    for s in (signal.SIGINT, signal.SIGTERM):
        loop.add_signal_handler(s, console.stopping.set)
    _say(back, {"type": "ready", "port": sock.getsockname()[1], "pid": os.getpid()})
    while not console.stopping.is_set():
        console.tick(time.monotonic())
        try:
            await asyncio.wait_for(console.stopping.wait(), cfg["poll_s"])
        except TimeoutError:
            pass
    console.tick(time.monotonic(), final=True)
    await console.drain(1.0)
    server.should_exit = True
    await serving


def main() -> None:
    """The server process's entry point (configuration as the first JSON line on standard input)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the hook decides when to stop
    first = bytearray()
    while b"\n" not in first:  # unbuffered: what follows the first line stays for the reader
        chunk = os.read(0, 1 << 16)
        if not chunk:
            sys.exit(1)
        first += chunk
    line, _, rest = bytes(first).partition(b"\n")
    cfg = json.loads(line)
    cfg["_rest"] = rest
    back = cfg["back"]
    try:
        _lower_priority(cfg["priority"])
        if cfg["cpus"] is not None:
            os.sched_setaffinity(0, cfg["cpus"])
        region = SharedRegion(Layout(**cfg["layout"]), cfg["shm"])
        sock = _bind(cfg["host"], int(cfg["port"]))
        cfg["port"] = sock.getsockname()[1]
        console = Console(cfg, region)
    except Exception as e:  # noqa: BLE001 - told to the hook, which raises it
        _say(back, {"type": "error", "message": f"{type(e).__name__}: {e}"})
        sys.exit(1)
    try:
        asyncio.run(_run(cfg, console, sock))
    except Exception as e:  # noqa: BLE001
        _say(back, {"type": "error", "message": f"{type(e).__name__}: {e}"})
        raise
    finally:
        region.write_stats(console.stats())
        region.close()
