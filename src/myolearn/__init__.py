"""myolearn: real-time prediction and control learning for myoelectric prostheses.

Where things live, bottom up: each floor imports only the floors before it in this list, the packages of one
floor (a row of several) import neither the other, and no module imports itself through others
(``lint-imports`` and ``tests/test_architecture.py`` check it; ``docs/architecture.md``).

=================  =======================================================================================
``config``         the configuration models' base and their one loader; beside it, on the bottom floor,
                   importing nothing of the package: ``processes``, ``claims``, ``registration``, ``_intrinsics``
``processes``      the helper-process kit (what every process myolearn starts beside its own shares)
``claims``         a paper's claim, checked: what was measured, the threshold, the negative control
``registration``   the papers' environments' Gymnasium ids
``features``       tile coding (several resolutions, offsets, hashing, a bias unit), input normalisation
``signals``        causal EMG filters, rectification and smoothing, the live EMG pipeline and calibration,
                   windowed features, proportional control, the colour classifier and rendered scenes
``learn``          sparse traces, TD(lambda) and true online TD(lambda) GVFs, Horde, the continuous
                   actor-critic, discounted returns (beside ``signals``)
``io``             one ``Recording`` type and dataset loaders, rosbag2/MCAP recording and playback
                   (``io.rosbag``), XDF, Lab Streaming Layer, the camera process
``arms``           the servo model, the papers' simulated arms (Smart Arm, 2013 arm, Bento Arm) with their
                   kinematic chains, Dynamixel profiles, the bus driver and a virtual bus (beside ``io``)
``control``        rewards, cue schedules, target functions, simulated subjects, demonstrator and trainer,
                   Gymnasium environments
``runtime``        the fixed-rate loop and its watchdog, checkpoints, live sessions (``runtime.live``: the
                   parts' interfaces, sources, arms, tasks, rewards, controllers, hooks, the session)
``report``         figures and the HTML report
``web``            the trainer's console (a web page served by a process of its own; beside ``report``)
``replicate``      the driver every replication runs in, its runs and its trial pool
``papers``         each paper a package (its system, replication, presets), one interface
                   (``papers.base.Paper``) and one registry (``papers.register``)
``sweep``          parameter studies: a replication over a grid, one table and a report
``live``           ``myolearn live``: a configuration checked, a session built (beside ``sweep``)
``bench``          the benchmarks
``cli``            the ``myolearn`` command
=================  =======================================================================================

Importing ``myolearn`` registers the papers' environments with Gymnasium
(``myolearn.registration``: ids only, the environments' modules are loaded
by ``gymnasium.make``).
"""

__version__ = "0.1.0"

from .registration import register_envs as _register_envs  # noqa: E402

_register_envs()
