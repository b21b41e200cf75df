"""ROS 2 messages of a recording: which type each stream kind uses, building them, decoding them.

=====================  ====================================  =========================================
stream kind            ROS 2 type                            content
=====================  ====================================  =========================================
``"joint_state"``      ``sensor_msgs/msg/JointState``        names; positions (rad), velocities
                                                             (rad/s), efforts (the arm's unit)
``"array"``            ``std_msgs/msg/Float64MultiArray``    float64 values; the layout's dimension
                                                             label names the channels, comma separated
``"image"``            ``sensor_msgs/msg/Image``             an RGB frame (``rgb8``), or with a
                                                             compression ``CompressedImage`` encoded
                                                             by the writer
``"compressed_image"`` ``sensor_msgs/msg/CompressedImage``   a frame encoded elsewhere (JPEG or PNG
                                                             bytes, copied as they are)
``"event"``            ``std_msgs/msg/String``               a text (a cue, a key press)
=====================  ====================================  =========================================

Stamps are integer nanoseconds (``round(t * 1e9)`` of the recorder's seconds).
"""

from __future__ import annotations

import io
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = [
    "Message",
    "MSGTYPES",
    "COMPRESSIONS",
    "typestore",
    "msgtype",
    "build",
    "decode",
    "image_format",
    "decode_frame",
    "to_ns",
]

MSGTYPES = {
    "joint_state": "sensor_msgs/msg/JointState",
    "array": "std_msgs/msg/Float64MultiArray",
    "image": "sensor_msgs/msg/Image",
    "compressed_image": "sensor_msgs/msg/CompressedImage",
    "event": "std_msgs/msg/String",
}
"""The ROS 2 type of each stream kind (``"image"`` with a compression is a ``CompressedImage``)."""

COMPRESSIONS = {"jpeg": ("JPEG", {"quality": 90}), "png": ("PNG", {"compress_level": 1})}
"""The writer's encodings of raw frames: PIL format and options (JPEG quality 90, lossy; PNG lossless)."""

_MAGIC = {"jpeg": b"\xff\xd8\xff", "png": b"\x89PNG\r\n\x1a\n"}

_TYPES = None


def typestore():
    """The ROS 2 Humble type store of ``rosbags`` (built once per process)."""
    global _TYPES
    if _TYPES is None:
        from rosbags.typesys import Stores, get_typestore

        _TYPES = get_typestore(Stores.ROS2_HUMBLE)
    return _TYPES


def to_ns(t: float) -> int:
    """Seconds -> integer nanoseconds, as stamps are stored."""
    return int(round(t * 1e9))


def msgtype(kind: str, compression: str | None = None) -> str:
    """The ROS 2 type name of a stream of ``kind`` (an ``"image"`` stream with a compression: CompressedImage)."""
    return MSGTYPES["compressed_image"] if kind == "image" and compression else MSGTYPES[kind]


def image_format(data: bytes | memoryview | np.ndarray) -> str | None:
    """``"jpeg"`` or ``"png"`` from an encoded frame's first bytes (its magic number), else None."""
    head = bytes(memoryview(data)[:8])
    for fmt, magic in _MAGIC.items():
        if head.startswith(magic):
            return fmt
    return None


def _header(t: float):
    T = typestore().types
    ns = to_ns(t)
    return T["std_msgs/msg/Header"](
        stamp=T["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9), frame_id=""
    )


def build(kind: str, labels: str | None, t: float, meta: Any, payload: Any, compression: str | None = None):
    """The ROS 2 message for one recorded item at ``t`` (s).

    ``meta``: joint names (joint_state), the text (event), the format ``"jpeg"`` / ``"png"``
    (compressed_image) or None; ``payload``: float64 values (array), ``(position, velocity, effort)``
    (joint_state), an h x w x 3 uint8 frame (image), the encoded bytes as uint8 (compressed_image), or
    None (event). ``labels``: an array's channel names, comma separated.
    """
    T = typestore().types
    if kind == "joint_state":
        pos, vel, eff = payload
        return T["sensor_msgs/msg/JointState"](
            header=_header(t), name=list(meta), position=pos, velocity=vel, effort=eff
        )
    if kind == "array":
        dim = T["std_msgs/msg/MultiArrayDimension"](label=labels or "", size=len(payload), stride=len(payload))
        return T["std_msgs/msg/Float64MultiArray"](
            layout=T["std_msgs/msg/MultiArrayLayout"](dim=[dim], data_offset=0), data=payload
        )
    if kind == "compressed_image":
        raw = payload if isinstance(payload, np.ndarray) else np.frombuffer(payload, dtype=np.uint8)
        return T["sensor_msgs/msg/CompressedImage"](
            header=_header(t), format=str(meta), data=raw.view(np.uint8).reshape(-1)
        )
    if kind == "image" and compression:
        from PIL import Image

        fmt, options = COMPRESSIONS[compression]
        out = io.BytesIO()
        Image.fromarray(np.ascontiguousarray(payload), mode="RGB").save(out, format=fmt, **options)
        # image_transport's convention for the format: "<raw encoding>; <format> compressed <encoding>"
        return T["sensor_msgs/msg/CompressedImage"](
            header=_header(t),
            format=f"rgb8; {compression} compressed rgb8",
            data=np.frombuffer(out.getbuffer(), dtype=np.uint8),
        )
    if kind == "image":
        h, w = payload.shape[:2]
        return T["sensor_msgs/msg/Image"](
            header=_header(t), height=h, width=w, encoding="rgb8", is_bigendian=0, step=w * 3, data=payload.reshape(-1)
        )
    if kind == "event":
        return T["std_msgs/msg/String"](data=str(meta))
    raise ValueError(f"kind must be one of {sorted(MSGTYPES)}, got {kind!r}")


def decode_frame(data: bytes | np.ndarray) -> np.ndarray:
    """An encoded JPEG or PNG frame -> height x width x 3 uint8 RGB."""
    from PIL import Image

    raw = data.tobytes() if isinstance(data, np.ndarray) else bytes(data)
    with Image.open(io.BytesIO(raw)) as im:
        return np.asarray(im.convert("RGB"))


def decode(type_name: str, msg, frames: bool = True) -> tuple[str, Any, list[str] | None]:
    """A deserialised ROS message -> ``(kind, data, labels)`` as plain values.

    ``data``: a float64 vector (array), ``{"name", "position", "velocity", "effort"}`` (joint_state), an
    h x w x 3 uint8 RGB frame (image; a CompressedImage decoded, unless ``frames`` is False: then
    ``{"format": str, "data": bytes}``), the text (event), or the message itself (kind ``"other"``).
    ``labels``: an array's channel names (None where the layout has none).
    """
    if type_name.endswith("/JointState"):
        return (
            "joint_state",
            {
                "name": list(msg.name),
                "position": np.asarray(msg.position, dtype=np.float64),
                "velocity": np.asarray(msg.velocity, dtype=np.float64),
                "effort": np.asarray(msg.effort, dtype=np.float64),
            },
            None,
        )
    if type_name.endswith("/Float64MultiArray"):
        lab = msg.layout.dim[0].label if msg.layout.dim else ""
        return "array", np.asarray(msg.data, dtype=np.float64), (lab.split(",") if lab else None)
    if type_name.endswith("/CompressedImage"):
        data = np.asarray(msg.data, dtype=np.uint8)
        if not frames:
            return "image", {"format": str(msg.format), "data": data.tobytes()}, None
        return "image", decode_frame(data), None
    if type_name.endswith("/Image"):
        if msg.encoding not in ("rgb8", "bgr8", "mono8"):
            raise ValueError(f"an Image of encoding {msg.encoding!r} (only rgb8, bgr8 and mono8 are read)")
        ch = 1 if msg.encoding == "mono8" else 3
        rows = np.asarray(msg.data, dtype=np.uint8).reshape(msg.height, msg.step)
        frame = rows[:, : msg.width * ch].reshape(msg.height, msg.width, ch)
        if msg.encoding == "bgr8":
            frame = frame[:, :, ::-1]
        elif ch == 1:
            frame = np.repeat(frame, 3, axis=2)
        return "image", np.ascontiguousarray(frame), None
    if type_name.endswith("/String"):
        return "event", str(msg.data), None
    return "other", msg, None


@dataclass(frozen=True)
class Message:
    """One played-back message.

    ``topic``; ``t``: its stamp in s; ``kind``: ``"array"``, ``"joint_state"``, ``"image"``, ``"event"``
    or ``"other"``; ``data``: see :func:`decode`; ``labels``: an array's channel names; ``ns``: the
    stamp in integer ns, exactly as stored.
    """

    topic: str
    t: float
    kind: str
    data: Any
    labels: list[str] | None = None
    ns: int = 0
