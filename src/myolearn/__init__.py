"""myolearn: real-time prediction and control learning for myoelectric prostheses.

Layers (each imports only the ones above it in this list):
``features`` (tile coding) -> ``learn`` (traces, GVFs, Horde, actor-critic)
-> ``runtime`` (checkpoints) -> ``experiments`` (benchmarks, protocols) -> ``cli``.
"""

__version__ = "0.1.0"
