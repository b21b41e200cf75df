"""Recording to rosbag2/MCAP and playback: round trip, crash safety, other bag formats, reruns."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from myolearn.io.rosbag import Playback, PlaybackError, Recorder, RecorderError
from myolearn.io.rosbag.writer import Ring


def _wait_until(cond, timeout: float = 60.0, what: str = "a condition") -> None:
    """Wait for ``cond()`` (polled every 10 ms), failing after ``timeout`` s: an event, not a fixed sleep."""
    deadline = time.monotonic() + timeout
    while not cond():
        if time.monotonic() > deadline:
            pytest.fail(f"timed out after {timeout:g} s waiting for {what}")
        time.sleep(0.01)


def _line(p: subprocess.Popen, what: str, timeout: float = 60.0) -> str:
    """The next line ``p`` prints, failing (and ending ``p``) after ``timeout`` s instead of waiting forever."""
    import threading

    got: list[str] = []
    reader = threading.Thread(target=lambda: got.append(p.stdout.readline()), daemon=True)
    reader.start()
    reader.join(timeout)
    if not got:
        p.kill()
        pytest.fail(f"timed out after {timeout:g} s waiting for {what}")
    return got[0]


def _reapable(pid: int) -> bool:
    """A child process has exited and can be waited for (``waitid`` with ``WNOWAIT``: it is left for its
    ``Popen`` to reap). A killed process's main thread shows as a zombie in /proc while its other threads are
    still exiting and holding its pipes; only once they are gone can it be waited for, and its pipes break."""
    try:
        return os.waitid(os.P_PID, pid, os.WEXITED | os.WNOHANG | os.WNOWAIT) is not None
    except ChildProcessError:
        return True


def _ended(pid: int) -> bool:
    """A process has exited (gone, or a zombie not yet reaped)."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] == "Z"
    except (FileNotFoundError, ProcessLookupError):
        return True


@pytest.mark.parametrize("writer", ["inline", "thread", "process"])
def test_round_trip(tmp_path, writer):
    s = tmp_path / "session"
    frame = np.random.default_rng(0).integers(0, 255, (48, 64, 3), dtype=np.uint8)
    with Recorder(s, metadata={"seed": 3, "config": {"rate": 200}}, segment_seconds=0.05, writer=writer) as rec:
        rec.add_stream("/arm/joint_states", "joint_state")
        rec.add_stream("/emg", "array", labels=["ch1", "ch2", "ch3", "ch4"])
        rec.add_stream("/camera", "image")
        rec.add_stream("/events", "event")
        for k in range(40):
            t = 100.0 + k * 0.005
            rec.joint_state("/arm/joint_states", t, ["elbow", "wrist"], [0.01 * k, -0.02 * k], [0.1, 0.2])
            rec.array("/emg", t, [k, k + 1, k + 2, k + 3])
            if k % 10 == 0:
                rec.image("/camera", t, frame)
                rec.event("/events", t, f"cue {k}")
    pb = Playback(s)
    assert pb.metadata["seed"] == 3 and pb.metadata["format"] == "myolearn-session"
    assert len(pb.paths) >= 3 and not pb.skipped  # several complete segments
    msgs = list(pb)
    assert len(msgs) == 40 * 2 + 4 * 2
    times = [m.t for m in msgs]
    assert times == sorted(times)
    emg = [m for m in msgs if m.topic == "/emg"]
    assert np.array_equal(np.array([m.data for m in emg]), np.arange(40)[:, None] + np.arange(4))
    assert emg[0].labels == ["ch1", "ch2", "ch3", "ch4"]
    js = [m for m in msgs if m.topic == "/arm/joint_states"]
    assert js[5].data["name"] == ["elbow", "wrist"] and np.allclose(js[5].data["position"], [0.05, -0.1])
    img = [m for m in msgs if m.kind == "image"]
    assert len(img) == 4 and np.array_equal(img[0].data, frame)
    assert [m.data for m in msgs if m.kind == "event"] == ["cue 0", "cue 10", "cue 20", "cue 30"]
    # standard ROS 2 types, as ROS 2 tools expect
    meta = (pb.paths[0] / "metadata.yaml").read_text()
    for t in (
        "sensor_msgs/msg/JointState",
        "std_msgs/msg/Float64MultiArray",
        "sensor_msgs/msg/Image",
        "std_msgs/msg/String",
        "mcap",
    ):
        assert t in meta
    with pytest.raises(FileExistsError):
        Recorder(s)


@pytest.mark.parametrize("writer", ["inline", "thread", "process"])
def test_the_callers_buffers_may_be_reused(tmp_path, writer):
    """A message is the values at the call: refilling the caller's array afterwards changes nothing."""
    buf = np.zeros(3)
    frame = np.zeros((8, 8, 3), dtype=np.uint8)
    with Recorder(tmp_path / "s", writer=writer) as rec:
        rec.add_stream("/v", "array")
        rec.add_stream("/cam", "image")
        for k in range(50):
            buf[:] = k
            frame[:] = k
            rec.array("/v", k * 0.01, buf)
            rec.image("/cam", k * 0.01, frame)
    msgs = list(Playback(tmp_path / "s"))
    assert [m.data[0] for m in msgs if m.topic == "/v"] == list(range(50))
    assert [int(m.data[0, 0, 0]) for m in msgs if m.topic == "/cam"] == list(range(50))


def test_process_writer_waits_when_its_buffer_is_full_and_drops_nothing(tmp_path):
    frames = np.random.default_rng(2).integers(0, 255, (12, 480, 640, 3), dtype=np.uint8)  # 0.92 MB each
    with Recorder(tmp_path / "s", writer="process", buffer_bytes=2**21) as rec:  # room for two frames
        rec.add_stream("/cam", "image")
        rec.add_stream("/ev", "event")
        for k, f in enumerate(frames):
            rec.image("/cam", k * 0.033, f)
            rec.event("/ev", k * 0.033, f"frame {k}")
        assert rec.waits > 0
        with pytest.raises(ValueError, match="'/cam'.*larger than the recorder's buffer"):
            rec.image("/cam", 1.0, np.zeros((1024, 1024, 3), dtype=np.uint8))
    msgs = list(Playback(tmp_path / "s"))
    got = np.array([m.data for m in msgs if m.kind == "image"])
    assert np.array_equal(got, frames)
    assert [m.data for m in msgs if m.kind == "event"] == [f"frame {k}" for k in range(12)]


def test_a_dead_writer_process_is_an_error_not_lost_data(tmp_path):
    rec = Recorder(tmp_path / "s", writer="process", segment_seconds=0.1)
    rec.add_stream("/v", "array")
    for k in range(100):
        rec.array("/v", k * 0.01, [k])
    rec.flush()
    os.kill(rec.writer_pid, signal.SIGKILL)
    _wait_until(lambda: _reapable(rec.writer_pid), what="the killed writer to end")
    with pytest.raises(RecorderError, match="writer process has ended"):  # at the latest at the next poll
        for k in range(Ring._POLL_EVERY + 1):  # usually the very next call (the writer's pipe is broken)
            rec.array("/v", 1.0 + k, [100 + k])
    with pytest.raises(RecorderError, match="writer process"):
        rec.close()
    ks = [int(m.data[0]) for m in Playback(tmp_path / "s")]
    assert ks == list(range(len(ks))) and len(ks) >= 80  # the closed segments: all but the open one


@pytest.mark.skipif(not hasattr(os, "sched_getaffinity"), reason="no CPU affinity on this platform")
def test_writer_process_runs_on_the_cpus_given_and_below_the_loop(tmp_path):
    cpu = min(os.sched_getaffinity(0))
    with Recorder(tmp_path / "s", writer="process", writer_cpus=[cpu]) as rec:
        assert os.sched_getaffinity(rec.writer_pid) == {cpu}
        assert os.sched_getscheduler(rec.writer_pid) == os.SCHED_IDLE
    with pytest.raises(ValueError, match="writer_cpus"):
        Recorder(tmp_path / "s2", writer="process", writer_cpus=[max(os.sched_getaffinity(0)) + 1000])
    with pytest.raises(ValueError, match="writer_priority"):
        Recorder(tmp_path / "s3", writer="process", writer_priority="low")


def _environ(pid: int) -> dict[str, str]:
    raw = Path(f"/proc/{pid}/environ").read_bytes().split(b"\0")
    return dict(item.decode().split("=", 1) for item in raw if b"=" in item)


@pytest.mark.skipif(not Path("/proc/self/environ").exists(), reason="reads the writer's environment from /proc")
def test_the_writer_process_gets_its_malloc_settings_unless_the_user_sets_them(tmp_path, monkeypatch):
    """WRITER_MALLOC reaches the writer process (glibc then reuses a frame's pages instead of faulting in new
    ones: the recording benchmark measures that, ``writer_faults_per_s``); a setting of the user's own wins."""
    from myolearn.io.rosbag import WRITER_MALLOC

    (key, value), *others = WRITER_MALLOC.items()
    for k in WRITER_MALLOC:
        monkeypatch.delenv(k, raising=False)
    with Recorder(tmp_path / "a", writer="process") as rec:
        env = _environ(rec.writer_pid)
    assert {k: env.get(k) for k in WRITER_MALLOC} == {
        "MALLOC_MMAP_THRESHOLD_": str(16 << 20),
        "MALLOC_TRIM_THRESHOLD_": str(64 << 20),
    }
    monkeypatch.setenv(key, "4096")
    with Recorder(tmp_path / "b", writer="process") as rec:
        env = _environ(rec.writer_pid)
    assert env[key] == "4096" and all(env[k] == v for k, v in others)


@pytest.mark.parametrize("writer", ["inline", "process"])
def test_compressed_image_streams(tmp_path, writer):
    """JPEG and PNG frames as sensor_msgs/msg/CompressedImage: PNG exact, JPEG close, both far smaller."""
    yy, xx = np.mgrid[0:480, 0:640]
    frame = np.stack([xx * 255 // 639, yy * 255 // 479, (xx + yy) * 255 // 1118], axis=-1).astype(np.uint8)
    with Recorder(tmp_path / "s", writer=writer, durable=True) as rec:
        rec.add_stream("/cam/jpeg", "image", compression="jpeg")
        rec.add_stream("/cam/png", "image", compression="png")
        rec.add_stream("/cam/raw", "image")
        for k in range(3):
            for topic in ("/cam/jpeg", "/cam/png", "/cam/raw"):
                rec.image(topic, k * 0.033, frame)
    pb = Playback(tmp_path / "s")
    meta = (pb.paths[0] / "metadata.yaml").read_text()
    assert "sensor_msgs/msg/CompressedImage" in meta and "sensor_msgs/msg/Image" in meta
    got = {m.topic: m.data for m in pb}
    assert np.array_equal(got["/cam/png"], frame) and np.array_equal(got["/cam/raw"], frame)
    assert got["/cam/jpeg"].shape == frame.shape
    assert np.abs(got["/cam/jpeg"].astype(int) - frame).mean() < 2.0  # quality 90 on a smooth image
    from rosbags.highlevel import AnyReader

    with AnyReader(pb.paths) as r:  # the bytes themselves, as a ROS 2 tool sees them
        sizes = {c.topic: len(raw) for c, _, raw in r.messages()}
        fmt = {c.topic: r.deserialize(raw, c.msgtype).format for c, _, raw in r.messages() if "jpeg" in c.topic}
    assert sizes["/cam/jpeg"] < sizes["/cam/raw"] / 10 and sizes["/cam/png"] < sizes["/cam/raw"]
    assert fmt["/cam/jpeg"] == "rgb8; jpeg compressed rgb8"
    with Recorder(tmp_path / "s2") as other, pytest.raises(ValueError, match="compression"):
        other.add_stream("/emg", "array", compression="jpeg")


def test_bad_input(tmp_path):
    rec = Recorder(tmp_path / "s")
    rec.add_stream("/emg", "array")
    with pytest.raises(KeyError, match="not declared"):
        rec.array("/nope", 0.0, [1.0])
    with pytest.raises(ValueError, match="declared as 'array'"):
        rec.event("/emg", 0.0, "x")
    with pytest.raises(ValueError, match="writer"):
        Recorder(tmp_path / "s2", writer="fork")
    with pytest.raises(ValueError, match="uint8"):
        rec.add_stream("/cam", "image")
        rec.image("/cam", 0.0, np.zeros((4, 4, 3)))
    with pytest.raises(ValueError, match="kind"):
        rec.add_stream("/x", "video")
    rec.add_stream("/jpeg", "compressed_image")
    png = _encoded(np.zeros((4, 4, 3), np.uint8), "png")
    for topic, data, fmt, problem in (
        ("/jpeg", png, "jpeg", r"'/jpeg' frame is not JPEG.*a PNG"),
        ("/jpeg", png, "gif", "format must be one of"),
        ("/jpeg", b"", "png", "is not PNG"),
        ("/jpeg", "text", "png", "must be bytes"),
        ("/cam", png, "png", "'image' without a compression"),
    ):
        with pytest.raises(ValueError, match=problem):
            rec.compressed_image(topic, 0.0, data, fmt)
    rec.close()


@pytest.mark.slow
@pytest.mark.parametrize("writer", ["inline", "process"])
def test_kill_9_loses_at_most_the_open_second(tmp_path, writer):
    """``kill -9`` of the recording process: the closed segments read back and only the open one is lost;
    with a writer process nothing handed over is lost at all, as the writer finalises on its own."""
    session, log = tmp_path / "crash", tmp_path / "handed_over.txt"
    script = textwrap.dedent(f"""
        import time, sys
        from myolearn.io.rosbag import Recorder
        rec = Recorder({str(session)!r}, segment_seconds=1.0, writer={writer!r})
        rec.add_stream("/emg", "array", labels=["a", "b"])
        print(rec.writer_pid, flush=True)
        k = 0
        with open({str(log)!r}, "w") as log:
            while True:
                t = time.time()
                rec.array("/emg", t, [k, -k])
                log.write(f"{{k}} {{t!r}}\\n")  # after the call returned: handed over
                log.flush()
                k += 1
                time.sleep(0.005)
    """)
    p = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True)
    writer_pid = _line(p, "the writer's pid").strip()
    _wait_until(lambda: (session / "segment_00003").exists(), what="three closed segments")
    os.kill(p.pid, signal.SIGKILL)
    p.wait()
    handed = [line.split() for line in log.read_text().split("\n")[:-1]]  # whole lines only: one may be cut
    if writer == "process":  # the writer finishes on its own
        _wait_until(lambda: _ended(int(writer_pid)), what="the writer to finalise the open segment and exit")
    pb = Playback(session)
    ks = [int(m.data[0]) for m in pb]
    assert ks == list(range(len(ks))) and len(ks) > 0  # nothing before the loss is missing or out of order
    if writer == "process":
        assert not pb.skipped and ks[-1] >= int(handed[-1][0])  # everything handed over
    else:
        assert len(pb.skipped) <= 1  # only the segment open at the kill (none if it fell between two)
        lost = [float(t) for k, t in handed if int(k) > ks[-1]]
        assert not lost or lost[-1] - lost[0] < 1.0  # the lost messages lie within one segment of < 1 s


def test_ctrl_c_to_the_process_group_closes_the_recording_whole(tmp_path):
    """Ctrl-C reaches the terminal's whole process group; the writer process is outside it and finishes."""
    session = tmp_path / "ctrl_c"
    # Ctrl-C as in a terminal: Python's KeyboardInterrupt handler, even if this process ignores SIGINT (a
    # runner such as mutmut's does, and an ignored signal stays ignored in the children it starts)
    script = textwrap.dedent(f"""
        import signal, time
        signal.signal(signal.SIGINT, signal.default_int_handler)
        from myolearn.io.rosbag import Recorder
        with Recorder({str(session)!r}, segment_seconds=0.2, writer="process") as rec:
            rec.add_stream("/emg", "array")
            print("ready", flush=True)
            k = 0
            try:
                while True:
                    rec.array("/emg", k * 0.005, [k])
                    k += 1
                    time.sleep(0.002)
            except KeyboardInterrupt:
                print(k, flush=True)
    """)
    p = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True, start_new_session=True)
    assert _line(p, "the recording to start").strip() == "ready"
    _wait_until(lambda: (session / "segment_00002").exists(), what="two closed segments")
    os.killpg(p.pid, signal.SIGINT)
    n = int(_line(p, "the recording to stop on Ctrl-C"))
    assert p.wait(timeout=30) == 0
    pb = Playback(session)
    ks = [int(m.data[0]) for m in pb]
    assert not pb.skipped and ks == list(range(len(ks))) and len(ks) in (n, n + 1)  # n+1: interrupted after it


def test_reads_ros1_and_sqlite_bags(tmp_path):
    from rosbags.rosbag1 import Writer as Writer1
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    ts2 = get_typestore(Stores.ROS2_HUMBLE)
    F = ts2.types["std_msgs/msg/Float64MultiArray"]
    L, D = ts2.types["std_msgs/msg/MultiArrayLayout"], ts2.types["std_msgs/msg/MultiArrayDimension"]
    msg = F(layout=L(dim=[D(label="x,y", size=2, stride=2)], data_offset=0), data=np.array([1.5, -2.5]))
    sq = tmp_path / "sqlite_bag"
    with Writer(sq, version=8, storage_plugin=StoragePlugin.SQLITE3) as w:
        c = w.add_connection("/v", F.__msgtype__, typestore=ts2)
        w.write(c, 5_000_000_000, ts2.serialize_cdr(msg, F.__msgtype__))
    m = list(Playback(sq))
    assert m[0].t == 5.0 and np.allclose(m[0].data, [1.5, -2.5]) and m[0].labels == ["x", "y"]
    ts1 = get_typestore(Stores.ROS1_NOETIC)
    F1 = ts1.types["std_msgs/msg/Float64MultiArray"]
    L1, D1 = ts1.types["std_msgs/msg/MultiArrayLayout"], ts1.types["std_msgs/msg/MultiArrayDimension"]
    b1 = tmp_path / "old.bag"
    with Writer1(b1) as w:
        c = w.add_connection("/v", F1.__msgtype__, typestore=ts1)
        w.write(
            c,
            7_000_000_000,
            ts1.serialize_ros1(
                F1(layout=L1(dim=[D1(label="x,y", size=2, stride=2)], data_offset=0), data=np.array([3.0, 4.0])),
                F1.__msgtype__,
            ),
        )
    m = list(Playback(b1))
    assert m[0].t == 7.0 and np.allclose(m[0].data, [3.0, 4.0])


def test_rerun_on_a_recording_equals_the_live_run(tmp_path):
    """Learners rerun on a recording with the same parameters reproduce the live run exactly."""
    from myolearn.features import TileCoder, Tiling
    from myolearn.learn import TDLambda

    tiles = TileCoder([(-1, 1), (-1, 1)], [Tiling((0, 1), 8, 8)])

    def learner():
        return TDLambda(tiles.n_features, alpha=0.1 / tiles.n_active, gamma=0.9, lambda_=0.8)

    rng = np.random.default_rng(1)
    obs = np.cumsum(rng.normal(0, 0.05, (400, 2)), axis=0).clip(-1, 1)
    live = learner()
    with Recorder(tmp_path / "live", metadata={"learner": live.params()}, segment_seconds=0.5) as rec:
        rec.add_stream("/obs", "array", labels=["u", "v"])
        for k in range(len(obs)):
            rec.array("/obs", k * 0.005, obs[k])
            if k:
                live.update(tiles.indices(obs[k - 1]), obs[k, 0], tiles.indices(obs[k]))
    replay = learner()
    rows = np.array([m.data for m in Playback(tmp_path / "live", topics=["/obs"])])
    for k in range(1, len(rows)):
        replay.update(tiles.indices(rows[k - 1]), rows[k, 0], tiles.indices(rows[k]))
    assert np.array_equal(live.w, replay.w)


# ---------------------------------------------------------------------------- joint states, encoded frames, tracks
@pytest.mark.parametrize("writer", ["inline", "thread", "process"])
def test_joint_states_keep_positions_velocities_and_efforts_apart(tmp_path, writer):
    """Each of the three read back as written, in every writer: a writer that swaps two must fail here."""
    names = ["shoulder", "elbow", "wrist"]
    pos = np.arange(60.0).reshape(20, 3) * 0.01  # rad
    vel = -1.0 - np.arange(60.0).reshape(20, 3)  # rad/s, every value distinct from every position and effort
    eff = 100.0 + np.arange(60.0).reshape(20, 3)
    with Recorder(tmp_path / "s", segment_seconds=0.05, writer=writer) as rec:
        rec.add_stream("/arm/joint_states", "joint_state")
        rec.add_stream("/hand/joint_states", "joint_state")
        for k in range(20):
            rec.joint_state("/arm/joint_states", k * 0.01, names, pos[k], vel[k], eff[k])
            rec.joint_state("/hand/joint_states", k * 0.01, ["grip"], [k * 0.1])  # positions only
    msgs = [m for m in Playback(tmp_path / "s") if m.topic == "/arm/joint_states"]
    for field, want in (("position", pos), ("velocity", vel), ("effort", eff)):
        assert np.array_equal(np.array([m.data[field] for m in msgs]), want), field
    tracks = Playback(tmp_path / "s").load()
    arm, hand = tracks["/arm/joint_states"], tracks["/hand/joint_states"]
    assert arm.labels == tuple(names) and arm.kind == "joint_state"
    assert np.array_equal(arm.values, pos) and np.array_equal(arm.velocity, vel) and np.array_equal(arm.effort, eff)
    assert np.array_equal(arm.ns, np.arange(20) * 10_000_000)  # k * 0.01 s in ns
    assert hand.velocity is None and hand.effort is None and np.allclose(hand.values[:, 0], np.arange(20) * 0.1)


def _encoded(frame: np.ndarray, fmt: str) -> bytes:
    """A frame encoded by OpenCV, as a camera process would (not by the recorder's own PIL path)."""
    import cv2

    ok, buf = cv2.imencode(f".{'jpg' if fmt == 'jpeg' else 'png'}", frame[:, :, ::-1])  # OpenCV is BGR
    assert ok
    return buf.tobytes()


@pytest.mark.parametrize("writer", ["inline", "thread", "process"])
def test_pre_encoded_frames_are_recorded_byte_for_byte(tmp_path, writer):
    import cv2
    from rosbags.highlevel import AnyReader

    frames = [np.random.default_rng(k).integers(0, 255, (48, 64, 3), dtype=np.uint8) for k in range(4)]
    encoded = [_encoded(f, "png" if k % 2 else "jpeg") for k, f in enumerate(frames)]
    with Recorder(tmp_path / "s", writer=writer) as rec:
        rec.add_stream("/camera", "compressed_image")
        rec.add_stream("/camera/jpeg", "image", compression="jpeg")  # raw frames and encoded ones, one topic
        for k, data in enumerate(encoded):
            rec.compressed_image("/camera", k * 0.033, data, "png" if k % 2 else "jpeg")
            rec.compressed_image("/camera/jpeg", k * 0.033, encoded[0], "jpeg")
        rec.image("/camera/jpeg", 0.2, frames[1])
    pb = Playback(tmp_path / "s")
    with AnyReader(pb.paths) as r:  # as a ROS 2 tool sees them: the bytes handed over, the format given
        got = [r.deserialize(raw, c.msgtype) for c, _, raw in r.messages() if c.topic == "/camera"]
        assert {c.msgtype for c in r.connections} == {"sensor_msgs/msg/CompressedImage"}
    assert [m.data.tobytes() for m in got] == encoded and [m.format for m in got] == ["jpeg", "png"] * 2
    decoded = [m.data for m in pb if m.topic == "/camera"]  # playback decodes them to RGB
    for k, d in enumerate(decoded):
        assert np.array_equal(d, cv2.imdecode(np.frombuffer(encoded[k], np.uint8), cv2.IMREAD_COLOR)[:, :, ::-1])
    assert np.array_equal(decoded[1], frames[1])  # PNG: lossless
    track = pb.load(["/camera", "/camera/jpeg"])
    assert list(track["/camera"].values) == encoded and track["/camera"].formats == ("jpeg", "png") * 2
    assert track["/camera/jpeg"].formats == ("jpeg",) * 5 and track["/camera/jpeg"].frame(3).shape == (48, 64, 3)


def test_load_gives_tracks_for_sample_and_hold(tmp_path):
    streams = {"/emg": {"units": ["mV", "mV"]}}
    with Recorder(tmp_path / "s", metadata={"streams": streams}, segment_seconds=0.1, writer="inline") as rec:
        rec.add_stream("/emg", "array", labels=["flexor", "extensor"])
        rec.add_stream("/cues", "event")
        for k in range(50):  # 200 Hz from t = 10 s
            rec.array("/emg", 10.0 + k * 0.005, [k, -2 * k])
        for t, text in ((10.0, "rest"), (10.1, "flex"), (10.2, "extend")):
            rec.event("/cues", t, text)
    tracks = Playback(tmp_path / "s").load()
    emg, cues = tracks["/emg"], tracks["/cues"]
    assert emg.values.shape == (50, 2) and emg.labels == ("flexor", "extensor") and emg.units == ("mV", "mV")
    assert np.array_equal(emg.values, np.stack([np.arange(50), -2 * np.arange(50)], axis=1))
    assert emg.ns.dtype == np.int64 and list(emg.ns[:3]) == [10_000_000_000, 10_005_000_000, 10_010_000_000]
    assert emg.at(10_000_000_000 - 1) is None  # before the first sample
    assert list(emg.at(10_012_000_000)) == [2, -4]  # held from 10.010 s until 10.015 s
    assert list(emg.at(10_015_000_000)) == [3, -6]  # a sample counts from its own stamp
    assert list(emg.at(99 * 10**9)) == [49, -98]  # held after the last
    assert cues.events() == [(10_000_000_000, "rest"), (10_100_000_000, "flex"), (10_200_000_000, "extend")]
    assert list(cues.values[cues.between(10_000_000_000, 10_150_000_000)]) == ["flex"]  # (after, upto]
    assert cues.at(10_150_000_000) == "flex" and emg.span_ns == 245_000_000
    assert set(Playback(tmp_path / "s", topics=["/cues"]).load()) == {"/cues"}


# ---------------------------------------------------------------------------- damaged recordings
def _session(folder: Path, segments: int = 4) -> Path:
    with Recorder(folder, segment_seconds=1.25, writer="inline") as rec:  # ten messages a segment, times exact
        rec.add_stream("/v", "array")
        for k in range(segments * 10):
            rec.array("/v", k * 0.125, [k])
    return folder


def _flip(f: Path) -> None:  # one byte in the middle: a message's data, MCAP's structure stays valid
    b = bytearray(f.read_bytes())
    b[len(b) // 2] ^= 0x55
    f.write_bytes(bytes(b))


_DAMAGE = {
    "truncate": lambda f: os.truncate(f, f.stat().st_size // 2),
    "flip": _flip,
    "garble": lambda f: f.write_text("rosbag2_bagfile_information: [version: 9\n  : :\n"),
}


@pytest.mark.parametrize(
    "damage, file, checksums, problem",
    [
        ("truncate", "segment_00002.mcap", True, "truncated or overwritten"),
        ("flip", "segment_00002.mcap", True, "damaged: CRC-32"),  # MCAP's structure intact: only the CRC sees it
        ("garble", "metadata.yaml", True, "does not parse"),
        ("truncate", "segment_00002.mcap", False, "cannot be read"),  # a session recorded without checksums
        ("garble", "metadata.yaml", False, "Could not load YAML"),
    ],
)
def test_a_damaged_segment_is_named_or_skipped_and_counted(tmp_path, damage, file, checksums, problem):
    s = _session(tmp_path / "s")
    for f in [] if checksums else s.glob("segment_*/myolearn.crc32"):
        f.unlink()
    damaged = s / "segment_00002" / file
    _DAMAGE[damage](damaged)
    with pytest.raises(PlaybackError, match=problem) as e:
        Playback(s).load()
    assert e.value.path == damaged and str(damaged) in str(e.value)
    with pytest.raises(PlaybackError, match=problem):
        list(Playback(s))
    pb = Playback(s, skip_corrupt=True)
    ks = [int(v) for v in pb.load()["/v"].values[:, 0]]
    assert ks == [k for k in range(40) if not 20 <= k < 30]  # that segment whole, nothing else
    assert [e.path for e in pb.corrupt] == [damaged] and not pb.skipped
    assert [int(m.data[0]) for m in Playback(s, skip_corrupt=True)] == ks


def test_what_is_not_a_recording_is_named(tmp_path):
    s = _session(tmp_path / "s", segments=1)
    (s / "session.json").write_text("{not json")
    with pytest.raises(PlaybackError, match="session.json: does not parse"):
        Playback(s)
    (tmp_path / "notes.txt").write_text("hello")
    (tmp_path / "old.bag").write_bytes(b"#ROSBAG V1.2\nnot this")
    (tmp_path / "empty").mkdir()
    for path, problem in (("notes.txt", "not a recording"), ("empty", "not a recording"), ("old.bag", "not a ROS 1")):
        with pytest.raises(PlaybackError, match=problem) as e:
            Playback(tmp_path / path)
        assert e.value.path == tmp_path / path
    with pytest.raises(FileNotFoundError):
        Playback(tmp_path / "missing")


def test_paced_playback_keeps_the_recorded_time_divided_by_speed(tmp_path):
    with Recorder(tmp_path / "p", segment_seconds=1.0, writer="inline") as rec:
        rec.add_stream("/x", "array")
        for k in range(17):  # 1.6 s recorded, in two segments
            rec.array("/x", 10.0 + 0.1 * k, [k])
    t0 = time.monotonic()
    assert len(list(Playback(tmp_path / "p").messages())) == 17
    fast = time.monotonic() - t0  # this host's time to read it unpaced
    for speed in (2.0, 4.0):
        t0 = time.monotonic()
        arrived = [(m.ns, time.monotonic() - t0) for m in Playback(tmp_path / "p").messages(paced=True, speed=speed)]
        for ns, wall in arrived:  # never early
            assert wall >= (ns - arrived[0][0]) / 1e9 / speed
        assert arrived[-1][1] <= 1.6 / speed + 0.4 + 3 * fast  # not late either: at speed, not at 1
    with pytest.raises(ValueError, match="speed"):
        next(Playback(tmp_path / "p").messages(paced=True, speed=0))


# ---------------------------------------------------------------------------- a full disk
_FILL = textwrap.dedent("""
    import json, resource, sys
    import numpy as np
    from myolearn.io.rosbag import Recorder, RecorderError
    folder, writer, limit = sys.argv[1], sys.argv[2], int(sys.argv[3])
    if limit:  # before the recorder starts: its writer process inherits the limit
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))
    rec = Recorder(folder, segment_seconds=1.25, writer=writer, buffer_bytes=2**20)
    rec.add_stream("/v", "array")
    rec.add_stream("/cam", "image")
    err = None
    try:
        for k in range(200):  # ten messages a segment: three small ones, then 2.3 MB ones
            rec.array("/v", k * 0.125, [k])
            if k >= 30:
                rec.image("/cam", k * 0.125, np.full((240, 320, 3), k % 251, np.uint8))
        rec.flush()
    except RecorderError as e:
        err = e
    again = []
    for call in (lambda: rec.array("/v", 99.0, [0]), rec.flush, rec.close):
        try:
            again.append(call())
        except RecorderError as e:
            again.append(e is err)
    print(json.dumps({"error": str(err), "path": str(err.path) if err else None, "again": again}))
""")


def _check_filled(session: Path, out: dict, problem: str) -> None:
    """The error names segment 3's file and the problem; every call after raises it; segments 0-2 read whole."""
    failed = session / "segment_00003"
    assert out["path"] == str(failed / "segment_00003.mcap") and problem in out["error"], out
    assert out["again"] == [True, True, True]  # the next call, flush and close all raise the same error
    pb = Playback(session)
    tracks = pb.load()  # checked against their checksums: intact
    assert pb.skipped == [failed] and not pb.corrupt and len(pb.paths) == 3
    assert list(tracks["/v"].values[:, 0]) == list(range(30)) and "/cam" not in tracks


@pytest.mark.skipif(sys.platform != "linux", reason="RLIMIT_FSIZE and EFBIG as on Linux")
@pytest.mark.parametrize("writer", ["inline", "thread", "process"])
def test_a_file_size_limit_is_a_clear_error_and_the_closed_segments_stay_whole(tmp_path, writer):
    """RLIMIT_FSIZE in a subprocess: the writer (a process of its own too) sees EFBIG, not SIGXFSZ's death."""
    session = tmp_path / "s"
    p = subprocess.run(
        [sys.executable, "-c", _FILL, str(session), writer, str(3 << 19)], capture_output=True, text=True, timeout=300
    )
    assert p.returncode == 0, p.stderr
    _check_filled(session, json.loads(p.stdout), "file size limit")


@pytest.mark.parametrize("writer", ["inline", "process"])
def test_a_full_disk_is_a_clear_error_and_the_closed_segments_stay_whole(tmp_path, writer, small_tmpfs):
    """A 2 MiB tmpfs, visible only inside the subprocess's namespace: the session is copied out after."""
    mnt, out = tmp_path / "mnt", tmp_path / "out"
    mnt.mkdir()
    out.mkdir()
    cmd = 'mount -t tmpfs -o size=2m tmpfs "$1" && "$2" -c "$3" "$1/s" "$4" 0 > "$5/result.json"; cp -a "$1/s" "$5"/'
    p = subprocess.run(
        [*small_tmpfs, cmd, "sh", str(mnt), sys.executable, _FILL, writer, str(out)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert p.returncode == 0, p.stderr
    result = json.loads((out / "result.json").read_text())
    assert result["path"].startswith(str(mnt / "s"))
    result["path"] = result["path"].replace(str(mnt / "s"), str(out / "s"))
    _check_filled(out / "s", result, "disk full")
