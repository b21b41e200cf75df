"""A toy paper from outside the package: one live preset (``toy/x``) and one replication (``toy``), registered
once, on import. The smallest thing ``myolearn`` takes as a paper (``docs/architecture.md``); run by
``tests/test_architecture.py`` (copied to a temporary folder, imported before ``myolearn.live``).

Its learner is one TD(lambda) prediction (gamma = 0.9, a time scale of 10 steps; lambda_ = 0.5) of a signal
in [0, 1] (its cumulant), over the signal's bin of 10 and a bias; live, the controller moves the elbow at
0.1 rad/s times the signal.
"""

from pathlib import Path
from typing import Literal

import numpy as np

from myolearn.config import ConfigModel
from myolearn.papers import Paper, Preset, register
from myolearn.runtime.live.base import Controller, StreamSpec

BINS = 10  # the signal's bins; feature BINS is the bias


def features(s: float) -> np.ndarray:
    """The active features of a signal ``s`` in [0, 1]: its bin and the bias."""
    return np.array([min(int(s * BINS), BINS - 1), BINS], dtype=np.int64)


def fresh_gvf():
    """The paper's learner, untrained: alpha = 0.1 / m over m = 2 active features."""
    from myolearn.learn import TDLambda

    return TDLambda(BINS + 1, alpha=0.1 / 2, gamma=0.9, lambda_=0.5)


class ToyOptions(ConfigModel):
    """A live session's ``controller`` key: the paper's name and the checkpoint it starts from."""

    kind: Literal["toy"] = "toy"
    checkpoint: Path | None = None


class ToyController(Controller):
    """Learns the prediction of the signal (``/source/emg``); commands the elbow at 0.1 rad/s times it."""

    joints = ("elbow",)
    needs = ("/source/emg",)
    streams = (StreamSpec("prediction", ("p",), "a.u."),)

    def __init__(self, gvf) -> None:
        super().__init__()
        self.gvf, self.p = gvf, np.zeros(1)

    @property
    def learners(self):
        return {"gvf": self.gvf}

    def start(self, t, values, arm):
        self.x = features(float(values["/source/emg"][0]))
        return np.zeros(1)

    def step(self, t, reward, values, arm):
        s = float(values["/source/emg"][0])
        x = features(s)
        if self.learning:
            self.gvf.update(self.x, s, x)
        self.x, self.p[0] = x, self.gvf.predict(x)
        return np.array([0.1 * s])

    def last(self):
        return {"prediction": self.p}


class Toy(Paper):
    """The toy paper: what it declares to the registry."""

    name = "toy"
    title = "A toy paper: one TD(lambda) prediction of a signal"
    replication_module = f"{__name__}.replication"
    rewards = ("none",)

    @property
    def presets(self):
        return (
            Preset(
                "toy/x",
                paper="toy",
                title="the toy prediction, on the simulated Smart Arm",
                rate=50.0,
                arm="smart_arm",
                reward="none",
                emg=("s1",),
                pairs=((0, 1),),
            ),
        )

    @property
    def controller_options(self):
        return ToyOptions

    def learners(self, preset, cfg):
        return {"gvf": fresh_gvf()}

    def live_parts(self, preset, cfg, source, learned):
        """The simulated signal unless a source is given: a sine in [0, 1] (2 pi x 10 steps a period, 1.26 s at
        50 Hz), its 500 rows (10 s) cycled."""
        from myolearn.runtime.live.rewards import NoReward
        from myolearn.runtime.live.sources import ArraySource
        from myolearn.runtime.live.tasks import Task

        if source is None:
            s = 0.5 + 0.5 * np.sin(np.arange(500) / 10.0)
            source = ArraySource((StreamSpec("emg", ("s1",), "a.u."),), {"emg": s[:, None]}, preset.rate)
        return source, Task(), NoReward(), ToyController(learned["gvf"])


#: the paper, registered once
PAPER = register(Toy())
