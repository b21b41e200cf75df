"""Messages over a pipe or socket: a tag byte, the body's length (4 bytes, little-endian), the body.

A writer sends whole frames (:func:`frame`, :func:`send_frame`); a reader feeds whatever each read returns
to a :class:`Frames` and gets the complete frames back, in order. A length over the reader's limit (a
corrupt or foreign stream: waiting for its body could take gigabytes) raises :class:`FrameError` at once;
so does :meth:`Frames.end` when the stream ended inside a frame (a writer that died mid-message).
"""

from __future__ import annotations

import os

__all__ = ["frame", "send_frame", "Frames", "FrameError", "MAX_FRAME", "HEADER"]

HEADER = 5  # bytes before a frame's body: its tag, its length
MAX_FRAME = 64 << 20  # bytes of a body, unless a reader says otherwise


class FrameError(ValueError):
    """A frame longer than its reader's limit, or a stream that ended inside a frame."""


def frame(tag: bytes, body: bytes = b"", limit: int = MAX_FRAME) -> bytes:
    """One frame: ``tag`` (one byte), the length of ``body`` (at most ``limit`` bytes), ``body``."""
    if len(tag) != 1:
        raise ValueError(f"a frame's tag is one byte, got {tag!r}")
    if len(body) > limit:
        raise FrameError(f"a {tag!r} frame of {len(body)} bytes is over the limit of {limit} bytes")
    return tag + len(body).to_bytes(4, "little") + body


def send_frame(fd: int, tag: bytes, body: bytes = b"") -> bool:
    """Write one frame to ``fd`` (whole, however many writes it takes); False when the other end has gone."""
    data = memoryview(frame(tag, body))
    try:
        while data:
            data = data[os.write(fd, data) :]
    except OSError:  # a broken pipe: the reader has gone (killed), nobody to tell
        return False
    return True


class Frames:
    """The complete frames in a byte stream read piecemeal, from ``source`` (named in errors).

    ``feed(chunk)`` returns the frames the chunk completed as ``(tag, body)`` pairs (``body``: bytes);
    the bytes of an incomplete frame wait for the next chunk (:attr:`pending`).
    """

    def __init__(self, source: str, limit: int = MAX_FRAME) -> None:
        self.source, self.limit = source, int(limit)
        self._buf = bytearray()

    @property
    def pending(self) -> int:
        """Bytes received of a frame not yet complete."""
        return len(self._buf)

    def feed(self, chunk: bytes) -> list[tuple[bytes, bytes]]:
        buf = self._buf
        buf += chunk
        out, at = [], 0
        while len(buf) - at >= HEADER:
            n = int.from_bytes(buf[at + 1 : at + HEADER], "little")
            if n > self.limit:
                tag = bytes(buf[at : at + 1])
                raise FrameError(
                    f"{self.source}: a {tag!r} frame of {n} bytes is over the limit of {self.limit} bytes "
                    "(a corrupt stream, or not one of frames)"
                )
            end = at + HEADER + n
            if len(buf) < end:
                break
            out.append((bytes(buf[at : at + 1]), bytes(buf[at + HEADER : end])))
            at = end
        del buf[:at]
        return out

    def end(self) -> None:
        """The stream has ended (EOF): raises :class:`FrameError` if it ended inside a frame."""
        if self._buf:
            have = len(self._buf)
            if have < HEADER:
                raise FrameError(f"{self.source}: the stream ended {have} bytes into a frame's 5-byte header")
            n = int.from_bytes(self._buf[1:HEADER], "little")
            raise FrameError(
                f"{self.source}: the stream ended {have - HEADER} bytes into a {bytes(self._buf[:1])!r} frame "
                f"of {n} bytes (truncated)"
            )
