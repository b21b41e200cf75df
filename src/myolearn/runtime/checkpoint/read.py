"""Reading a checkpoint: the archive, its metadata and arrays, every check before anything is used."""

from __future__ import annotations

import io
import json
import os
import zipfile
import zlib
from pathlib import Path
from typing import Any

import numpy as np

from ...learn import LEARNERS
from .format import _META, DEFAULT_NAME, FORMAT, SUPPORTED_VERSIONS, CheckpointError, _check_digest


def _read_archive(path: Path) -> dict[str, np.ndarray]:
    """Every entry of the npz, read without pickle (CRCs checked by zipfile)."""
    if not path.is_file():
        raise CheckpointError(path, "no such file" if not path.exists() else "is not a file")
    try:
        raw = path.read_bytes()
    except OSError as e:
        raise CheckpointError(path, f"cannot be read ({e})") from e
    if not raw.startswith(b"PK\x03\x04"):
        kind = (
            "an empty file"
            if not raw
            else ("a single .npy array" if raw.startswith(b"\x93NUMPY") else "not a zip archive")
        )
        raise CheckpointError(path, f"not a myolearn checkpoint ({kind}, not an .npz archive)")
    arrays: dict[str, np.ndarray] = {}
    name = None
    try:
        with np.load(io.BytesIO(raw), allow_pickle=False) as z:
            for name in z.files:
                a = z[name]
                if not isinstance(a, np.ndarray):
                    raise CheckpointError(path, f"entry {name!r} is not a NumPy array")
                arrays[name] = a
    except CheckpointError:
        raise
    except (zipfile.BadZipFile, EOFError, zlib.error, OSError) as e:
        where = f" in entry {name!r}" if name else ""
        raise CheckpointError(path, f"truncated or corrupted archive{where} ({e})") from e
    except ValueError as e:  # pickled (object) content, or a malformed .npy header
        where = f"entry {name!r}" if name else "archive"
        raise CheckpointError(path, f"unreadable {where} ({e})") from e
    return arrays


def _malformed(path: Path, what: str) -> CheckpointError:
    return CheckpointError(path, f"metadata is malformed: {what}")


def _learner_entries(path: Path, meta: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """The metadata's learners as name -> {"class", "params", "arrays"}, for either version, checked."""
    if meta["version"] == 1:
        entries = {
            DEFAULT_NAME: {"class": meta.get("learner"), "params": meta.get("params"), "arrays": meta.get("arrays")}
        }
    else:
        entries = meta.get("learners")
        if not isinstance(entries, dict) or not entries:
            raise _malformed(path, "'learners' must be a non-empty object")
    for name, e in entries.items():
        for field, kind in (("class", str), ("params", dict), ("arrays", dict)):
            if not isinstance(e, dict) or not isinstance(e.get(field), kind):
                raise _malformed(path, f"learner {name!r} has no {field!r} ({kind.__name__})")
        arrays = e["arrays"]
        for key, i in arrays.items():
            if not (
                isinstance(i, dict)
                and isinstance(i.get("dtype"), str)
                and isinstance(i.get("sha256"), str)
                and isinstance(i.get("shape"), list)
                and all(type(s) is int for s in i["shape"])
            ):
                raise _malformed(path, f"array {key!r} of learner {name!r} needs dtype, shape and sha256")
        cls = LEARNERS.get(e["class"])
        if cls is not None:  # a parameter renamed since is read under its new name
            e["params"] = cls.current_params(e["params"])
    return entries


def read_checkpoint(path: os.PathLike | str) -> tuple[dict[str, Any], dict[str, dict[str, np.ndarray]]]:
    """Read and verify a checkpoint of either version, without rebuilding the learners.

    Returns
    -------
    ``(meta, states)``: the metadata, with ``meta["learners"]`` (name ->
    ``class``, ``params``, ``arrays``) filled in for a version-1 file too
    (its learner named ``"learner"``), and each learner's state by name.
    Raises :class:`CheckpointError` naming the file and the first problem.
    """
    path = Path(path)
    arrays = _read_archive(path)
    if _META not in arrays:
        raise CheckpointError(path, f"not a myolearn checkpoint (no {_META} entry)")
    try:
        meta = json.loads(arrays.pop(_META).tobytes().decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as e:
        raise CheckpointError(path, f"metadata is not valid JSON ({e})") from e
    if not isinstance(meta, dict):
        raise _malformed(path, f"a JSON {type(meta).__name__}, not an object")
    if meta.get("format") != FORMAT:
        raise CheckpointError(path, f"format is {meta.get('format')!r}, expected {FORMAT!r}")
    version = meta.get("version")
    if type(version) is not int or version not in SUPPORTED_VERSIONS:
        raise CheckpointError(
            path,
            f"format version {version!r} is not supported (this reads versions "
            f"{', '.join(map(str, SUPPORTED_VERSIONS))})",
        )
    entries = _learner_entries(path, meta)
    entry = (lambda name, key: key) if version == 1 else (lambda name, key: f"{name}/{key}")
    listed = {entry(name, key): (name, key, info) for name, e in entries.items() for key, info in e["arrays"].items()}
    if set(listed) != set(arrays):
        missing = sorted(set(listed) - set(arrays))
        unexpected = sorted(set(arrays) - set(listed))
        raise CheckpointError(path, f"arrays do not match the metadata (missing {missing}, unexpected {unexpected})")
    states: dict[str, dict[str, np.ndarray]] = {name: {} for name in entries}
    for k, (name, key, info) in listed.items():
        a = arrays[k]
        if str(a.dtype) != info["dtype"] or list(a.shape) != info["shape"]:
            raise CheckpointError(
                path, f"array {k!r} is {a.dtype}{list(a.shape)}, metadata says {info['dtype']}{info['shape']}"
            )
        _check_digest(path, k, a, info["sha256"])
        states[name][key] = a
    meta = {**meta, "learners": entries}
    return meta, states
