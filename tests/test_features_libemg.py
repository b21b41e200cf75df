"""LibEMG's features: each against LibEMG's MATLAB values, hand-computed cases and independent
implementations, their scale and sign properties, the causal stream equal to offline, and bad input."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg
import scipy.signal
import scipy.stats
from hypothesis import given
from hypothesis import strategies as st

from myolearn.io import load_libemg_reference
from myolearn.signals.features import FEATURE_GROUPS, FEATURES, expand, extract, extract_windows, windows
from myolearn.signals.streaming_features import StreamingFeatures

WINDOW, INCREMENT = 200, 25  # LibEMG's get_feature_values.m
GRID = 128 / 127  # MATLAB's linspace(0, fs/2, n/2) over ours, k fs / n, for n = 256
NO_REFERENCE = {"AR9", "ACT", "MOB", "COMP", "ISD", "COR", "MDIFF", "MLK"}


# ---------------------------------------------------------------------------- LibEMG's MATLAB reference
@pytest.fixture(scope="module")
def reference(shared_data):
    rec, ref = load_libemg_reference(shared_data / "libemg_reference")
    return rec.data, ref


def _rounding(ref: np.ndarray) -> np.ndarray:
    """Half a unit of the 5th significant digit of each value: MATLAB's csvwrite writes ``%.5g``."""
    a = np.abs(ref)
    return 0.5 * 10.0 ** (np.floor(np.log10(np.where(a > 0, a, 1.0))) - 4)


def _within_rounding(ours: np.ndarray, ref: np.ndarray) -> bool:
    return ours.shape == ref.shape and bool((np.abs(ours - ref) <= 1.0001 * _rounding(ref) + 1e-12).all())


@pytest.mark.data
def test_every_reference_feature_is_registered(reference):
    _, ref = reference
    assert len(ref) == 37 and set(ref) == set(FEATURES) - NO_REFERENCE, sorted(set(ref) ^ set(FEATURES))


@pytest.mark.data
@pytest.mark.parametrize("name", sorted(set(FEATURES) - NO_REFERENCE))
def test_feature_equals_matlab_reference(reference, name):
    """Equal to the reference's 5 significant digits (exactly, for counts, MPK, MAVSLP and the sums IAV, WL,
    MAV of integer samples). Two stated differences: MNF, MDF and SM's reference uses the frequency grid
    ``k fs / (n - 2)`` (ours ``k fs / n``), a factor 128/127 (squared for SM, of order 2); FUZZYEN's takes
    its tolerance from each channel's standard deviation over the whole recording (``FUZZYEN_scale``)."""
    x, ref = reference
    params = {"FUZZYEN_scale": x.std(axis=0, ddof=1)} if name == "FUZZYEN" else None
    ours = extract(x, [name], WINDOW, INCREMENT, params)[name]
    assert ours.shape[0] == (x.shape[0] - WINDOW) // INCREMENT + 1 == 13
    factor = {"MNF": GRID, "MDF": GRID, "SM": GRID**2}.get(name)
    if factor is not None:
        assert not _within_rounding(ours, ref[name])  # the grid is the whole difference:
        ours = ours * factor
    assert _within_rounding(ours, ref[name]), np.max(np.abs(ours - ref[name]) / _rounding(ref[name]))
    if name in ("MAV", "IAV", "WL", "ZC", "SSC", "WAMP", "MPK", "MAVSLP"):
        assert np.allclose(ours, ref[name], rtol=0, atol=1e-9)


@pytest.mark.data
def test_fuzzyen_with_each_windows_own_tolerance_is_not_the_reference(reference):
    """The default (each window's own standard deviation, causal) is a different number from the
    reference's whole-recording tolerance: the parameter is what matches it, not a loose tolerance."""
    x, ref = reference
    ours = extract(x, ["FUZZYEN"], WINDOW, INCREMENT)["FUZZYEN"]
    assert np.isfinite(ours).all() and np.max(np.abs(ours - ref["FUZZYEN"])) > 0.05


# ---------------------------------------------------------------------------- hand-computed and independent
def _one(x, name, params=None):
    """Feature ``name`` of the single window ``x`` (N,) or (N, C)."""
    x = np.asarray(x, dtype=np.float64)
    x = x[:, None] if x.ndim == 1 else x
    return extract(x, [name], x.shape[0], 1, params)[name][0]


def test_counts_by_hand():
    x = [1.0, -1.0, 2.0, 2.0, -3.0, 0.0, 1.0]
    assert _one(x, "ZC")[0] == 3  # 1|-1, -1|2, 2|-3; the exact 0 is no crossing
    # slopes -2, 3, 0, -5, 3, 1: changes at samples 1, 2 (flat step), 3 (flat step), 4
    assert _one(x, "SSC")[0] == 4
    assert _one(x, "SSC", {"SSC_threshold": 7.0})[0] == 1  # (x1-x0)(x1-x2) = 6, 0, 0, 15, -3
    assert _one(x, "WAMP", {"WAMP_threshold": 2.5})[0] == 3  # |d| = 2, 3, 0, 5, 3, 1
    assert _one(x, "WL")[0] == 14 and _one(x, "MPK")[0] == 2 and _one(x, "IAV")[0] == 10


def test_amplitudes_by_hand():
    assert _one([4.0, -9.0], "MSR")[0] == pytest.approx(np.hypot(2.0, 3.0) / 2)  # |mean(2, 3i)|
    assert _one([0.0, 3.0, 4.0, 1.0], "MZP")[0] == pytest.approx(np.sqrt((9 + 1 + 9) / 4))
    assert _one([-2.0, 1.0], "TM")[0] == pytest.approx(4.5) and _one([-2.0, 1.0], "TM", {"TM_order": 2})[0] == 2.5
    assert _one([0.0, np.e - 1], "LD")[0] == pytest.approx(np.exp(0.5))
    assert _one([0.0, 3.0, 4.0, 1.0], "DASDV")[0] == pytest.approx(np.sqrt(19 / 3))
    assert _one([0.0, 3.0, 4.0, 1.0], "MAVFD")[0] == pytest.approx(7 / 3)
    assert _one([0.0, 3.0, 4.0, 1.0], "MFL")[0] == pytest.approx(np.log10(7))


def test_hjorth_and_itd_by_hand():
    x = [0.0, 3.0, 4.0, 1.0]  # d1 = 3, 1, -3; d2 = -2, -4: a0 = 26/4, a2 = 19/4, a4 = 20/4
    f = {n: _one(x, n)[0] for n in FEATURE_GROUPS["HJORTH"] + FEATURE_GROUPS["ITD"]}
    assert f["ACT"] == 6.5 and f["ISD"] == 26.0 and f["MDIFF"] == 4.75
    assert f["MOB"] == pytest.approx(np.sqrt(4.75 / 6.5)) and f["COMP"] == pytest.approx(np.sqrt(5 / 4.75))
    assert f["COR"] == pytest.approx(4.75 / (5 * 26)) and f["MLK"] == pytest.approx(np.log(8) / 4)


def test_mavslp_segments_channel_major():
    x = np.array([[1, 0], [1, 0], [3, -6], [3, 0], [2, 0], [-2, 0]], dtype=float)
    assert np.allclose(_one(x, "MAVSLP"), [2 / 3, -2.0])  # halves of 3: (1+1+3)/3 -> (3+2+2)/3; 2 -> 0
    # three segments of 2: MAV 1, 3, 2 and 0, 3, 0, channel 0's slopes then channel 1's
    assert _one(x, "MAVSLP", {"MAVSLP_segment": 3}).tolist() == [2.0, -1.0, 3.0, -3.0]


def test_l_scale_is_half_the_mean_absolute_difference():
    x = np.random.default_rng(3).normal(size=(57, 2))
    gini = np.abs(x[:, None, :] - x[None, :, :]).sum(axis=(0, 1)) / (57 * 56)
    assert np.allclose(_one(x, "LS"), gini / 2, rtol=1e-12)


def test_skew_kurt_are_scipys_biased_estimates():
    x = np.random.default_rng(4).gamma(2.0, size=(300, 3))
    assert np.allclose(_one(x, "SKEW"), scipy.stats.skew(x, axis=0), rtol=1e-10)
    assert np.allclose(_one(x, "KURT"), scipy.stats.kurtosis(x, axis=0, fisher=False), rtol=1e-10)


@pytest.mark.parametrize("order", [1, 2, 4, 9])
def test_ar_is_yule_walker(order):
    x = scipy.signal.lfilter([1.0], [1.0, -0.6, 0.2], np.random.default_rng(order).normal(size=(120, 2)), axis=0)
    ours = _one(x, "AR", {"AR_order": order}).reshape(2, order)  # channel-major
    for c in range(2):
        r = np.array([x[: 120 - k, c] @ x[k:, c] for k in range(order + 1)])
        assert np.allclose(ours[c], -scipy.linalg.solve_toeplitz(r[:order], r[1:]), rtol=1e-8, atol=1e-12)
    if order == 9:
        assert np.array_equal(_one(x, "AR9"), ours.ravel())


def test_cc_recursion_by_hand():
    x = np.random.default_rng(5).normal(size=(80, 1))
    a = _one(x, "AR", {"AR_order": 3})
    c1 = -a[0]
    c2 = -a[1] - (1 - 1 / 2) * a[1] * c1
    c3 = -a[2] - ((1 - 1 / 3) * a[2] * c2 + (1 - 2 / 3) * a[2] * c1)
    assert np.allclose(_one(x, "CC", {"CC_order": 3}), [c1, c2, c3], rtol=1e-12)


def test_spectrum_of_a_sine_on_a_bin():
    fs, n, k, amp = 2000.0, 256, 20, 3.0
    f0 = k * fs / n
    x = amp * np.sin(2 * np.pi * f0 * np.arange(n) / fs)
    p = {"MNF_fs": fs, "MDF_fs": fs, "SM_fs": fs}
    assert _one(x, "MNF", p)[0] == pytest.approx(f0, rel=1e-9)
    assert _one(x, "MDF", p)[0] == f0
    assert _one(x, "MNP")[0] == pytest.approx(amp**2 / 4 / (n / 2), rel=1e-9)  # |X/N|^2 = A^2/4 at bin k
    assert _one(x, "SM", {**p, "SM_order": 0})[0] == pytest.approx(amp**2 / 4, rel=1e-9)
    assert _one(x, "SM", p)[0] == pytest.approx(amp**2 / 4 * f0**2, rel=1e-9)


def test_phasor_of_two_opposite_channels():
    x = np.array([[1.0, 0.0], [-1.0, 2.0], [1.0, 0.0], [-1.0, 2.0]])  # angles 0 and pi: D = r0 + r1
    r, rd = np.sqrt((x * x).mean(axis=0)), np.sqrt((np.diff(x, axis=0) ** 2).mean(axis=0))
    assert np.allclose(_one(x, "RMSPHASOR"), [np.log(r.sum()), np.log(r.sum() / rd.sum())])
    wl, wl2 = np.abs(np.diff(x, axis=0)).sum(axis=0), np.abs(np.diff(x, n=2, axis=0)).sum(axis=0)
    assert np.allclose(_one(x, "WLPHASOR"), [np.log(wl.sum()), np.log(wl.sum() / wl2.sum())])


def _sampen_brute(x, m, frac):
    """LibEMG's sample entropy from its definition, with full distance matrices."""
    n, r = len(x), frac * x.std(ddof=1)
    res = []
    for k in (m, m + 1):
        t = np.lib.stride_tricks.sliding_window_view(x, k)
        d = np.abs(t[: n - k, None, :] - t[None, :, :]).max(axis=2)
        res.append(((d <= r).sum(axis=1) - 1).mean() / (n - m - 1))
    return np.log((res[0] + np.spacing(1)) / (res[1] + np.spacing(1)))


def _fuzzyen_brute(x, m, r, power):
    n, res = len(x), []
    for k in (m, m + 1):
        t = np.lib.stride_tricks.sliding_window_view(x, k)
        t = t - t.mean(axis=1, keepdims=True)
        d = np.abs(t[: n - k, None, :] - t[None, :, :]).max(axis=2)
        res.append(((np.exp(-(d**power) / r).sum(axis=1) - 1) / (n - k - 1)).sum() / (n - k))
    return np.log((res[0] + np.spacing(1)) / (res[1] + np.spacing(1)))


@pytest.mark.parametrize("m", [1, 2, 3])
def test_entropies_equal_their_definitions(m):
    rng = np.random.default_rng(m)
    x = np.round(rng.normal(size=(90, 3)) * 4)  # integers: many ties, many distances at the tolerance
    ours = _one(x, "SAMPEN", {"SAMPEN_dim": m, "SAMPEN_tolerance": 0.25})
    assert np.allclose(ours, [_sampen_brute(x[:, c], m, 0.25) for c in range(3)], rtol=1e-12)
    for power in (1, 2, 3):
        p = {"FUZZYEN_dim": m, "FUZZYEN_tolerance": 0.3, "FUZZYEN_win": power}
        brute = [_fuzzyen_brute(x[:, c], m, 0.3 * x[:, c].std(ddof=1), power) for c in range(3)]
        assert np.allclose(_one(x, "FUZZYEN", p), brute, rtol=1e-10)
    scale = np.array([1.0, 2.0, 5.0])
    brute = [_fuzzyen_brute(x[:, c], m, 0.3 * scale[c], 2) for c in range(3)]
    assert np.allclose(_one(x, "FUZZYEN", {"FUZZYEN_dim": m, "FUZZYEN_scale": scale}), brute, rtol=1e-10)


def test_entropies_of_a_flat_window_are_the_count_ratio():
    x = np.full((50, 1), 3.0)
    assert _one(x, "SAMPEN")[0] == pytest.approx(np.log(48 / 47))  # every template matches
    # r = 0: alike at distance 0, so all of them: (48 * 48 / (47 * 48)) / (47 * 47 / (46 * 47))
    assert _one(x, "FUZZYEN")[0] == pytest.approx(np.log((48 / 47) / (47 / 46)))


# ---------------------------------------------------------------------------- properties
_LINEAR = ["MAV", "IAV", "RMS", "WL", "LS", "DASDV", "MAVFD", "MZP", "PAP", "MAVSLP"]
_INVARIANT = ["ZC", "SSC", "MNF", "MDF", "KURT", "AR", "CC", "AR9", "SAMPEN", "WLF", "MOB", "COMP"]


@given(st.integers(0, 10_000), st.sampled_from([-4.0, -0.5, 0.25, 2.0, 8.0]))
def test_scale(seed, c):
    """Scaling by a power of two (exact in floating point): amplitudes by |c|, powers by c^2, shapes not."""
    x = np.random.default_rng(seed).normal(size=(64, 3))
    x += 0.1 * np.sign(x)  # |x| >= 0.1: WLF's ln(x^2 + eps) is ln(x^2) to 1e-14
    f, g = extract(x, FEATURES, 32, 16), extract(c * x, FEATURES, 32, 16)
    for n in _LINEAR:
        assert np.allclose(g[n], abs(c) * f[n], rtol=1e-12), n
    for n in ("VAR", "MNP", "SM", "ACT", "ISD", "MDIFF"):
        assert np.allclose(g[n], c * c * f[n], rtol=1e-12), n
    assert np.allclose(g["TM"], abs(c) ** 3 * f["TM"], rtol=1e-12)
    assert np.allclose(g["MSR"], np.sqrt(abs(c)) * f["MSR"], rtol=1e-12)
    assert np.allclose(g["SKEW"], np.sign(c) * f["SKEW"], rtol=1e-10)
    assert np.allclose(g["COR"], f["COR"] / (c * c), rtol=1e-12)
    assert np.allclose(g["MLK"], f["MLK"] + np.log(abs(c)) / 32, rtol=1e-12)
    if c > 0:
        assert np.allclose(g["MPK"], c * f["MPK"], rtol=1e-12)
    for n in _INVARIANT:
        assert np.allclose(g[n], f[n], rtol=1e-9, atol=1e-9 if n == "WLF" else 0), n
    for n in ("RMSPHASOR", "WLPHASOR"):  # ln D shifts by ln|c|, ln(D / D') is invariant
        k = f[n].shape[1] // 2
        assert np.allclose(g[n][:, :k], f[n][:, :k] + np.log(abs(c)), rtol=1e-12), n
        assert np.allclose(g[n][:, k:], f[n][:, k:], rtol=1e-9, atol=1e-12), n


def test_rms_squared_is_var_and_var_is_numpys_for_zero_mean():
    x = np.random.default_rng(6).normal(size=(400, 4))
    f = extract(x, ["RMS", "VAR"], 100, 50)
    assert np.allclose(f["RMS"] ** 2, f["VAR"], rtol=1e-14)
    w = windows(x, 100, 50)
    zero_mean = w - w.mean(axis=1, keepdims=True)
    assert np.allclose(extract_windows(zero_mean, ["VAR"])["VAR"], zero_mean.var(axis=1), rtol=1e-12)
    assert not np.allclose(f["VAR"], w.var(axis=1), rtol=1e-12)  # with a mean, LibEMG's VAR is not np.var


def test_constant_signal():
    x = np.full((40, 2), -1.5)
    f = extract(x, ["ZC", "WL", "WAMP", "SSC", "MAV", "MPK", "MDF"], 40, 1)
    assert f["ZC"].tolist() == f["WL"].tolist() == f["WAMP"].tolist() == [[0.0, 0.0]]
    assert f["SSC"].tolist() == [[38.0, 38.0]]  # LibEMG's >= 0: every flat step is a change
    assert f["MAV"].tolist() == [[1.5, 1.5]] and f["MPK"].tolist() == [[-1.5, -1.5]] and f["MDF"].tolist() == [[0, 0]]


def test_tdpsd_features_are_orientations_in_unit_interval():
    x = np.random.default_rng(7).normal(size=(500, 3)) * 50
    for n, v in extract(x, "TDPSD", 100, 25).items():
        assert np.isfinite(v).all() and (np.abs(v) <= 1).all(), n


def test_groups_are_libemgs():
    assert FEATURE_GROUPS["HTD"] == ["MAV", "ZC", "SSC", "WL"]
    assert FEATURE_GROUPS["TDAR"] == ["MAV", "ZC", "SSC", "WL", "AR"]
    assert FEATURE_GROUPS["LS9"] == ["LS", "MFL", "MSR", "WAMP", "ZC", "RMS", "IAV", "DASDV", "VAR"]
    assert FEATURE_GROUPS["HJORTH"] == ["ACT", "MOB", "COMP"] and FEATURE_GROUPS["ITD"] == [
        "ISD",
        "COR",
        "MDIFF",
        "MLK",
    ]
    assert set(FEATURE_GROUPS) == {"HTD", "TSTD", "LS4", "LS9", "TD4", "TD9", "TDPSD", "TDAR", "COMB", "ITD", "HJORTH"}
    assert FEATURE_GROUPS["TD4"] == FEATURE_GROUPS["LS4"] and FEATURE_GROUPS["TD9"] == FEATURE_GROUPS["LS9"]
    assert expand(["HTD", "WL", "TDAR"]) == ["MAV", "ZC", "SSC", "WL", "AR"]
    x = np.random.default_rng(8).normal(size=(100, 2))
    assert list(extract(x, "COMB", 50, 50)) == ["WL", "SSC", "LD", "AR9"]
    assert extract(x, "COMB", 50, 50)["AR9"].shape == (2, 18)


# ---------------------------------------------------------------------------- the causal stream
_ALL = list(FEATURES)


@given(st.data())
def test_streaming_equals_offline(data):
    """Any chunking (empty chunks, single samples, an increment beyond the window): the same windows, in
    order, bit for bit, each emitted by the chunk that holds its last sample."""
    window = data.draw(st.integers(10, 40), label="window")  # AR9 needs 10
    increment = data.draw(st.integers(1, 50), label="increment")
    n = data.draw(st.integers(0, 160), label="n")
    x = np.random.default_rng(n).normal(size=(n, 2)) * 30
    chunks = data.draw(st.lists(st.integers(0, 45), max_size=20), label="chunks")
    stream = StreamingFeatures(_ALL, window, increment, 2)
    parts, i = [], 0
    for c in [*chunks, n]:
        c = min(c, n - i)
        out = stream(x[i] if c == 1 and i % 2 else x[i : i + c])  # a lone sample as (C,) or (1, C)
        i += c
        assert stream.windows_emitted == (0 if i < window else (i - window) // increment + 1)
        parts.append(out)
    if n < window:
        assert all(len(p["MAV"]) == 0 for p in parts)
        return
    offline = extract(x, _ALL, window, increment)
    for name in _ALL:
        live = np.concatenate([p[name] for p in parts])
        assert np.array_equal(live, offline[name], equal_nan=True), name


def test_stream_emits_each_window_on_its_last_sample():
    x = np.random.default_rng(9).normal(size=(30, 1))
    s = StreamingFeatures(["MAV"], 10, 4, 1)
    emitted = [len(s(row)["MAV"]) for row in x]
    assert [i for i, e in enumerate(emitted) if e] == [9, 13, 17, 21, 25, 29]


def test_stream_refuses_bad_chunks_and_keeps_its_state():
    x = np.random.default_rng(10).normal(size=(50, 3))
    s = StreamingFeatures(["WL", "SAMPEN"], 20, 5, 3)
    s(x[:17])
    bad = x[17:30].copy()
    bad[4, 2] = np.nan
    with pytest.raises(ValueError, match=r"sample 21 \(row 4 of this chunk\) of channel 2"):
        s(bad)
    with pytest.raises(ValueError, match=r"expected a chunk \(n_samples, 3\)"):
        s(x[17:30, :2])
    live = [s(x[17:30]), s(x[30:])]
    offline = extract(x, ["WL", "SAMPEN"], 20, 5)
    for n in ("WL", "SAMPEN"):
        assert np.array_equal(np.concatenate([p[n] for p in live]), offline[n])


# ---------------------------------------------------------------------------- bad input
def test_bad_input_is_named():
    x = np.random.default_rng(11).normal(size=(100, 2))
    bad = x.copy()
    bad[37, 1] = np.inf
    cases = [
        (lambda: extract(bad, ["MAV"], 10, 5), "sample 37 of channel 1 is not finite"),
        (lambda: extract(x[:, 0], ["MAV"], 10, 5), r"x must be \(n_samples, n_channels\)"),
        (lambda: extract(x, ["MAV"], 101, 5), "window of 101 samples is longer than the recording's 100"),
        (lambda: extract(x, ["MAV"], 0, 5), "window must be an integer >= 1"),
        (lambda: extract(x, ["MAV"], 10, 2.5), "increment must be an integer >= 1"),
        (lambda: extract(x, ["MAVV"], 10, 5), "unknown feature 'MAVV'"),
        (lambda: extract(x, ["WAMP"], 10, 5, {"WAMP_treshold": 1.0}), "WAMP has no parameter 'treshold'"),
        (lambda: extract(x, ["WAMP"], 10, 5, {"WAPM_threshold": 1.0}), "'WAPM_threshold' names no feature"),
        (lambda: extract(x, ["WAMP"], 10, 5, {"WAMP_threshold": -1.0}), "WAMP_threshold must be a finite number"),
        (lambda: extract(x, ["AR"], 10, 5, {"AR_order": 0}), "AR_order must be an integer >= 1"),
        (lambda: extract(x, ["AR"], 4, 5, {"AR_order": 4}), "AR needs windows of at least 5 samples"),
        (lambda: extract(x, ["SAMPEN"], 4, 5), "SAMPEN needs windows of at least 5 samples"),
        (lambda: extract(x, ["MDF"], 10, 5, {"MDF_fs": 0}), "MDF_fs must be a finite number > 0"),
        (lambda: extract(x, ["FUZZYEN"], 10, 5, {"FUZZYEN_scale": [1.0]}), r"one finite value >= 0 per channel"),
        (lambda: extract_windows(x, ["MAV"]), r"windows must be \(n_windows, window, n_channels\)"),
        (lambda: StreamingFeatures(["SSC"], 2, 1, 2), "SSC needs windows of at least 3 samples"),
        (lambda: StreamingFeatures(["MAV"], 10, 0, 2), "increment must be an integer >= 1"),
    ]
    for call, message in cases:
        with pytest.raises(ValueError, match=message):
            call()


# ---------------------------------------------------------------------------- the benchmark's entry
def test_bench_entry_measures_every_feature():
    from myolearn.bench.features import bench_features, features_plan

    assert [n for n, _ in features_plan(True)] == ["features_all_8ch_2khz_x_realtime"]
    fig = bench_features(1, 0.5)
    assert fig.name == "features_all_8ch_2khz_x_realtime" and fig.unit == "x real time" and fig.median > 0
    d = fig.details
    assert d["features"] == len(FEATURES) and d["windows"] == (1000 - 400) // 100 + 1
    assert set(d["share_of_time"]) == set(FEATURES) and abs(sum(d["share_of_time"].values()) - 1) < 1e-3
    assert set(d["groups_x_realtime"]) == set(FEATURE_GROUPS) and d["streaming_x_realtime_median"] > 0
