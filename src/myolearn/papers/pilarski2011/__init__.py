"""Pilarski et al. 2011: a continuous actor-critic learns the Smart Arm's joint velocities from EMG.

==================  ==============================================================================
module              what of the paper it holds
==================  ==============================================================================
:mod:`.system`      the actor-critic and its tile coder (parameters of Sec. III), the live parts
:mod:`.task`        the simulated task: the cued poses, the staged training, the goal reward
:mod:`.human_reward`  the human-reward protocol: key presses, the reward trace, the trainer
:mod:`.data`        the recordings' mapping (myo_readings) to the paper's two EMG signals
:mod:`.replication` the replication (configuration and steps, run by the driver)
:mod:`.report`      its claims and tables; :mod:`.figures` its figures
==================  ==============================================================================
"""

from __future__ import annotations

from ..registry import register
from .paper import Pilarski2011

__all__ = ["Pilarski2011", "PAPER"]

#: the paper, registered once
PAPER = register(Pilarski2011())
