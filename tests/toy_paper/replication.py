"""The toy replication: the prediction of a constant signal 1 approaches 1 / (1 - gamma) = 10.

Each trial trains the paper's learner (:func:`toy_paper.fresh_gvf`) for ``steps`` steps on the signal held at 1
and saves it as a checkpoint of the live preset ``toy/x``; the claim holds when every trial's prediction is within
1 of 10. Deterministic: no random source, so ``seed`` changes nothing.
"""

from typing import Literal

from pydantic import Field

from myolearn.claims import Claim
from myolearn.replicate import Replication, ReplicationConfig

from . import features, fresh_gvf


class ToyConfig(ReplicationConfig):
    """``trials`` learners of ``steps`` steps each (the quick run: 400 steps)."""

    QUICK = {"steps": 400}
    experiment: Literal["toy"] = "toy"
    seed: int = 0
    trials: int = Field(2, ge=1)
    steps: int = Field(2000, ge=1)


class ToyReplication(Replication[ToyConfig]):
    """The per-trial path: each trial independent (``--workers N`` runs them on N processes)."""

    name = "toy"
    title = "The toy replication"
    config = ToyConfig

    def work(self, cfg):
        return cfg.trials * cfg.steps

    def trial_count(self, cfg):
        return cfg.trials

    def trial(self, run, k):
        gvf, x = fresh_gvf(), features(1.0)
        for _ in range(run.cfg.steps):
            gvf.update(x, 1.0, x)
            run.progress()
        run.save("gvf.npz", k, {"gvf": gvf}, {"preset": "toy/x"}, run="constant")
        return gvf.predict(x)

    def analyse(self, cfg, results):
        held = all(abs(p - 10.0) < 1.0 for p in results)
        return {"predictions": results, "claims": [Claim(claim="P -> 1 / (1 - gamma) = 10", held=held)]}

    def tables(self, cfg, metrics):
        return [("Predictions", [{"trial": k + 1, "P": p} for k, p in enumerate(metrics["predictions"])])]

    def figures(self, cfg, results, metrics, report):
        """No figure."""

    def summary(self, cfg, metrics):
        return [f"toy predictions: {', '.join(f'{p:.3f}' for p in metrics['predictions'])}"]


REPLICATION = ToyReplication()
