"""Checkpoints: only touched rows, several learners, version 1, compatibility, integrity, atomic writes."""

from __future__ import annotations

import hashlib
import io
import json
import pickle
import resource
import zipfile

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import myolearn.runtime.checkpoint.read as ck
from myolearn.features import TileCoder, Tiling
from myolearn.learn import GVF, ActorCritic, Horde, TDLambda, TrueOnlineTDLambda
from myolearn.runtime import CheckpointError, load_checkpoint, read_checkpoint, save_checkpoint
from myolearn.runtime.checkpoint import compatibility, load_compatible, load_learners

TC = TileCoder([(0, 1)] * 3, [Tiling((0, 1, 2), 6, 8)], memory_size=2000)
TC2011 = TileCoder([(0.0, 1.0)] * 4, [Tiling((0, 1, 2, 3), n, 25) for n in (5, 8, 12, 20)])  # 4,636,426 features


def stream(T, seed=0, d=3):
    t = np.arange(T)
    rng = np.random.default_rng(seed)
    O = np.stack([0.5 + 0.45 * np.sin(0.01 * t * (k + 1) + k) for k in range(d)], axis=1)
    return O, rng.normal(size=T)


def stream2011(T, seed=0):
    """Four smooth inputs in [0.1, 0.9] at 200 Hz (sinusoids at 0.7 rad/s), and random rewards."""
    t = np.arange(T) * 0.005
    O = np.stack([0.5 + 0.4 * np.sin(0.7 * t + 1.3 * k + seed) for k in range(4)], axis=1)
    return O, np.random.default_rng(seed).normal(size=T)


def drive(learner, O, R, start, tiles=TC):
    """Feed rows [start, len(O)) through the real step() / update() calls; a fingerprint of what happened."""
    out = []
    for t in range(start, len(O)):
        if isinstance(learner, ActorCritic):
            a = learner.start(O[t]) if t == 0 else learner.step(R[t], O[t])
            out.append(a.copy())
        elif t > 0:
            x, xn = tiles.indices(O[t - 1]), tiles.indices(O[t])
            if isinstance(learner, Horde):
                out.append(learner.update(x, [R[t], -R[t]], xn))
            else:
                out.append([learner.update(x, R[t], xn)])
    return np.array(out, dtype=float).reshape(len(out), -1)


def make(kind, **kw):
    if kind == "ac":
        p = dict(
            alpha_v=0.01,
            alpha_mu=0.005,
            gamma=0.96,
            lambda_v=0.7,
            lambda_w=0.3,
            critic_trace="replacing",
            sigma_update="pilarski2013",
            hold_steps=3,
            seed=3,
            action_low=-2.0,
            action_high=2.0,
        )
        return ActorCritic(kw.pop("tiles", TC), kw.pop("n_actions", 2), **{**p, **kw})
    if kind == "ac2011":  # a coder of its own: its clip counts are part of the learner's state
        m = TC2011.n_active
        return ActorCritic(
            TileCoder.from_config(TC2011.config()),
            2,
            alpha_v=0.1 / m,
            alpha_mu=0.01 / m,
            gamma=0.99,
            lambda_v=0.3,
            lambda_w=0.3,
            sigma_c=1023.0,
            sigma_min=1.0,
            action_low=-1023.0,
            action_high=1023.0,
            seed=0,
        )
    n = kw.pop("n_features", TC.n_features)
    if kind == "horde":
        return Horde(n, kw.pop("gvfs", [GVF("a", 0.97, 0.999, 0.3 / 9), GVF("b", 0.5, 0.7, 0.1 / 9)]))
    if kind == "td":
        return TDLambda(n, alpha=kw.pop("alpha", 0.3 / 9), gamma=0.97, lambda_=0.999)
    return TrueOnlineTDLambda(n, alpha=0.1 / 9, gamma=0.9, lambda_=0.9)


def bits(learner):
    """The state as exact bytes (np.array_equal would take -0.0 for 0.0)."""
    return {k: (v.dtype.str, v.shape, v.tobytes()) for k, v in learner.get_state().items()}


def rss_mb():
    with open("/proc/self/status") as f:
        return next(int(line.split()[1]) for line in f if line.startswith("VmRSS")) / 1024


def sha(a):
    return hashlib.sha256(np.ascontiguousarray(a).tobytes()).hexdigest()


def npy(a):
    buf = io.BytesIO()
    np.lib.format.write_array(buf, np.asarray(a), allow_pickle=True)
    return buf.getvalue()


def rewrite(path, replace=None, drop=(), edit_meta=None, rehash=False):
    """Rebuild the archive (a valid zip, fresh CRCs), arrays replaced or dropped; old hashes kept unless rehash."""
    with zipfile.ZipFile(path) as z:
        entries = {n.removesuffix(".npy"): z.read(n) for n in z.namelist()}
    meta = json.loads(np.load(io.BytesIO(entries["__meta__"])).tobytes())
    for k, a in (replace or {}).items():
        entries[k] = npy(a)
        if rehash:
            name, key = k.split("/")
            meta["learners"][name]["arrays"][key] = {"dtype": str(a.dtype), "shape": list(a.shape), "sha256": sha(a)}
    for k in drop:
        del entries[k]
    if edit_meta:
        edit_meta(meta)
    entries["__meta__"] = npy(np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8))
    with zipfile.ZipFile(path, "w") as z:
        for k, b in entries.items():
            z.writestr(k + ".npy", b)
    with zipfile.ZipFile(path) as z:
        assert z.testzip() is None  # every CRC right: only the checkpoint's own checks can object


def write_v1(path, learner, W):
    """A version-1 file exactly as the code before version 2 wrote it: one learner, dense W, keys at the top."""
    state = {k: v for k, v in learner.get_state().items() if not k.startswith("W_")}
    state["W"] = np.array(W)
    meta = {
        "format": "myolearn-checkpoint",
        "version": 1,
        "learner": type(learner).__name__,
        "params": learner.params(),
        "myolearn": "0.1.0",
        "extra": {"note": "v1"},
        "arrays": {k: {"dtype": str(v.dtype), "shape": list(v.shape), "sha256": sha(v)} for k, v in state.items()},
    }
    np.savez(path, __meta__=np.frombuffer(json.dumps(meta, sort_keys=True).encode(), dtype=np.uint8), **state)
    return path


# ---------------------------------------------------------------------------- resuming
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
    assert np.concatenate([fp1, fp2]).tobytes() == fp_straight.tobytes()
    assert bits(straight) == bits(resumed)
    meta, states = read_checkpoint(path)
    assert meta["extra"] == {"note": "half way"} and meta["version"] == 2 and list(states) == ["learner"]


@pytest.mark.parametrize("prefault", [False, True])
def test_restore_into_a_learner_that_learned_elsewhere(prefault, tmp_path):
    O, R = stream(300)
    a = make("ac", prefault=prefault)
    drive(a, O[:150], R[:150], 0)
    p = save_checkpoint(tmp_path / "a.npz", a)
    b = make("ac", prefault=prefault)
    drive(b, 1.0 - O[::-1], -R, 0)  # other rows touched: restoring must clear them
    assert load_checkpoint(p, into=b) is b
    assert a.W.tobytes() == b.W.tobytes() and bits(a) == bits(b)


@given(st.integers(1, 40), st.integers(1, 12), st.integers(0, 2**32 - 1))
def test_only_rows_with_a_nonzero_bit_are_kept(n, K, seed):
    rng = np.random.default_rng(seed)
    W = np.zeros((n, K))
    special = np.array([-0.0, 5e-324, -5e-324, 1.0, -3.5e300, 1e-8])
    for _ in range(rng.integers(0, n + 1)):  # rows touched at random, a few values each (some -0.0 only)
        W[rng.integers(n), rng.integers(K, size=rng.integers(1, K + 1))] = rng.choice(special)
    h = Horde(n, [GVF(f"g{i}", 0.9, 0.5, 0.1) for i in range(K)])
    h.W[...] = W
    state = h.get_state()
    expected = [i for i in range(n) if any(W[i].tobytes())]  # any non-zero byte, counted in plain Python
    assert state["W_rows"].tolist() == expected
    for given_state in (state, {**{k: v for k, v in state.items() if not k.startswith("W_")}, "W": W}):
        fresh = Horde(n, [GVF(f"g{i}", 0.9, 0.5, 0.1) for i in range(K)])
        fresh.set_state(given_state)
        assert fresh.W.tobytes() == W.tobytes()


def test_weight_rows_are_validated(tmp_path):
    O, R = stream(200)
    td = make("td")
    drive(td, O, R, 0)
    good = td.get_state()
    rows, vals = good["W_rows"], good["W_vals"]
    assert len(rows) > 3
    nan = vals.copy()
    nan[1, 0] = np.nan
    others = {k: v for k, v in good.items() if not k.startswith("W_")}
    cases = [
        ({"W_rows": rows[::-1].copy()}, "strictly increasing"),
        ({"W_rows": np.r_[rows[:1], rows[:-1]]}, "strictly increasing"),
        ({"W_rows": np.r_[rows[:-1], TC.n_features]}, r"strictly increasing.*2001"),
        ({"W_rows": np.r_[-1, rows[1:]]}, "strictly increasing"),
        ({"W_rows": rows.astype(float)}, "integer"),
        ({"W_vals": vals[:-1]}, r"shape"),
        ({"W_vals": nan}, "non-finite"),
        ({"W_vals": None}, "needs both"),
        ({"W": np.zeros((TC.n_features, 1))}, "both a dense"),
    ]
    before = bits(td)
    for change, message in cases:
        state = {**others, "W_rows": rows, "W_vals": vals, **change}
        state = {k: v for k, v in state.items() if v is not None}
        with pytest.raises(ValueError, match=message):
            td.set_state(state)
        assert bits(td) == before
    p = save_checkpoint(tmp_path / "r.npz", td)
    rewrite(p, replace={"learner/W_rows": rows[::-1].copy()}, rehash=True)
    with pytest.raises(CheckpointError, match=r"r\.npz: state does not fit the learner.*strictly increasing"):
        load_checkpoint(p)


def test_2011_actor_critic_saves_kilobytes_without_faulting_in_and_resumes(tmp_path):
    O, R = stream2011(800)
    save_checkpoint(tmp_path / "warm.npz", make("td"))  # imports and first calls out of the measurement
    straight, first = make("ac2011"), make("ac2011")
    assert first.W.nbytes == 4_636_426 * 5 * 8  # 185 MB of weights
    fp_straight = drive(straight, O, R, 0)
    fp1 = drive(first, O[:500], R[:500], 0)
    before = rss_mb()
    path = save_checkpoint(tmp_path / "ac2011.npz", first)
    assert rss_mb() - before < 16  # the 185 MB matrix was read, never copied or faulted in
    assert path.stat().st_size < 256_000  # kilobytes (about 100), not 185 MB
    active = np.unique(TC2011.indices_batch(O[:499]))  # every feature of a state that was learned from
    assert np.array_equal(read_checkpoint(path)[1]["learner"]["W_rows"], active)
    before = rss_mb()
    resumed = load_checkpoint(path)
    assert rss_mb() - before < 48  # the kept rows' pages only (<= 4 KiB each), not 185 MB
    fp2 = drive(resumed, O, R, 500)
    assert np.concatenate([fp1, fp2]).tobytes() == fp_straight.tobytes()
    assert bits(resumed) == bits(straight)


@pytest.mark.parametrize("kind", ["horde", "td"])
def test_horde_and_td_over_the_2011_features_resume(kind, tmp_path):
    O, R = stream2011(800, seed=1)
    straight, first = make(kind, n_features=TC2011.n_features), make(kind, n_features=TC2011.n_features)
    fp_straight = drive(straight, O, R, 0, TC2011)
    fp1 = drive(first, O[:500], R[:500], 0, TC2011)
    path = save_checkpoint(tmp_path / "p.npz", first)
    assert path.stat().st_size < 100_000
    resumed = load_checkpoint(path)
    fp2 = drive(resumed, O, R, 500, TC2011)
    assert np.concatenate([fp1, fp2]).tobytes() == fp_straight.tobytes()
    assert bits(resumed) == bits(straight)


# ---------------------------------------------------------------------------- several learners, version 1
def test_several_learners_in_one_file(tmp_path):
    O, R = stream(900)
    pair = {"horde": make("horde"), "ac": make("ac")}
    straight = {"horde": make("horde"), "ac": make("ac")}
    fp = {k: drive(v, O, R, 0) for k, v in straight.items()}
    fp1 = {k: drive(v, O[:400], R[:400], 0) for k, v in pair.items()}
    path = save_checkpoint(tmp_path / "pair.npz", pair, extra={"preset": "pilarski2013/w-predictive-acrl"})
    meta, states = read_checkpoint(path)
    assert sorted(meta["learners"]) == ["ac", "horde"] and meta["learners"]["ac"]["class"] == "ActorCritic"
    loaded = load_learners(path)
    for k in pair:
        assert np.concatenate([fp1[k], drive(loaded[k], O, R, 400)]).tobytes() == fp[k].tobytes()
        assert bits(loaded[k]) == bits(straight[k])
    with pytest.raises(CheckpointError, match=r"pair\.npz: holds 2 learners \(ac, horde\).*load_learners"):
        load_checkpoint(path)
    into = {"horde": make("horde"), "ac": make("ac")}
    assert load_learners(path, into=into) == into
    assert bits(into["ac"]) == bits(pair["ac"]) and bits(into["horde"]) == bits(pair["horde"])
    with pytest.raises(CheckpointError, match=r"holds learners \['ac', 'horde'\], expected \['ac'\]"):
        load_learners(path, into={"ac": make("ac")})
    with pytest.raises(CheckpointError, match=r"learner 'horde': holds a Horde, not a TDLambda"):
        load_learners(path, into={"ac": make("ac"), "horde": make("td")})


def test_restoring_several_learners_is_all_or_nothing(tmp_path):
    O, R = stream(300)
    saved = {"a": make("td"), "b": make("td")}
    for v in saved.values():
        drive(v, O, R, 0)
    path = save_checkpoint(tmp_path / "ab.npz", saved)
    bad = np.array([0, TC.n_features + 5], dtype=np.int64)  # a trace row outside the features, its hash right
    rewrite(path, replace={"b/trace_idx": bad, "b/trace_val": np.ones((2, 1))}, rehash=True)
    into = {"a": make("td"), "b": make("td")}
    drive(into["a"], O[:50], R[:50], 0)
    before = bits(into["a"]), bits(into["b"])
    with pytest.raises(CheckpointError, match=r"ab\.npz: learner 'b': state does not fit.*outside"):
        load_learners(path, into=into)
    assert (bits(into["a"]), bits(into["b"])) == before  # 'a' had been restored, and was put back


@pytest.mark.parametrize("kind", ["ac", "td"])
def test_version_1_files_still_load(kind, tmp_path):
    O, R = stream(900)
    straight, first = make(kind), make(kind)
    fp = drive(straight, O, R, 0)
    fp1 = drive(first, O[:400], R[:400], 0)
    path = write_v1(tmp_path / "v1.npz", first, first.W if kind == "ac" else first.w[:, None])
    meta, states = read_checkpoint(path)
    assert meta["version"] == 1 and meta["extra"] == {"note": "v1"} and "W" in states["learner"]
    resumed = load_checkpoint(path)
    assert np.concatenate([fp1, drive(resumed, O, R, 400)]).tobytes() == fp.tobytes()
    assert bits(resumed) == bits(straight)
    assert bits(load_learners(path)["learner"]) == bits(first)
    assert bits(load_checkpoint(path, into=make(kind))) == bits(first)


# ---------------------------------------------------------------------------- compatibility
def test_compatibility_names_each_structural_difference():
    base = make("ac")
    assert compatibility(base, make("ac", alpha_v=0.5, alpha_mu=0.1, gamma=0.5, seed=9)) == []  # not structural
    cases = [
        (make("horde"), ["class: expected ActorCritic, got Horde"]),
        (make("ac", n_actions=1), ["number of actions: expected 2, got 1"]),
        (
            make("ac", action_low=-1.0),
            ["action range: expected low [-2, -2] high [2, 2], got low [-1, -1] high [2, 2]"],
        ),
        (
            make("ac", tiles=TileCoder([(0, 1)] * 4, [Tiling((0, 1, 2), 6, 8)], memory_size=2000)),
            ["number of inputs: expected 3, got 4"],
        ),
        (
            make("ac", tiles=TileCoder([(0, 1), (0, 1), (-1, 1)], [Tiling((0, 1, 2), 6, 8)], memory_size=2000)),
            ["range of input 2: expected [0, 1], got [-1, 1]"],
        ),
        (
            make("ac", tiles=TileCoder([(0, 1)] * 3, [Tiling((0, 1, 2), 5, 8)], memory_size=2000)),
            ["tilings: expected [inputs (0, 1, 2) N=6 x8], got [inputs (0, 1, 2) N=5 x8]"],
        ),
        (
            make("ac", tiles=TileCoder([(0, 1)] * 3, [Tiling((0, 1, 2), 6, 8)], memory_size=500)),
            ["memory size: expected 2000, got 500", "feature count: expected 2001, got 501"],
        ),
        (
            make("ac", tiles=TileCoder([(0, 1)] * 3, [Tiling((0, 1, 2), 6, 8)])),
            ["memory size: expected 2000, got None", "feature count: expected 2001, got 1729"],
        ),
    ]
    for got, phrases in cases:
        assert compatibility(base, got) == phrases
    h = make("horde")
    assert compatibility(h, make("horde", gvfs=[GVF("a", 0.9, 0.9, 0.2), GVF("b", 0.1, 0.1, 0.1)])) == []
    assert compatibility(h, make("horde", gvfs=[GVF("a", 0.97, 0.999, 0.1)])) == [
        "number of GVFs: expected 2, got 1",
        "GVF names: expected ['a', 'b'], got ['a']",
    ]
    assert compatibility(h, make("horde", gvfs=[GVF("a", 0.97, 0.999, 0.1), GVF("c", 0.5, 0.7, 0.1)])) == [
        "GVF names: expected ['a', 'b'], got ['a', 'c']"
    ]
    assert compatibility(make("td"), make("td", n_features=50)) == ["n_features: expected 2001, got 50"]
    assert compatibility(make("td"), make("true_online")) == ["class: expected TDLambda, got TrueOnlineTDLambda"]


def test_load_compatible_refuses_a_checkpoint_that_does_not_fit(tmp_path):
    O, R = stream(200)
    trained = make("ac", alpha_v=0.02)
    drive(trained, O, R, 0)
    path = save_checkpoint(tmp_path / "trained.npz", trained)
    got = load_compatible(path, make("ac"))  # another step size is not structural: loaded as trained
    assert got.alpha_v == 0.02 and bits(got) == bits(trained)
    with pytest.raises(CheckpointError, match=r"trained\.npz: does not fit: number of actions: expected 1, got 2"):
        load_compatible(path, make("ac", n_actions=1))
    with pytest.raises(CheckpointError, match=r"trained\.npz: does not fit: class: expected Horde, got ActorCritic"):
        load_compatible(path, make("horde"))
    pair = save_checkpoint(tmp_path / "pair.npz", {"horde": make("horde"), "ac": trained})
    assert sorted(load_compatible(pair, {"horde": make("horde"), "ac": make("ac")})) == ["ac", "horde"]
    with pytest.raises(
        CheckpointError,
        match=r"pair\.npz: does not fit: learner 'horde': number of GVFs: expected 1, "
        r"got 2; learner 'horde': GVF names: expected \['a'\], got \['a', 'b'\]; "
        r"learner 'ac': action range: expected low \[-1, -1\] high \[2, 2\], "
        r"got low \[-2, -2\] high \[2, 2\]$",
    ):
        load_compatible(pair, {"horde": make("horde", gvfs=[GVF("a", 0.9, 0.9, 0.1)]), "ac": make("ac", action_low=-1)})
    with pytest.raises(CheckpointError, match=r"holds learners \['ac', 'horde'\], the controller expects \['ac'\]"):
        load_compatible(pair, {"ac": make("ac")})


def test_mismatch_names_parameters(tmp_path):
    p = save_checkpoint(tmp_path / "m.npz", make("td"))
    with pytest.raises(CheckpointError, match=r"m\.npz: parameters differ from the learner's: \['alpha'\]$"):
        load_checkpoint(p, into=make("td", alpha=0.1))
    with pytest.raises(CheckpointError, match=r"parameters differ.*\['n_features'\] \(n_features: expected 50"):
        load_checkpoint(p, into=make("td", n_features=50))
    with pytest.raises(CheckpointError, match="holds a TDLambda, not a Horde"):
        load_checkpoint(p, into=make("horde"))


# ---------------------------------------------------------------------------- integrity
@pytest.fixture
def saved(tmp_path):
    O, R = stream(300)
    td = make("td")
    drive(td, O, R, 0)
    return save_checkpoint(tmp_path / "c.npz", td)


def test_tampered_array_in_a_valid_zip_is_refused_by_the_hash(saved, monkeypatch):
    _, states = read_checkpoint(saved)
    vals = states["learner"]["W_vals"].copy()
    vals[3, 0] += 1.0  # same dtype and shape, fresh zip CRCs, the metadata's SHA-256 left as it was
    rewrite(saved, replace={"learner/W_vals": vals})
    with pytest.raises(CheckpointError, match=r"c\.npz: array 'learner/W_vals' does not match its checksum"):
        load_checkpoint(saved)
    # what the hash alone catches: without it the altered weights load silently
    monkeypatch.setattr(ck, "_check_digest", lambda *a: None)
    assert load_checkpoint(saved).get_state()["W_vals"].tobytes() == vals.tobytes()


def test_arrays_their_dtypes_and_shapes_must_be_those_the_metadata_lists(saved):
    raw, steps = saved.read_bytes(), read_checkpoint(saved)[1]["learner"]["steps"]
    cases = [
        (
            {"replace": {"learner/steps": steps.astype(np.int32)}},
            r"array 'learner/steps' is int32\[1\], "
            r"metadata says int64\[1\]",
        ),
        (
            {"replace": {"learner/steps": np.zeros(2, dtype=np.int64)}},
            r"array 'learner/steps' is int64\[2\], metadata says int64\[1\]",
        ),
        (
            {"drop": ["learner/steps"]},
            r"arrays do not match the metadata \(missing \['learner/steps'\], unexpected \[\]\)",
        ),
        (
            {"replace": {"learner/more": np.zeros(1)}},
            r"arrays do not match the metadata \(missing \[\], "
            r"unexpected \['learner/more'\]\)",
        ),
    ]
    for change, message in cases:
        saved.write_bytes(raw)
        rewrite(saved, **change)
        with pytest.raises(CheckpointError, match=r"c\.npz: " + message):
            load_checkpoint(saved)


def test_format_version_and_metadata_are_checked(saved):
    raw = saved.read_bytes()
    cases = [
        (lambda m: m.update(format="other"), r"format is 'other', expected 'myolearn-checkpoint'"),
        (lambda m: m.update(version=3), r"format version 3 is not supported \(this reads versions 1, 2\)"),
        (lambda m: m.update(version="2"), r"format version '2' is not supported"),
        (lambda m: m.pop("learners"), r"metadata is malformed: 'learners' must be a non-empty object"),
        (lambda m: m["learners"]["learner"].update(**{"class": "Nope"}), r"unknown learner class 'Nope'"),
        (lambda m: m["learners"]["learner"]["params"].update(alpha=-1.0), r"cannot rebuild TDLambda.*alpha"),
    ]
    for edit, message in cases:
        saved.write_bytes(raw)
        rewrite(saved, edit_meta=edit)
        with pytest.raises(CheckpointError, match=r"c\.npz: " + message):
            load_checkpoint(saved)


def test_truncated_missing_and_foreign_files_are_refused(saved, tmp_path):
    raw = saved.read_bytes()
    for cut in (len(raw) - 1, len(raw) - 30, len(raw) // 2, 200, 40):
        saved.write_bytes(raw[:cut])
        with pytest.raises(CheckpointError, match=r"c\.npz: truncated or corrupted archive"):
            load_checkpoint(saved)
    for cut in (0, 3):
        saved.write_bytes(raw[:cut])
        with pytest.raises(CheckpointError, match=r"c\.npz: not a myolearn checkpoint"):
            load_checkpoint(saved)
    with pytest.raises(CheckpointError, match=r"missing\.npz: no such file"):
        load_checkpoint(tmp_path / "missing.npz")
    with pytest.raises(CheckpointError, match=r"is not a file"):
        load_checkpoint(tmp_path)
    np.savez(tmp_path / "plain.npz", a=np.zeros(3))
    with pytest.raises(CheckpointError, match=r"plain\.npz: not a myolearn checkpoint \(no __meta__ entry\)"):
        load_checkpoint(tmp_path / "plain.npz")
    (tmp_path / "junk.npz").write_text("hello")
    with pytest.raises(CheckpointError, match=r"junk\.npz: not a myolearn checkpoint \(not a zip archive"):
        load_checkpoint(tmp_path / "junk.npz")
    np.save(tmp_path / "one.npy", np.zeros(3))
    with pytest.raises(CheckpointError, match=r"one\.npy: not a myolearn checkpoint \(a single \.npy array"):
        load_checkpoint(tmp_path / "one.npy")
    (tmp_path / "p.pkl").write_bytes(pickle.dumps({"W": np.zeros(3)}))
    with pytest.raises(CheckpointError, match=r"p\.pkl: not a myolearn checkpoint"):
        load_checkpoint(tmp_path / "p.pkl")


def test_pickled_content_is_never_unpickled(saved):
    rewrite(saved, replace={"learner/steps": np.array([object()], dtype=object)})
    with pytest.raises(CheckpointError, match=r"c\.npz: unreadable entry 'learner/steps'.*allow_pickle"):
        load_checkpoint(saved)
    rewrite(saved, replace={"learner/steps": np.zeros(1, dtype=np.int64)}, rehash=True)
    with zipfile.ZipFile(saved, "a") as z:
        z.writestr("notes.txt", b"not an array")
    with pytest.raises(CheckpointError, match=r"entry 'notes.txt' is not a NumPy array"):
        load_checkpoint(saved)
    rewrite(saved, drop=["notes.txt"])
    with zipfile.ZipFile(saved) as z:
        entries = {n: z.read(n) for n in z.namelist()}
    for meta, message in (
        (b"\xff\xfe", "metadata is not valid JSON"),
        (b"[1, 2]", "metadata is malformed: a JSON list"),
    ):
        entries["__meta__.npy"] = npy(np.frombuffer(meta, dtype=np.uint8))
        with zipfile.ZipFile(saved, "w") as z:
            for k, b in entries.items():
                z.writestr(k, b)
        with pytest.raises(CheckpointError, match=r"c\.npz: " + message):
            load_checkpoint(saved)


def test_a_failed_save_never_touches_the_previous_checkpoint(tmp_path):
    O, R = stream(400)
    a = make("ac")
    p = save_checkpoint(tmp_path / "keep.npz", a)
    good = p.read_bytes()
    drive(a, O, R, 0)

    def unchanged():
        assert p.read_bytes() == good and [q.name for q in tmp_path.iterdir()] == ["keep.npz"]

    soft, hard = resource.getrlimit(resource.RLIMIT_FSIZE)
    resource.setrlimit(resource.RLIMIT_FSIZE, (len(good) + 1024, hard))  # a real "file too large" mid-write
    try:
        with pytest.raises(OSError, match="File too large") as e:
            save_checkpoint(p, a)
    finally:
        resource.setrlimit(resource.RLIMIT_FSIZE, (soft, hard))
    assert any("keep.npz" in n for n in e.value.__notes__)
    unchanged()
    with pytest.raises(TypeError, match="not JSON-serialisable"):
        save_checkpoint(p, a, extra={"when": object()})
    with pytest.raises(ValueError, match="learner name 'a/b'"):
        save_checkpoint(p, {"a/b": a})
    with pytest.raises(ValueError, match="learners is empty"):
        save_checkpoint(p, {})
    with pytest.raises(TypeError, match=r"learners\['x'\] is a dict, not a Learner"):
        save_checkpoint(p, {"x": {}})

    class Broken(TDLambda):
        def get_state(self):
            raise RuntimeError("state unavailable")

    with pytest.raises(RuntimeError, match="state unavailable"):
        save_checkpoint(p, {"ok": a, "broken": Broken(10, alpha=0.1, gamma=0.9, lambda_=0.5)})
    unchanged()
    (tmp_path / "folder.npz").mkdir()
    with pytest.raises(OSError):
        save_checkpoint(tmp_path / "folder.npz", a)
    assert sorted(q.name for q in tmp_path.iterdir()) == ["folder.npz", "keep.npz"]
    assert load_checkpoint(p).steps == 0  # still the first checkpoint, and readable
