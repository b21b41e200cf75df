"""Checkpoints: bit-identical continuation, atomic writes, clear errors on bad files."""

from __future__ import annotations

import numpy as np
import pytest

from myolearn.features import TileCoder, Tiling
from myolearn.learn import GVF, ActorCritic, Horde, TDLambda, TrueOnlineTDLambda
from myolearn.runtime import CheckpointError, load_checkpoint, read_checkpoint, save_checkpoint

TC = TileCoder([(0, 1)] * 3, [Tiling((0, 1, 2), 6, 8)], memory_size=2000)


def stream(T, seed=0):
    t = np.arange(T)
    rng = np.random.default_rng(seed)
    O = np.stack([0.5 + 0.45 * np.sin(0.01 * t * (k + 1)) for k in range(3)], axis=1)
    return O, rng.normal(size=T)


def drive(learner, O, R, start):
    """Feed rows [start, len(O)) and return a fingerprint of what happened."""
    out = []
    for t in range(start, len(O)):
        if isinstance(learner, ActorCritic):
            a = learner.start(O[t]) if t == 0 else learner.step(R[t], O[t])
            out.append(a.copy())
        else:
            if t == 0:
                continue
            x, xn = TC.indices(O[t - 1]), TC.indices(O[t])
            if isinstance(learner, Horde):
                out.append(learner.update(x, [R[t], -R[t]], xn))
            else:
                out.append(learner.update(x, R[t], xn))
    return np.array(out, dtype=float)


def make(kind):
    if kind == "ac":
        return ActorCritic(TC, 2, alpha_v=0.01, alpha_mu=0.005, gamma=0.96, lambda_v=0.7, lambda_w=0.3,
                           critic_trace="replacing", sigma_update="pilarski2013", hold_steps=3, seed=3)
    if kind == "horde":
        return Horde(TC.n_features, [GVF("a", 0.97, 0.999, 0.3 / 9), GVF("b", 0.5, 0.7, 0.1 / 9)])
    if kind == "td":
        return TDLambda(TC.n_features, alpha=0.3 / 9, gamma=0.97, lambda_=0.999)
    return TrueOnlineTDLambda(TC.n_features, alpha=0.1 / 9, gamma=0.9, lambda_=0.9)


@pytest.mark.parametrize("kind", ["ac", "horde", "td", "true_online"])
def test_resume_is_bit_identical(kind, tmp_path):
    O, R = stream(1500)
    straight = make(kind)
    fp_straight = drive(straight, O, R, 0)

    first = make(kind)
    fp1 = drive(first, O[:700], R[:700], 0)
    path = save_checkpoint(tmp_path / "ck.npz", first, extra={"note": "half way"})
    resumed = load_checkpoint(path)  # rebuilt from the file alone
    fp2 = drive(resumed, O, R, 700)
    assert np.array_equal(np.concatenate([fp1, fp2]), fp_straight)
    s1, s2 = straight.get_state(), resumed.get_state()
    assert s1.keys() == s2.keys() and all(np.array_equal(s1[k], s2[k]) for k in s1)
    meta, _ = read_checkpoint(path)
    assert meta["extra"] == {"note": "half way"} and meta["version"] == 1


def test_restore_into_existing_learner(tmp_path):
    O, R = stream(300)
    a = make("ac")
    drive(a, O, R, 0)
    p = save_checkpoint(tmp_path / "a.npz", a)
    b = load_checkpoint(p, into=make("ac"))
    assert np.array_equal(a.W, b.W)


def test_truncated_file(tmp_path):
    a = make("td")
    p = save_checkpoint(tmp_path / "t.npz", a)
    raw = p.read_bytes()
    p.write_bytes(raw[: len(raw) // 2])
    with pytest.raises(CheckpointError, match=r"t\.npz.*truncated"):
        load_checkpoint(p)


def test_corrupted_byte(tmp_path):
    O, R = stream(200)
    a = make("td")
    drive(a, O, R, 0)
    p = save_checkpoint(tmp_path / "c.npz", a)
    raw = bytearray(p.read_bytes())
    i = raw.find(b"\x93NUMPY", raw.find(b"W.npy")) + 200  # inside the weights' data
    raw[i] ^= 0xFF
    p.write_bytes(bytes(raw))
    with pytest.raises(CheckpointError, match=r"c\.npz"):
        load_checkpoint(p)


def test_not_a_checkpoint(tmp_path):
    p = tmp_path / "x.npz"
    np.savez(p, a=np.zeros(3))
    with pytest.raises(CheckpointError, match="no __meta__"):
        load_checkpoint(p)
    q = tmp_path / "junk.npz"
    q.write_text("hello")
    with pytest.raises(CheckpointError, match=r"junk\.npz"):
        load_checkpoint(q)
    with pytest.raises(CheckpointError, match="no such file"):
        load_checkpoint(tmp_path / "missing.npz")


def test_mismatch_names_parameters(tmp_path):
    p = save_checkpoint(tmp_path / "m.npz", make("td"))
    other = TDLambda(TC.n_features, alpha=0.1, gamma=0.97, lambda_=0.999)
    with pytest.raises(CheckpointError, match=r"parameters differ.*alpha"):
        load_checkpoint(p, into=other)
    with pytest.raises(CheckpointError, match="holds a TDLambda, not a Horde"):
        load_checkpoint(p, into=make("horde"))


def test_failed_write_keeps_previous_checkpoint(tmp_path, monkeypatch):
    O, R = stream(200)
    a = make("td")
    p = save_checkpoint(tmp_path / "keep.npz", a)
    good = p.read_bytes()
    drive(a, O, R, 0)

    def boom(f, **arrays):
        f.write(b"partial")
        raise OSError("disk full")

    monkeypatch.setattr(np, "savez", boom)
    with pytest.raises(OSError, match="disk full"):
        save_checkpoint(p, a)
    assert p.read_bytes() == good
    assert [q.name for q in tmp_path.iterdir()] == ["keep.npz"]  # no temporary left behind
