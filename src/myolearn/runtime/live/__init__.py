"""Live sessions: a person (or a recording) and an arm, with a learner in the loop at a fixed rate.

:mod:`.base` declares the parts (source, arm, task, reward, controller) and
hooks, and the streams each part produces; :mod:`.session` runs them
(:class:`~myolearn.runtime.live.session.Session`); the parts are in
:mod:`.sources`, :mod:`.arms`, :mod:`.tasks`, :mod:`.rewards` and
:mod:`.controllers`, the hooks (recording, LSL publishing, a button box) in
:mod:`.hooks`, the calibration phase in :mod:`.calibration`, and the parts'
configuration models in :mod:`.config`. The papers' systems, built from
these parts, are the presets of :mod:`myolearn.papers`; the
runtime imports no experiment module.
"""
