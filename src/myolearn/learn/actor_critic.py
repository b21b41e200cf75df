"""Continuous-action actor-critic (ACRL) with Gaussian actors over tile-coded features.

The algorithm of Pilarski et al. 2011 (Algorithm 1) and Pilarski, Dick and
Sutton 2013 (Sec. II-A), one Gaussian actor per action dimension::

    mu_i    = w_mu_i . x(s)
    sigma_i = max(sigma_min, exp(w_sigma_i . x(s) + log sigma_c))
    a_i     ~ N(mu_i, sigma_i^2), held for ``hold_steps`` steps, clipped to the actuator range
    delta   = r + gamma v.x(s') - v.x(s)
    e_v     = d_v e_v + x(s)                   (critic_trace="replacing": min(1, ...))
    v      += alpha_v delta e_v
    e_mu_i  = d_w e_mu_i + g_mu_i x(s);        w_mu_i    += alpha_mu delta e_mu_i
    e_sig_i = d_w e_sig_i + g_sigma_i x(s);    w_sigma_i += alpha_sigma delta e_sig_i

with the decays ``d_v = gamma lambda_v`` and ``d_w = gamma lambda_w``
(``trace_form="gamma_lambda"``) or ``lambda_v`` and ``lambda_w`` as the papers
print them (``trace_form="lambda"``), and the actor gradients chosen by name:

* ``mean_update="paper"``: ``g_mu = a - mu`` (both papers' text);
  ``"score"``: ``g_mu = (a - mu) / sigma^2`` (the Gaussian score);
* ``sigma_update="pilarski2011"``: ``g_sigma = (a - mu)^2 / sigma^2 - 1``
  (the exact score); ``"pilarski2013"``: ``g_sigma = (a - mu)^2 - sigma^2``.

Readings (fidelity notes): with ``hold_steps > 1`` (the 2013 paper holds
each action for 3 steps, ~100 ms) learning still happens every step, with
the held action and the mu, sigma of the current state, which is the
papers' per-step procedure applied literally. The gradients use the drawn,
unclipped action; the clipped one is what is sent to the actuator. sigma's
exponent is capped at 700 so that it stays finite.

The whole step (tile coding, learning, action choice) is one compiled call,
and :meth:`ActorCritic.run` replays a whole recording in one compiled loop
with the identical arithmetic.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ..features import TileCoder
from . import _ac_kernels as AK
from . import _kernels as K
from .base import Learner, check_fraction, check_positive, status_error, weight_matrix
from .rng import seed_state
from .traces import ACCUMULATING, PRUNE_THRESHOLD, REPLACING, TRACE_FORMS, TRACE_KINDS, SparseTrace

__all__ = ["ActorCritic", "MEAN_UPDATES", "SIGMA_UPDATES", "ac_step", "ac_parts", "ac_step_core"]

#: The compiled step, for compiled code elsewhere that drives an actor-critic a step at a time:
#: ``status = ac_step(obs, reward, learn, greedy, learner.kernel_args)`` learns from the last transition
#: and writes the next action into ``learner.kernel_args.arrays.a_out``; a status other than 0 goes to
#: :meth:`ActorCritic.handle_status`, which grows the trace (then repeat the step) or raises.
ac_step = AK.ac_step
#: The same step for a loop of many (the 2013 wrist loop): ``tc, la, sc = ac_parts(learner.kernel_args)`` once,
#: before the loop (each read of a field of ``kernel_args`` costs two calls per array), then
#: ``ac_step_core(obs, reward, learn, greedy, tc, la, sc)`` each step, the next action in ``la.a_out`` (the
#: named tuples :class:`~myolearn.learn._kernels.ACTiles`, ``ACArrays``, ``ACScalars``). The parts are views:
#: take them again after a status that grew the trace (``kernel_args`` is rebuilt then), and keep
#: ``kernel_args`` alive while they are used.
ac_parts = AK.ac_parts
ac_step_core = AK.ac_step_core

MEAN_UPDATES = {"paper": AK.MEAN_PAPER, "score": AK.MEAN_SCORE}
SIGMA_UPDATES = {"pilarski2011": AK.SIGMA_2011, "pilarski2013": AK.SIGMA_2013}


class ActorCritic(Learner):
    """Continuous actor-critic over a tile coder (see the module docstring).

    Parameters
    ----------
    tiles : TileCoder or its ``config()`` dict
        Maps raw observations to features.
    n_actions : int
        Number of action dimensions (one Gaussian actor each).
    alpha_v, alpha_mu : float
        Critic and actor-mean step sizes (the papers: ``c / m``).
    alpha_sigma : float, optional
        Actor-sigma step size (default ``alpha_mu``, the 2011 paper's single ``alpha_w``).
    gamma, lambda_v, lambda_w : float
        Discount, critic and actor trace decay, in [0, 1].
    critic_trace : {"accumulating", "replacing"}
        2011: accumulating; 2013: replacing. Actor traces always accumulate.
    mean_update : {"paper", "score"}
    sigma_update : {"pilarski2011", "pilarski2013"}
    sigma_c : float
        Initial sigma (the 2011 paper: 1023; the 2013 paper: 1).
    sigma_min : float
        Lower bound on sigma (2011: 1; 2013: 0.01).
    action_low, action_high : float or sequence
        Actuator range; actions are clipped into it (default unbounded).
    hold_steps : int
        Steps each drawn action is held (2013: 3).
    trace_form : {"gamma_lambda", "lambda"}
        How the traces decay each step: ``d = gamma lambda`` or ``lambda`` alone (see above).
    seed : int
        Seed of the learner's own random generator (part of the state).
    threshold : float
        Trace pruning threshold.
    prefault : bool
        Touch the weights at construction (see :func:`~myolearn.learn.base.weight_matrix`).

    State (``get_state()``)
    -----------------------
    ``W_rows`` int64 (r,), ``W_vals`` float64 (r, 1 + 2 A): the rows of the weights
    ``W`` (n_features, 1 + 2 A) with any non-zero bit, ascending, and their values
    (columns v, w_mu_0, w_sigma_0, w_mu_1, ...); every other row is zero.
    :meth:`set_state` also takes a dense ``W`` instead.
    ``trace_idx`` int64 (n,), ``trace_val`` float64 (n, 1 + 2 A), ``trace_scale`` float64 (1 + 2 A,):
    traces (``val * scale``), same columns.
    ``x`` int64 (m,): active features of the current state.
    ``mu``, ``sigma``, ``a_raw`` float64 (A,): policy at the current state and the drawn action.
    ``istate`` int64 (3,): [steps left to hold the action, started flag, steps].
    ``v`` float64 (1,): the critic's value of the current state (after the last update).
    ``rng`` uint64 (4,): xoshiro256** state.
    ``clip_counts`` int64 (n_inputs,): inputs clipped by the tile coder.
    """

    STATE_KEYS = (
        "W_rows",
        "W_vals",
        "trace_idx",
        "trace_val",
        "trace_scale",
        "x",
        "mu",
        "sigma",
        "a_raw",
        "istate",
        "v",
        "rng",
        "clip_counts",
    )
    RENAMED = {"trace_decay": "trace_form"}

    def __init__(
        self,
        tiles: TileCoder | Mapping[str, Any],
        n_actions: int = 1,
        *,
        alpha_v: float,
        alpha_mu: float,
        alpha_sigma: float | None = None,
        gamma: float,
        lambda_v: float,
        lambda_w: float,
        critic_trace: str = "accumulating",
        mean_update: str = "paper",
        sigma_update: str = "pilarski2011",
        sigma_c: float = 1.0,
        sigma_min: float = 0.01,
        action_low: float | Sequence[float] = -np.inf,
        action_high: float | Sequence[float] = np.inf,
        hold_steps: int = 1,
        trace_form: str = "gamma_lambda",
        seed: int = 0,
        threshold: float = PRUNE_THRESHOLD,
        prefault: bool = False,
    ) -> None:
        self.tiles = tiles if isinstance(tiles, TileCoder) else TileCoder.from_config(tiles)
        A = int(n_actions)
        if A < 1:
            raise ValueError(f"n_actions must be >= 1, got {n_actions}")
        self.n_actions = A
        self.alpha_v = check_positive("alpha_v", alpha_v, allow_zero=True)
        self.alpha_mu = check_positive("alpha_mu", alpha_mu, allow_zero=True)
        self.alpha_sigma = (
            self.alpha_mu if alpha_sigma is None else check_positive("alpha_sigma", alpha_sigma, allow_zero=True)
        )
        self.gamma = check_fraction("gamma", gamma)
        self.lambda_v = check_fraction("lambda_v", lambda_v)
        self.lambda_w = check_fraction("lambda_w", lambda_w)
        for name, val, allowed in (
            ("critic_trace", critic_trace, TRACE_KINDS),
            ("mean_update", mean_update, MEAN_UPDATES),
            ("sigma_update", sigma_update, SIGMA_UPDATES),
            ("trace_form", trace_form, TRACE_FORMS),
        ):
            if val not in allowed:
                raise ValueError(f"{name} must be one of {sorted(allowed)}, got {val!r}")
        self.critic_trace, self.mean_update, self.sigma_update = critic_trace, mean_update, sigma_update
        self.trace_form = trace_form
        self.sigma_c = check_positive("sigma_c", sigma_c)
        self.sigma_min = check_positive("sigma_min", sigma_min, allow_zero=True)
        self.action_low = np.broadcast_to(np.asarray(action_low, dtype=np.float64), (A,)).copy()
        self.action_high = np.broadcast_to(np.asarray(action_high, dtype=np.float64), (A,)).copy()
        if (
            np.isnan(self.action_low).any()
            or np.isnan(self.action_high).any()
            or (self.action_low > self.action_high).any()
        ):
            raise ValueError(f"action range must have low <= high, got {self.action_low} and {self.action_high}")
        self.hold_steps = int(hold_steps)
        if self.hold_steps < 1:
            raise ValueError(f"hold_steps must be >= 1, got {hold_steps}")
        self.seed = int(seed)

        n, m, Kc = self.tiles.n_features, self.tiles.n_active, 1 + 2 * A
        self.prefault = bool(prefault)
        self.W = weight_matrix(n, Kc, self.prefault)
        self.trace = SparseTrace(n, Kc, capacity=max(1024, 16 * m), threshold=threshold, prefault=self.prefault)
        self._x = np.zeros(m, dtype=np.int64)
        self._xn = np.zeros(m, dtype=np.int64)
        self._mu = np.zeros(A)
        self._sigma = np.full(A, self.sigma_c)
        self._a_raw = np.zeros(A)
        self._a = np.zeros(A)
        self._istate = np.zeros(3, dtype=np.int64)
        self._fstate = np.zeros(2)  # [the critic's value of the current state, the last TD error]
        self._rng = seed_state(self.seed)
        self._scales = np.zeros(Kc)
        self._ad = np.zeros(Kc)
        self._cols = np.arange(Kc, dtype=np.int64)
        g = self.gamma if trace_form == "gamma_lambda" else 1.0
        self._decays = np.array([g * self.lambda_v] + [g * self.lambda_w] * (2 * A))
        self._alphas = np.array([self.alpha_v] + [self.alpha_mu, self.alpha_sigma] * A)
        self._kinds = ((REPLACING if critic_trace == "replacing" else ACCUMULATING),) + (ACCUMULATING,) * (2 * A)
        self.learning = True
        self.greedy = False
        self._bind()

    def _bind(self) -> None:
        """Build the kernel's arguments (arrays are shared, so this is done once per reallocation)."""
        t = self.trace
        arrays = AK.ACArrays(
            W=self.W,
            x=self._x,
            xn=self._xn,
            mu=self._mu,
            sigma=self._sigma,
            a_raw=self._a_raw,
            a_out=self._a,
            a_low=self.action_low,
            a_high=self.action_high,
            istate=self._istate,
            fstate=self._fstate,
            rng=self._rng,
            idx=t.idx,
            val=t.val,
            scale=t.scale,
            n_arr=t.n,
            pos=t.pos,
            decays=self._decays,
            alphas=self._alphas,
            scales=self._scales,
            ad=self._ad,
            cols=self._cols,
        )
        scalars = AK.ACScalars(
            kinds=self._kinds,
            gamma=self.gamma,
            log_sigma_c=float(np.log(self.sigma_c)),
            sigma_min=self.sigma_min,
            hold_steps=self.hold_steps,
            mean_mode=MEAN_UPDATES[self.mean_update],
            sigma_mode=SIGMA_UPDATES[self.sigma_update],
            threshold=t.threshold,
        )
        self._packed = AK.make_ac_args(AK.ACTiles(*self.tiles.kernel_args), arrays, scalars)

    # ------------------------------------------------------------------ stepping
    def start(self, obs: np.ndarray) -> np.ndarray:
        """Begin (or restart) acting from observation ``obs``; returns the first action.

        Traces are cleared; weights are kept.
        """
        self.trace.clear()
        self._istate[0] = 0
        self._istate[1] = 0
        return self.step(0.0, obs)

    def step(self, reward: float, obs: np.ndarray) -> np.ndarray:
        """Learn from the reward of the last action and the new observation, then act.

        Parameters
        ----------
        reward : float
            r_{t+1}, the reward that followed the last action.
        obs : array (n_inputs,)
            The raw observation s_{t+1} (normalised by the tile coder's ranges).

        Returns
        -------
        ndarray (n_actions,): the action to send, clipped to the actuator range
        (a view, overwritten by the next call: copy it to keep it).
        """
        o = obs if (type(obs) is np.ndarray and obs.dtype == np.float64) else np.asarray(obs, dtype=np.float64)
        if o.ndim != 1:  # (the length is checked in the kernel)
            raise ValueError(f"observation must have shape ({self.tiles.n_inputs},), got {o.shape}")
        while True:
            s = AK.ac_step_packed(o, float(reward), self.learning, self.greedy, self._packed)
            if s == K.OK:
                return self._a
            self._handle(s, o, f"at step {int(self._istate[2])}")

    def run(self, observations: np.ndarray, rewards: np.ndarray) -> np.ndarray:
        """Replay a whole recording in one compiled loop (same arithmetic as :meth:`step`).

        Parameters
        ----------
        observations : array (T, n_inputs)
        rewards : array (T,): ``rewards[t]`` is the reward on arriving at
            ``observations[t]`` (``rewards[0]`` is ignored if the learner has not started).

        Returns
        -------
        array (T, n_actions): the clipped actions chosen at each step.
        """
        O = np.ascontiguousarray(observations, dtype=np.float64)
        R = np.ascontiguousarray(rewards, dtype=np.float64)
        if O.ndim != 2 or O.shape[1] != self.tiles.n_inputs:
            raise ValueError(f"observations must be (T, {self.tiles.n_inputs}), got {O.shape}")
        if R.shape != (O.shape[0],):
            raise ValueError(f"rewards must have shape ({O.shape[0]},), got {R.shape}")
        out = np.zeros((O.shape[0], self.n_actions))
        start = 0
        while start < O.shape[0]:
            t, s = AK.ac_run(O[start:], R[start:], self.learning, self.greedy, out[start:], self._packed)
            if s == K.OK:
                break
            self._handle(s, O[start + t], f"at row {start + t}", row=start + t)
            start += t
        return out

    @property
    def kernel_args(self):
        """The compiled step's arguments (:data:`ac_step`): rebuilt when the trace grows, so read it per call."""
        return self._packed

    def handle_status(self, s: int, obs: np.ndarray, where: str, row: int | None = None) -> None:
        """Act on a status of :data:`ac_step`: grow the trace (the step can then be repeated) or raise the
        error it stands for, naming ``where`` (and the tile coder's input for a bad observation)."""
        self._handle(s, obs, where, row)

    def _handle(self, s: int, obs: np.ndarray, where: str, row: int | None = None) -> None:
        if s == K.BAD_SHAPE or obs.ndim != 1:
            raise ValueError(f"observation must have shape ({self.tiles.n_inputs},), got {obs.shape}")
        if s == K.NEED_GROW:
            self.trace.reserve(self.tiles.n_active)
            self._bind()
            return
        if s < 0:
            raise self.tiles.error(s, obs, row=row) from None
        raise status_error(s, where=where)

    def freeze_actor(self, i: int, frozen: bool = True) -> None:
        """Stop (or resume) learning the mean and sigma of actor ``i`` (the 2011 staged training).

        Its traces still accumulate; only its step sizes are set to zero. The
        critic and the other actors keep learning. The freeze is a setting of
        this object, not part of the saved state.
        """
        if not 0 <= i < self.n_actions:
            raise IndexError(f"actor {i} does not exist (there are {self.n_actions})")
        self._alphas[1 + 2 * i] = 0.0 if frozen else self.alpha_mu
        self._alphas[2 + 2 * i] = 0.0 if frozen else self.alpha_sigma

    # ------------------------------------------------------------------ inspection
    @property
    def mu(self) -> np.ndarray:
        """Means of the actors at the current state (copy)."""
        return self._mu.copy()

    @property
    def sigma(self) -> np.ndarray:
        """Standard deviations of the actors at the current state (copy)."""
        return self._sigma.copy()

    @property
    def delta(self) -> float:
        """The TD error of the last step's update (0.0 when it learned nothing: the first step, learning off)."""
        return float(self._fstate[1])

    @property
    def steps(self) -> int:
        return int(self._istate[2])

    def value(self, obs: np.ndarray) -> float:
        """The critic's estimate v.x(obs)."""
        return float(self.W[self.tiles.indices(obs), 0].sum())

    def policy(self, obs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(mu, sigma) of each actor at ``obs``, without acting or learning."""
        x = self.tiles.indices(obs)
        mu = self.W[x][:, 1::2].sum(axis=0)
        ls = np.minimum(self.W[x][:, 2::2].sum(axis=0) + np.log(self.sigma_c), 700.0)
        return mu, np.maximum(np.exp(ls), self.sigma_min)

    # ------------------------------------------------------------------ state
    def params(self) -> dict[str, Any]:
        return {
            "tiles": self.tiles.config(),
            "n_actions": self.n_actions,
            "alpha_v": self.alpha_v,
            "alpha_mu": self.alpha_mu,
            "alpha_sigma": self.alpha_sigma,
            "gamma": self.gamma,
            "lambda_v": self.lambda_v,
            "lambda_w": self.lambda_w,
            "critic_trace": self.critic_trace,
            "mean_update": self.mean_update,
            "sigma_update": self.sigma_update,
            "sigma_c": self.sigma_c,
            "sigma_min": self.sigma_min,
            "action_low": self.action_low.tolist(),
            "action_high": self.action_high.tolist(),
            "hold_steps": self.hold_steps,
            "trace_form": self.trace_form,
            "seed": self.seed,
            "threshold": self.trace.threshold,
            "prefault": self.prefault,
        }

    def miniature(self) -> ActorCritic:
        """A learner of the same kinds (actions, traces, updates, bounds, and its coder's
        :meth:`~myolearn.features.TileCoder.miniature`) with a handful of features: a step of it compiles
        (or loads) every kernel a step of this learner runs, as a live session's warm-up does before its
        clock starts."""
        return type(self).from_params({**self.params(), "tiles": self.tiles.miniature(), "prefault": False})

    @classmethod
    def from_params(cls, params: Mapping[str, Any]) -> ActorCritic:
        p = cls.current_params(params)
        return cls(p.pop("tiles"), p.pop("n_actions"), **p)

    def get_state(self, weights: bool = True) -> dict[str, np.ndarray]:
        """The state (see the class docstring): only the touched weight rows are copied (none without
        ``weights``)."""
        return {
            **(self._weights_state(self.W) if weights else {}),
            **self.trace.get_state("trace"),
            "x": self._x.copy(),
            "mu": self._mu.copy(),
            "sigma": self._sigma.copy(),
            "a_raw": self._a_raw.copy(),
            "istate": self._istate.copy(),
            "v": self._fstate[:1].copy(),
            "rng": self._rng.copy(),
            "clip_counts": self.tiles.clip_counts.copy(),
        }

    def set_state(self, state: Mapping[str, np.ndarray]) -> None:
        """Restore a state from :meth:`get_state` (validated first; on error nothing changes).

        The weights become a fresh zero matrix with the saved rows written in.
        """
        A, m = self.n_actions, self.tiles.n_active
        rows, wv = self._weight_rows(state, self.W.shape)
        x = self._require(state, "x", (m,), np.int64)
        if x.size and (x.min() < 0 or x.max() >= self.tiles.n_features):
            raise ValueError("state['x'] holds a feature index outside the tile coder")
        vals = {k: self._require(state, k, (A,)) for k in ("mu", "sigma", "a_raw")}
        ist = self._require(state, "istate", (3,), np.int64)
        v = self._require(state, "v", (1,))
        rng = self._require(state, "rng", (4,), np.uint64)
        cc = self._require(state, "clip_counts", (self.tiles.n_inputs,), np.int64)
        self.trace.set_state(state, "trace")
        self.W = self._fresh_weights(self.W, rows, wv, self.prefault)
        self._x[...] = x
        self._mu[...], self._sigma[...], self._a_raw[...] = vals["mu"], vals["sigma"], vals["a_raw"]
        self._istate[...] = ist
        self._fstate[:1] = v
        self._fstate[1] = 0.0
        self._rng[...] = rng
        self.tiles.clip_counts[...] = cc
        self._bind()
