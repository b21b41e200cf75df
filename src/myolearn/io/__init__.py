"""Recordings in and out: one :class:`Recording` type and loaders for the shared public datasets,
LabRecorder's XDF files (:mod:`.xdf`), the rosbag2/MCAP recorder and its playback (:mod:`.rosbag`),
and Lab Streaming Layer streams (:mod:`.lsl`, imported on its own: it needs liblsl)."""

from .datasets import (
    LIBEMG_CLASSES,
    MYO_GESTURES,
    data_root,
    load_bento_log,
    load_csv,
    load_dymnz,
    load_jhu_ntx,
    load_libemg_onesubject,
    load_libemg_reference,
    load_libemg_stream,
    load_myo_readings,
    load_myo_session,
    load_mythesis,
    load_ninapro,
)
from .recording import Recording, RecordingError
from .rosbag import Message, Playback, PlaybackError, Recorder, RecorderError, Track
from .xdf import load_xdf, xdf_tracks

__all__ = [
    "Recording",
    "RecordingError",
    "data_root",
    "load_dymnz",
    "load_myo_readings",
    "load_myo_session",
    "load_ninapro",
    "load_mythesis",
    "load_jhu_ntx",
    "load_libemg_onesubject",
    "load_libemg_stream",
    "load_libemg_reference",
    "load_bento_log",
    "load_csv",
    "LIBEMG_CLASSES",
    "MYO_GESTURES",
    "Recorder",
    "RecorderError",
    "Playback",
    "PlaybackError",
    "Message",
    "Track",
    "load_xdf",
    "xdf_tracks",
]
