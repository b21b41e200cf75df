"""One ring of records in shared memory: one producer, one consumer, no lock (:class:`Ring`).

A record is an 8-byte header (its length in bytes, a ``kind`` of the caller's, each a uint32) and its bytes,
padded to 8. Records lie back to back, each on 8 bytes, and never wrap: one that does not fit before the
ring's end starts at its start, and the producer notes where it skipped in a shared cell. (A header left at
the skip would not do: the record at the start may cover it. One cell is enough: a record can skip only
once the consumer has passed the skip before, its bytes being the lap after that skip's.)

Positions are absolute (bytes since the start, int64) in three shared cells, each on a cache line of its
own: the producer's (how far it has published), the consumer's (how far it has read and freed), the
last skip's. The producer stores its position after a record's bytes and the consumer its own after it
has copied a record out; x86-64 keeps stores in program order (TSO), which is what makes a published
position imply its record. Where that is not enough (a weakly ordered CPU, or data that must not be
lost), the two sides tell each other their positions through a pipe instead (``told``: a system call is a
full memory barrier): the consumer reads up to the position it was told (:meth:`Ring.records` with
``upto``) and the producer frees up to the position it was told (:meth:`Ring.freed_to`).

The producer never overwrites what the consumer has not freed: :meth:`Ring.reserve` returns None when the
room is not there yet, and the producer decides whether to drop the record (the console: nothing may make
the loop wait) or to wait for the consumer (the recorder: nothing handed over may be lost).
"""

from __future__ import annotations

import mmap
import os
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np

__all__ = ["Ring", "shared_file", "map_shared", "shm_path", "pad8", "CONTROL"]

CONTROL = 4096  # bytes before the records of a ring with a control page of its own (Ring.create)
_LINE = 8  # int64s between two cells (a cache line)
_W, _R, _S = 0, 1, 2  # the cells: published, freed, the last skip


def pad8(n: int) -> int:
    """``n`` rounded up to a multiple of 8 (bytes)."""
    return (n + 7) & ~7


def shm_path(prefix: str) -> Path:
    """A new file name in ``/dev/shm`` (else the temporary folder): ``PREFIX-PID-NS``."""
    base = Path("/dev/shm") if Path("/dev/shm").is_dir() else Path(tempfile.gettempdir())
    return base / f"{prefix}-{os.getpid()}-{time.monotonic_ns()}"


def shared_file(prefix: str, size: int) -> Path:
    """A new file of ``size`` bytes for shared memory (:func:`shm_path`), readable by this user only.

    Its blocks are allocated now (``posix_fallocate``): where there is no room, an OSError naming the
    file (its ``filename``) is raised here and the file removed, rather than a SIGBUS at a first write in
    a real-time loop.
    """
    path = shm_path(prefix)
    fd = os.open(path, os.O_CREAT | os.O_EXCL | os.O_RDWR, 0o600)
    try:
        if hasattr(os, "posix_fallocate"):
            os.posix_fallocate(fd, 0, size)
        os.ftruncate(fd, size)
    except OSError as e:
        path.unlink(missing_ok=True)
        raise OSError(e.errno, e.strerror, str(path)) from e
    except BaseException:
        path.unlink(missing_ok=True)
        raise
    finally:
        os.close(fd)
    return path


def map_shared(path: str | os.PathLike, size: int, touch: bool = False) -> mmap.mmap:
    """``size`` bytes of ``path`` mapped shared and populated (no page faults later); ``touch``: every page
    also written once now (mapped for writing: no write fault in a hot path)."""
    flags = mmap.MAP_SHARED | getattr(mmap, "MAP_POPULATE", 0)
    with open(path, "r+b") as f:
        mm = mmap.mmap(f.fileno(), size, flags=flags)
    if touch:
        np.frombuffer(mm, dtype=np.uint8)[:: mmap.PAGESIZE] = 0
    return mm


class Ring:
    """A single-producer single-consumer ring of records over ``buf`` (see the module docstring).

    Parameters
    ----------
    buf : the records' bytes (uint8, shared; a multiple of 8 bytes, fewer than 2**32).
    cells : the three positions (int64, shared; any stride): published, freed, the last skip.
    told : the positions travel through a pipe (the module docstring): :meth:`reserve` does not read the
        consumer's cell, and :meth:`records` needs ``upto``.

    One object may serve as both ends (a test), or each process has its own over the same memory.
    """

    def __init__(self, buf: np.ndarray, cells: np.ndarray, told: bool = False) -> None:
        if buf.dtype != np.uint8 or buf.ndim != 1 or buf.size % 8 or not 16 <= buf.size < 2**32:
            raise ValueError(f"a ring's buffer must be uint8, a multiple of 8 bytes in [16, 2**32), got {buf.size}")
        if cells.dtype != np.int64 or cells.size < 3:
            raise ValueError("a ring needs three int64 cells (published, freed, the last skip)")
        self.capacity = int(buf.size)
        self.buf = buf
        self._hdr = buf.view(np.uint32)
        self._cells = cells
        self.told = bool(told)
        self.head = int(cells[_W])  # the producer's: where its next record goes
        self.freed = int(cells[_R])  # the producer's: the consumer's position, as last known
        self.tail = int(cells[_R])  # the consumer's: its next record
        self._start = -1  # the reserved record's position
        self._read = self.tail

    @classmethod
    def create(cls, mm: mmap.mmap, capacity: int, offset: int = 0, told: bool = False) -> Ring:
        """A ring of ``capacity`` bytes in ``mm`` at ``offset``, its cells in a control page of its own
        (:data:`CONTROL` bytes, then the records): :meth:`footprint` bytes in all."""
        cells = np.frombuffer(mm, dtype=np.int64, count=3 * _LINE, offset=offset)[::_LINE]
        buf = np.frombuffer(mm, dtype=np.uint8, count=capacity, offset=offset + CONTROL)
        return cls(buf, cells, told)

    @staticmethod
    def footprint(capacity: int) -> int:
        """The bytes :meth:`create` uses for a ring of ``capacity`` bytes."""
        return CONTROL + int(capacity)

    @staticmethod
    def size_of(nbytes: int) -> int:
        """The ring bytes a record of ``nbytes`` bytes takes (its header, its bytes padded to 8)."""
        return 8 + pad8(nbytes)

    def release_memory(self) -> None:
        """Drop the views of the shared memory (so that its mapping may be closed)."""
        del self.buf, self._hdr, self._cells

    # -- the producer -------------------------------------------------------------------------------------
    def _place(self, n: int) -> tuple[int, int]:
        """(where a record of ``n`` ring bytes goes, the consumer's position it needs)."""
        head = self.head
        off = head % self.capacity
        if off + n <= self.capacity:
            return head, head + n - self.capacity
        start = head + self.capacity - off  # the next lap: its bytes were last used a lap before, and of those
        # only the records up to the head are there (a record that skips to the start needs at most the ring empty)
        return start, min(start + n - self.capacity, head)

    def reserve(self, nbytes: int) -> int | None:
        """Room for a record of ``nbytes`` bytes: the offset in :attr:`buf` to write its bytes at, then
        :meth:`commit` it; None while the consumer has not freed the room (nothing changes)."""
        n = self.size_of(nbytes)
        if n > self.capacity:
            raise ValueError(f"a record of {nbytes} bytes does not fit a ring of {self.capacity} bytes")
        start, need = self._place(n)
        if need > self.freed:
            if not self.told:
                self.freed = int(self._cells[_R])
            if need > self.freed:
                return None
        self._start = start
        return start % self.capacity + 8

    def commit(self, kind: int, nbytes: int) -> int:
        """Publish the reserved record (``kind``: 0 to 2**32 - 1, ``nbytes`` bytes written); the position
        after it (what a ``told`` consumer is to be told)."""
        start, head = self._start, self.head
        if start < 0:
            raise RuntimeError("commit without a reserve")
        hdr = self._hdr
        if start != head:  # skipped to the start: said before the record is published
            self._cells[_S] = head
        o = start % self.capacity // 4
        hdr[o] = nbytes
        hdr[o + 1] = kind
        self.head = end = start + self.size_of(nbytes)
        self._start = -1
        self._cells[_W] = end  # publish: after the record's bytes
        return end

    def put(self, kind: int, data: bytes) -> bool:
        """Copy ``data`` in as one record; False (nothing written) when there is no room (or it is larger
        than the ring)."""
        if self.size_of(len(data)) > self.capacity:
            return False
        o = self.reserve(len(data))
        if o is None:
            return False
        self.buf[o : o + len(data)] = np.frombuffer(data, dtype=np.uint8)
        self.commit(kind, len(data))
        return True

    def freed_to(self, position: int) -> None:
        """The consumer has freed every record before ``position`` (a ``told`` ring's producer is told so)."""
        if position > self.freed:
            self.freed = int(position)

    # -- the consumer -------------------------------------------------------------------------------------
    def published(self) -> int:
        """The producer's published position (its cell)."""
        return int(self._cells[_W])

    def pending(self) -> bool:
        """Whether records are published that the consumer has not freed."""
        return int(self._cells[_W]) != int(self._cells[_R])

    def records(self, upto: int | None = None) -> Iterator[tuple[int, int, int]]:
        """``(kind, offset in buf, length)`` of each record published before ``upto`` (default: the producer's
        cell) and not yet read, oldest first; their bytes stay until :meth:`release`."""
        if upto is None:
            if self.told:
                raise ValueError("a told ring's consumer reads up to the position it was told: give upto")
            upto = int(self._cells[_W])
        cap, hdr, r = self.capacity, self._hdr, self._read
        skip = int(self._cells[_S]) or -1  # read after the position: a skip before it is there (none at 0)
        while r < upto:
            off = r % cap
            if r == skip:
                r += cap - off
                continue
            n = int(hdr[off // 4])
            r += 8 + pad8(n)
            self._read = r
            yield int(hdr[off // 4 + 1]), off + 8, n
        self._read = r

    def release(self) -> int:
        """Free every record read so far (the producer may overwrite them); the consumer's position."""
        self.tail = self._read
        self._cells[_R] = self.tail
        return self.tail

    def take(self, limit: int = 1 << 30) -> list[tuple[int, bytes]]:
        """Copies of the records published and not yet read (at most ``limit``), oldest first, as
        ``(kind, bytes)``, freed."""
        out = []
        if int(self._cells[_W]) != self._read:
            for kind, o, n in self.records():
                out.append((kind, bytes(self.buf[o : o + n])))
                if len(out) >= limit:
                    break
        self.release()
        return out
