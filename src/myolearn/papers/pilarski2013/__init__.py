"""Pilarski, Dick and Sutton 2013: real-time predictions (GVFs) feed five controllers of a wrist the user cannot
move directly.

==================  ==============================================================================
module              what of the paper it holds
==================  ==============================================================================
:mod:`.names`       the five controllers' names (Table 1)
:mod:`.system`      the prediction Horde, the ACRL learners and their tile coders, the live controller
:mod:`.live`        its live parts: the simulated subject as a source, the wrist's target as a task
:mod:`.wrist`       the compiled wrist loop of the simulated trials
:mod:`.replication` the replication (configuration and steps, run by the driver)
:mod:`.simulate`    a trial's simulation: the user's stream, the predictions, the controllers
:mod:`.readings`    the recordings (myo_readings) read as the paper's signals
:mod:`.analysis`    the online and offline evaluation; :mod:`.claims` the claims; :mod:`.figures` its figures
==================  ==============================================================================
"""

from __future__ import annotations

from ..registry import register
from .paper import Pilarski2013

__all__ = ["Pilarski2013", "PAPER"]

#: the paper, registered once
PAPER = register(Pilarski2013())
