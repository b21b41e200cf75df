"""The shared memory between the control loop's process and the console's server process.

One file in ``/dev/shm`` (unlinked as soon as both processes have mapped
it) holds, in this order:

=================  =====================================================================
region             what
=================  =====================================================================
control page       the ring positions (three for each byte ring, two for the rows), the
                   statistics' sequence number and length,
                   and six counts (pages open, frames dropped, messages refused, HTTP
                   requests and WebSockets refused, connections timed out),
                   each an int64 on a cache line of its own
statistics         the server's last statistics (JSON), behind a sequence lock
messages           a :class:`~myolearn.processes.Ring`, loop -> server: events, status, end
commands           a :class:`~myolearn.processes.Ring`, server -> loop: the pages' requests
rows               a :class:`RowRing`, loop -> server: one float64 row per step
=================  =====================================================================

Every ring has one writer and one reader (single producer, single
consumer) and no lock: the writer publishes a record by storing its write
position after the record's bytes; the reader stores its read position
after it has copied a record out. A writer never overwrites what the reader
has not read: when a ring is full the record is dropped and counted, so
neither side ever waits for the other. Positions are absolute (bytes or
rows since the start) in int64 cells written with single aligned 8-byte
stores. x86-64 keeps stores in program order (TSO), which is what makes a
published position imply its record; on weakly ordered CPUs (ARM) a
reader could in principle see a position before the record's last bytes
(a display glitch, not a fault). Everything is touched when created, so
neither process takes a page fault in its hot path.
"""

from __future__ import annotations

import json
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..processes import Ring, map_shared, shared_file

__all__ = ["Layout", "RowRing", "SharedRegion"]

_LINE = 64  # bytes between control cells (one cache line each)
_CELLS = (
    "rows_w",
    "rows_r",
    "msg_w",
    "msg_r",
    "msg_skip",
    "cmd_w",
    "cmd_r",
    "cmd_skip",
    "stats_seq",
    "stats_len",
    "pages",
    "dropped_frames",
    "refused",
    "http_refused",
    "ws_refused",
    "timeouts",
)
_COUNTS = (  # (cell and the key of counts(), the key in the server's statistics)
    ("pages", "pages"),
    ("dropped_frames", "dropped_frames"),
    ("refused", "bad_total"),
    ("http_refused", "http_refused"),
    ("ws_refused", "ws_refused_total"),
    ("timeouts", "http_timeouts"),
)


@dataclass(frozen=True)
class Layout:
    """Sizes of the shared regions in bytes (each a multiple of 4096)."""

    stats_bytes: int = 1 << 16
    msg_bytes: int = 1 << 20
    cmd_bytes: int = 1 << 16
    rows_bytes: int = 8 << 20

    def __post_init__(self) -> None:
        for name in ("stats_bytes", "msg_bytes", "cmd_bytes", "rows_bytes"):
            v = getattr(self, name)
            if not isinstance(v, int) or v < 4096 or v % 4096:
                raise ValueError(f"console shared memory: {name} must be a multiple of 4096 bytes >= 4096, got {v!r}")

    @property
    def offsets(self) -> dict[str, int]:
        o = {"control": 0, "stats": 4096}
        o["msg"] = o["stats"] + self.stats_bytes
        o["cmd"] = o["msg"] + self.msg_bytes
        o["rows"] = o["cmd"] + self.cmd_bytes
        o["end"] = o["rows"] + self.rows_bytes
        return o

    @property
    def total(self) -> int:
        return self.offsets["end"]

    def to_json(self) -> dict[str, int]:
        return {
            "stats_bytes": self.stats_bytes,
            "msg_bytes": self.msg_bytes,
            "cmd_bytes": self.cmd_bytes,
            "rows_bytes": self.rows_bytes,
        }


class SharedRegion:
    """The mapped file: created (``create=True``, by the hook) or opened (by the server)."""

    def __init__(self, layout: Layout, path: str | os.PathLike | None = None, create: bool = False) -> None:
        self.layout = layout
        if create:
            path = shared_file("myolearn-console", layout.total)
        if path is None:
            raise ValueError("SharedRegion: a path is needed to open an existing region")
        self.path = Path(path)
        self.mm = map_shared(self.path, layout.total, touch=create)  # created: every page mapped for writing now
        self.bytes = np.frombuffer(self.mm, dtype=np.uint8)
        self.cells = np.frombuffer(self.mm, dtype=np.int64, count=len(_CELLS) * _LINE // 8)[:: _LINE // 8]
        self.index = {name: i for i, name in enumerate(_CELLS)}
        off = layout.offsets
        self.msg = self._ring(off["msg"], layout.msg_bytes, "msg_w")
        self.cmd = self._ring(off["cmd"], layout.cmd_bytes, "cmd_w")

    def _ring(self, offset: int, nbytes: int, first: str) -> Ring:
        """A byte ring (``kind`` 1-254, bytes) whose cells are ``first`` and the two after it (written, read,
        skipped): when it is full a record is dropped (:meth:`Ring.put` returns False), nobody waits."""
        i = self.index[first]
        return Ring(self.bytes[offset : offset + nbytes], self.cells[i : i + 3])

    def unlink(self) -> None:
        self.path.unlink(missing_ok=True)

    def rows(self, n_cols: int) -> RowRing:
        """The row ring for rows of ``n_cols`` float64 values."""
        off = self.layout.offsets["rows"]
        return RowRing(self, off, self.layout.rows_bytes, n_cols)

    # -- statistics (server writes, hook reads), a sequence lock ---------------------------------------------
    def write_stats(self, stats: dict[str, Any]) -> bool:
        """Publish the server's statistics (JSON); False when they do not fit (not written)."""
        raw = json.dumps(stats, separators=(",", ":")).encode()
        if len(raw) > self.layout.stats_bytes:
            return False
        seq, ln = self.index["stats_seq"], self.index["stats_len"]
        o = self.layout.offsets["stats"]
        self.cells[seq] += 1  # odd: being written
        self.bytes[o : o + len(raw)] = np.frombuffer(raw, dtype=np.uint8)
        self.cells[ln] = len(raw)
        self.cells[seq] += 1  # even: consistent
        for name, key in _COUNTS:
            self.cells[self.index[name]] = int(stats.get(key, 0))
        return True

    def counts(self) -> dict[str, int]:
        """The server's six counts (pages open, frames dropped, messages refused, HTTP requests refused,
        WebSockets refused, connections timed out): six reads, no parsing."""
        return {name: int(self.cells[self.index[name]]) for name, _ in _COUNTS}

    def read_stats(self, tries: int = 100) -> dict[str, Any] | None:
        """The server's last published statistics, or None if it has published none."""
        seq, ln = self.index["stats_seq"], self.index["stats_len"]
        o = self.layout.offsets["stats"]
        for _ in range(tries):
            s1 = int(self.cells[seq])
            if s1 == 0:
                return None
            if s1 % 2:
                time.sleep(0.0001)
                continue
            n = int(self.cells[ln])
            raw = bytes(self.bytes[o : o + n])
            if int(self.cells[seq]) == s1:
                return json.loads(raw)
        return None

    def close(self) -> None:
        for ring in (self.msg, self.cmd):
            ring.release_memory()
        del self.cells, self.bytes
        try:
            self.mm.close()
        except BufferError:  # a view still alive somewhere (a traceback): the process exit unmaps it
            pass


class RowRing:
    """Fixed rows of ``n_cols`` float64 in a ring (``capacity`` rows), one writer, one reader.

    The writer fills :meth:`slot` and then :meth:`publish` es it; the reader
    copies rows out with :meth:`take`. ``slot`` returns None when the ring
    is full (the reader is behind by the whole ring).
    """

    def __init__(self, region: SharedRegion, offset: int, nbytes: int, n_cols: int) -> None:
        if n_cols < 1:
            raise ValueError(f"a row needs at least one column, got {n_cols}")
        self.n_cols = n_cols
        self.capacity = nbytes // (8 * n_cols)
        if self.capacity < 2:
            raise ValueError(
                f"console shared memory: {nbytes} bytes hold fewer than 2 rows of {n_cols} values; raise rows_bytes"
            )
        self.rows = np.frombuffer(region.mm, dtype=np.float64, count=self.capacity * n_cols, offset=offset).reshape(
            self.capacity, n_cols
        )
        self._cells = region.cells
        self._w, self._r = region.index["rows_w"], region.index["rows_r"]

    @property
    def written(self) -> int:
        return int(self._cells[self._w])

    def take(self, limit: int | None = None) -> np.ndarray:
        """A copy of the rows published and not yet read (oldest first), freeing them."""
        w = int(self._cells[self._w])
        r = int(self._cells[self._r])
        if limit is not None:
            w = min(w, r + limit)
        if w <= r:
            return np.empty((0, self.n_cols))
        a, b = r % self.capacity, w % self.capacity
        if a < b:
            out = self.rows[a:b].copy()
        else:  # wrapped (or the whole ring)
            out = np.concatenate([self.rows[a:], self.rows[:b]])
        self._cells[self._r] = w
        return out
