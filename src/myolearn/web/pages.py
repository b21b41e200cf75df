"""The console server's state: the session's description, recent rows and events, and the pages.

:class:`Console` is fed by the server's pump (:meth:`Console.tick`, every
10 ms: the loop's rows and messages from the shared rings) and by the
pages (:meth:`Console.serve_client`, one per WebSocket). Each page is a
:class:`Client` with a bounded queue and a flow-control window: a page that
has not acknowledged frames for ``client_window_s`` seconds, or whose queue
is full, has the newer frames dropped and counted, so one slow or frozen
page never holds up the pump, the other pages, or the loop.

Refusals (issue 20): a page message that is refused is counted by reason
and answered with a ``refused`` note; a page whose refused messages number
more than ``max_bad`` (messages, whatever their reasons) is disconnected
(1008). Once a page has sent ``stop`` (and it was passed on), every later
command from any page is refused (``"after stop"``), not acknowledged. The
totals (``bad_total``, ``dropped_frames``, ...) only grow: a closed page's
counts stay in them however many pages close.
"""

from __future__ import annotations

import asyncio
import hmac
import json
import math
import os
import time
from collections import deque
from typing import Any
from urllib.parse import parse_qs

import numpy as np

from .protocol import (
    CMD,
    MAX_FRAME,
    MSG_END,
    MSG_EVENT,
    MSG_STATUS,
    Decimator,
    Refused,
    TokenBucket,
    dumps,
    encode_frame,
    parse_message,
)
from .ring import SharedRegion

__all__ = ["Client", "Console"]

_LOOPBACK_NAMES = ("127.0.0.1", "localhost", "[::1]")


class Client:
    """One page's connection: its queue (bounded), flow-control window and counts."""

    def __init__(self, cid: int, ws: Any, origin: str, cfg: dict[str, Any], seq: int) -> None:
        self.id, self.ws, self.origin = cid, ws, origin
        self.queue: deque[tuple[bool, Any]] = deque()
        self.max_queue = int(cfg["client_queue"])
        self.window = max(2, math.ceil(cfg["client_window_s"] * cfg["frame_hz"]))
        self.wake = asyncio.Event()
        self.acked = seq  # frames up to the current one count as acknowledged
        self.sent_frames = self.dropped_frames = self.dropped_notes = 0
        self.bad: dict[str, int] = {}
        self.bucket = TokenBucket(cfg["message_rate"], cfg["message_burst"])
        self.pinned: str | None = None  # the end: sent when the queue has room again
        self.last_refusal_note = -math.inf
        self.connected = time.monotonic()

    def offer_frame(self, seq: int, data: bytes) -> None:
        if seq - self.acked > self.window or len(self.queue) >= self.max_queue:
            self.dropped_frames += 1
            return
        self.queue.append((True, data))
        self.wake.set()

    def offer_note(self, text: str, pinned: bool = False) -> None:
        if len(self.queue) >= self.max_queue + 16:  # room for notes beyond the frames' share
            self.dropped_notes += 1
            if pinned:
                self.pinned = text
            return
        self.queue.append((False, text))
        self.wake.set()

    def describe(self) -> dict[str, Any]:
        return {
            "id": self.id,
            "origin": self.origin,
            "sent_frames": self.sent_frames,
            "dropped_frames": self.dropped_frames,
            "dropped_notes": self.dropped_notes,
            "bad_messages": dict(self.bad),
            "queued": len(self.queue),
            "acked": self.acked,
        }


class Console:
    """The server's state: the session's description, recent data and events, the pages.

    ``cfg``: the console's settings as the hook hands them on (the keys of
    :class:`~myolearn.web.settings.ConsoleConfig`, with the token and
    ``loopback``, whether the address is a loopback one).
    """

    def __init__(self, cfg: dict[str, Any], region: SharedRegion) -> None:
        self.cfg, self.region = cfg, region
        self.info: dict[str, Any] | None = None
        self.rows = None
        self.decimator: Decimator | None = None
        self.history = np.empty((0, 1))
        self._hist_n = self._hist_at = 0
        self.pending: list[np.ndarray] = []
        self.seq = 0
        self.clients: dict[int, Client] = {}
        self.closed: deque[dict[str, Any]] = deque(maxlen=32)
        self._next_id = 1
        self.status: dict[str, Any] | None = None
        self.events: deque[dict[str, Any]] = deque(maxlen=100)
        self.ended: dict[str, Any] | None = None
        self.counts = {"plus": 0, "minus": 0}
        self.n = {
            "messages": 0,
            "rows_read": 0,
            "frames": 0,
            "http_refused": 0,
            "commands": 0,
            "commands_dropped": 0,
            "events": 0,
            "status": 0,
            "bad_total": 0,
            "dropped_frames": 0,
            "dropped_notes": 0,
            "http_timeouts": 0,
            "pages_disconnected": 0,
        }
        self._gone = {"dropped_frames": 0, "dropped_notes": 0}  # the closed pages' counts (totals only grow)
        self.stop_sent = False  # a page's stop was passed on: later commands are refused
        self.ws_refused = {"token": 0, "origin": 0, "host": 0}
        self.bad: dict[str, int] = {}
        self.stopping = asyncio.Event()
        self._last_frame = self._last_stats = self._last_rows = 0.0

    # -- the session ----------------------------------------------------------------------------------------
    def begin(self, msg: dict[str, Any]) -> None:
        self.info = msg["info"]
        self.layout = msg["layout"]
        n_cols = int(msg["n_cols"])
        self.rows = self.region.rows(n_cols)
        cells, idx = self.region.cells, self.region.index
        cells[idx["rows_r"]] = cells[idx["rows_w"]]  # rows of an earlier layout are not read
        rate = float(self.info["rate"])
        self.block = max(1, round(rate / self.cfg["stream_hz"]))
        last = [1 + g["col"] + i for g in self.layout if g["kind"] == "joint_state" for i in range(g["size"])]
        self.decimator = Decimator(n_cols, self.block, last)
        cap = math.ceil(self.cfg["history_s"] * rate / self.block) + 2
        self.history = np.empty((cap, n_cols))
        self._hist_n = self._hist_at = 0
        self.pending, self.status, self.ended = [], None, None
        self.events.clear()
        self.counts = {"plus": 0, "minus": 0}
        self.stop_sent = False
        for c in self.clients.values():
            c.queue.clear()
            c.acked = self.seq
            c.offer_note(self.hello(c))

    def hello(self, client: Client) -> str:
        info = self.info
        reward = (info or {}).get("parts", {}).get("reward", {}) if info else {}
        return json.dumps(
            {
                "type": "hello",
                "version": 1,
                "client": client.id,
                "session": info,
                "layout": self.layout if info else [],
                "stream_hz": (info["rate"] / self.block) if info else None,
                "frame_hz": self.cfg["frame_hz"],
                "window_s": self.cfg["window_s"],
                "ack_every": self.cfg["ack_every"],
                "status": self.status,
                "events": list(self.events),
                "ended": self.ended,
                "counts": self.counts,
                "seq": self.seq,
                "human": bool(reward.get("human", False)),
                "press": float(reward.get("press", 0.5)),
            }
        )

    def history_rows(self) -> np.ndarray:
        n, cap = self._hist_n, len(self.history)
        if n < cap:
            return self.history[:n].copy()
        return np.concatenate([self.history[self._hist_at :], self.history[: self._hist_at]])

    def _remember(self, rows: np.ndarray) -> None:
        cap = len(self.history)
        for r in rows[-cap:]:
            self.history[self._hist_at] = r
            self._hist_at = (self._hist_at + 1) % cap
            self._hist_n = min(cap, self._hist_n + 1)

    # -- the pump -------------------------------------------------------------------------------------------
    def tick(self, now: float, final: bool = False) -> None:
        if self.rows is not None:
            rows = self.rows.take()
            if len(rows):
                self.n["rows_read"] += len(rows)
                self._last_rows = now
                self._thinned(self.decimator.push(rows))
            elif now - self._last_rows > 0.2:  # the stream paused: show its last steps too
                self._thinned(self.decimator.flush())
        for kind, raw in self.region.msg.take():
            try:
                msg = json.loads(raw)
            except ValueError:  # (the hook writes JSON; a torn record is skipped, not fatal)
                continue
            if kind == MSG_END:
                self._thinned(self.decimator.flush() if self.decimator else np.empty((0, 1)))
                self.flush(now)
                self.ended = {"type": "end", **msg}
                text = json.dumps(self.ended)
                for c in self.clients.values():
                    c.offer_note(text, pinned=True)
                continue
            if kind == MSG_EVENT:
                self.n["events"] += 1
                note = {"type": "event", **msg}
                self.events.append(note)
            elif kind == MSG_STATUS:
                self.n["status"] += 1
                self.status = msg
                note = {"type": "status", **msg}
            else:
                continue
            self.broadcast(json.dumps(note))
        if self.pending and (final or now - self._last_frame >= 1.0 / self.cfg["frame_hz"]):
            self.flush(now)
        if final or now - self._last_stats >= 0.25:
            self._last_stats = now
            self.region.write_stats(self.stats())

    def _thinned(self, out: np.ndarray) -> None:
        if len(out):
            self._remember(out)
            self.pending.append(out)

    def flush(self, now: float) -> None:
        if not self.pending:
            return
        rows = np.concatenate(self.pending) if len(self.pending) > 1 else self.pending[0]
        self.pending = []
        self.seq += 1
        self.n["frames"] += 1
        self._last_frame = now
        data = encode_frame(self.seq, rows)
        for c in self.clients.values():
            c.offer_frame(self.seq, data)

    def broadcast(self, text: str) -> None:
        for c in self.clients.values():
            c.offer_note(text)

    def stats(self) -> dict[str, Any]:
        clients = [c.describe() for c in self.clients.values()]
        out = dict(self.n)
        for k in ("dropped_frames", "dropped_notes"):
            out[k] = self._gone[k] + sum(c[k] for c in clients)
        out["ws_refused_total"] = sum(self.ws_refused.values())
        out.update(
            {
                "pid": os.getpid(),
                "pages": len(clients),
                "clients": clients,
                "closed_clients": list(self.closed),
                "ws_refused": dict(self.ws_refused),
                "bad_messages": dict(self.bad),
                "seq": self.seq,
                "presses": dict(self.counts),
                "ended": self.ended is not None,
                "begun": self.info is not None,
            }
        )
        return out

    # -- a page's messages ----------------------------------------------------------------------------------
    def refuse(self, client: Client, reason: str, detail: str, mid: Any = None) -> None:
        client.bad[reason] = client.bad.get(reason, 0) + 1
        self.bad[reason] = self.bad.get(reason, 0) + 1
        self.n["bad_total"] += 1
        now = time.monotonic()
        if reason != "flood" or now - client.last_refusal_note > 1.0:
            if reason == "flood":
                client.last_refusal_note = now
            client.offer_note(json.dumps({"type": "refused", "id": mid, "reason": reason, "detail": detail}))

    def handle(self, client: Client, raw: str | bytes) -> None:
        self.n["messages"] += 1
        if not client.bucket.take(time.monotonic()):
            self.refuse(client, "flood", f"more than {self.cfg['message_rate']:g} messages a second")
            return
        info = self.info or {}
        reward = info.get("parts", {}).get("reward", {}) if info else {}
        try:
            msg = parse_message(
                raw,
                stages=tuple(info.get("stages") or ()),
                human=bool(reward.get("human", False)),
                press=float(reward.get("press", 0.5)),
            )
        except Refused as e:
            self.refuse(client, e.reason, e.detail)
            return
        kind, mid = msg["type"], msg.get("id")
        if kind == "ack":
            if msg["seq"] <= self.seq:
                client.acked = max(client.acked, msg["seq"])
            return
        if self.info is None:
            self.refuse(client, "not allowed", "the session has not begun", mid)
            return
        if self.ended is not None:
            self.refuse(client, "not allowed", "the run has stopped", mid)
            return
        if self.stop_sent:
            self.refuse(client, "after stop", "the run is stopping: a stop was sent", mid)
            return
        value = msg.get("value", msg.get("text", msg.get("name")))
        cmd = dumps({"kind": kind, "value": value, "sent": time.monotonic(), "origin": f"console:{client.id}"})
        if not self.region.cmd.put(CMD, cmd):
            self.n["commands_dropped"] += 1
            self.refuse(client, "busy", "the session is not reading commands", mid)
            return
        self.n["commands"] += 1
        self.stop_sent = self.stop_sent or kind == "stop"
        client.offer_note(json.dumps({"type": "ack", "id": mid, "kind": kind, "value": value}))
        if kind == "press":
            self.counts["plus" if value > 0 else "minus"] += 1
            self.broadcast(json.dumps({"type": "pressed", "value": value, "counts": self.counts, "client": client.id}))

    # -- connections ----------------------------------------------------------------------------------------
    def token_ok(self, given: str | None) -> bool:
        return given is not None and hmac.compare_digest(given.encode(), self.cfg["token"].encode())

    def host_ok(self, host: str | None) -> bool:
        if not self.cfg["loopback"]:
            return True
        bound = self.cfg["host"]
        names = (*_LOOPBACK_NAMES, f"[{bound}]" if ":" in bound else bound)
        return host in {f"{n}:{self.cfg['port']}" for n in names}

    def origin_ok(self, origin: str | None, host: str | None) -> bool:
        if not origin:
            return False
        return origin == f"http://{host}" or origin in self.cfg["origins"]

    async def serve_client(self, ws: Any) -> None:
        from starlette.websockets import WebSocketDisconnect

        headers, query = ws.headers, parse_qs(ws.scope.get("query_string", b"").decode())
        host, origin = headers.get("host"), headers.get("origin")
        why = (
            "host"
            if not self.host_ok(host)
            else "token"
            if not self.token_ok((query.get("token") or [None])[0])
            else "origin"
            if not self.origin_ok(origin, host)
            else None
        )
        if why is not None or self.stopping.is_set():
            if why:
                self.ws_refused[why] += 1
            await ws.close(code=1008)  # before the handshake: HTTP 403
            return
        await ws.accept()
        client = Client(self._next_id, ws, origin or "", self.cfg, self.seq)
        self._next_id += 1
        self.clients[client.id] = client
        client.offer_note(self.hello(client))
        if self.info is not None and self._hist_n:
            client.queue.append((True, encode_frame(0, self.history_rows())))
        sender = asyncio.create_task(self._send(client))
        try:
            while True:
                m = await ws.receive()
                if m["type"] == "websocket.disconnect":
                    if m.get("code") == 1009:  # over MAX_FRAME: the protocol closed it unread
                        self.refuse(client, "too big", f"a message over {MAX_FRAME} bytes closes the connection")
                    break
                try:
                    self.handle(client, m["text"] if m.get("text") is not None else m.get("bytes") or b"")
                except Exception as e:  # noqa: BLE001 - a message never ends the server with a traceback
                    self.refuse(client, "error", type(e).__name__)
                if sum(client.bad.values()) > self.cfg["max_bad"]:  # refused messages, whatever their reasons
                    self.n["pages_disconnected"] += 1
                    await ws.close(code=1008, reason="too many refused messages")
                    break
        except WebSocketDisconnect:
            pass
        finally:
            sender.cancel()
            self.clients.pop(client.id, None)
            gone = client.describe()
            for k in self._gone:
                self._gone[k] += gone[k]
            self.closed.append(gone)

    async def _send(self, client: Client) -> None:
        try:
            while True:
                await client.wake.wait()
                client.wake.clear()
                while client.queue:
                    binary, data = client.queue.popleft()
                    if binary:
                        await client.ws.send_bytes(data)
                        client.sent_frames += 1
                    else:
                        await client.ws.send_text(data)
                if client.pinned is not None:
                    text, client.pinned = client.pinned, None
                    await client.ws.send_text(text)
        except asyncio.CancelledError:
            raise
        except Exception:  # noqa: BLE001 - the page went away: its receiver ends the connection
            return

    async def drain(self, timeout: float) -> None:
        deadline = time.monotonic() + timeout
        while any(c.queue or c.pinned for c in self.clients.values()) and time.monotonic() < deadline:
            await asyncio.sleep(0.01)
        for c in list(self.clients.values()):
            try:  # a frozen page never takes the close frame: do not wait for it
                await asyncio.wait_for(c.ws.close(code=1001, reason="the console has closed"), 0.5)
            except Exception:  # noqa: BLE001 - already gone, or frozen
                pass
