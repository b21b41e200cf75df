"""Recording to rosbag2/MCAP and playback: round trip, crash safety, other bag formats, reruns."""

from __future__ import annotations

import os
import platform
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from myolearn.io.bag import Playback, Recorder


@pytest.mark.parametrize("background", [False, "thread", "process"])
def test_round_trip(tmp_path, background):
    s = tmp_path / "session"
    frame = np.random.default_rng(0).integers(0, 255, (48, 64, 3), dtype=np.uint8)
    with Recorder(s, metadata={"seed": 3, "config": {"rate": 200}}, segment_seconds=0.05,
                  background=background) as rec:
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
    for t in ("sensor_msgs/msg/JointState", "std_msgs/msg/Float64MultiArray", "sensor_msgs/msg/Image",
              "std_msgs/msg/String", "mcap"):
        assert t in meta
    with pytest.raises(FileExistsError):
        Recorder(s)


@pytest.mark.parametrize("background", [False, "thread", "process"])
def test_the_callers_buffers_may_be_reused(tmp_path, background):
    """A message is the values at the call: refilling the caller's array afterwards changes nothing."""
    buf = np.zeros(3)
    frame = np.zeros((8, 8, 3), dtype=np.uint8)
    with Recorder(tmp_path / "s", background=background) as rec:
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
    with Recorder(tmp_path / "s", background="process", buffer_bytes=2**21) as rec:  # room for two frames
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
    rec = Recorder(tmp_path / "s", background="process", segment_seconds=0.1)
    rec.add_stream("/v", "array")
    for k in range(100):
        rec.array("/v", k * 0.01, [k])
    rec.flush()
    os.kill(rec.writer_pid, signal.SIGKILL)
    time.sleep(0.2)
    with pytest.raises(RuntimeError, match="writer process"):
        for k in range(100, 200):
            rec.array("/v", k * 0.01, [k])
            time.sleep(0.001)
    with pytest.raises(RuntimeError, match="writer process"):
        rec.close()
    ks = [int(m.data[0]) for m in Playback(tmp_path / "s")]
    assert ks == list(range(len(ks))) and len(ks) >= 80  # the closed segments: all but the open one


@pytest.mark.skipif(not hasattr(os, "sched_getaffinity"), reason="no CPU affinity on this platform")
def test_writer_process_runs_on_the_cpus_given_and_below_the_loop(tmp_path):
    cpu = min(os.sched_getaffinity(0))
    with Recorder(tmp_path / "s", background="process", writer_cpus=[cpu]) as rec:
        assert os.sched_getaffinity(rec.writer_pid) == {cpu}
        assert os.sched_getscheduler(rec.writer_pid) == os.SCHED_IDLE
    with pytest.raises(ValueError, match="writer_cpus"):
        Recorder(tmp_path / "s2", background="process", writer_cpus=[max(os.sched_getaffinity(0)) + 1000])
    with pytest.raises(ValueError, match="writer_priority"):
        Recorder(tmp_path / "s3", background="process", writer_priority="low")


def _writer_faults(folder, frames, monkeypatch, settings):
    import myolearn.io.bag as bag

    for k in bag.WRITER_MALLOC:
        monkeypatch.delenv(k, raising=False)
    monkeypatch.setattr(bag, "WRITER_MALLOC", settings)
    frame = np.random.default_rng(1).integers(0, 255, (480, 640, 3), dtype=np.uint8)
    with Recorder(folder, background="process") as rec:
        rec.add_stream("/camera", "image")
        for k in range(5):  # warm: the writer's imports, the first segment
            rec.image("/camera", k / 30, frame)
        rec.flush()
        pid = rec.writer_pid

        def minflt():
            return int(Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[7])

        before = minflt()
        for k in range(5, 5 + frames):
            rec.image("/camera", k / 30, frame)
        rec.flush()
        return minflt() - before


@pytest.mark.skipif(platform.libc_ver()[0] != "glibc" or not Path("/proc/self/stat").exists(),
                    reason="glibc's malloc settings and /proc fault counts")
def test_the_writer_reuses_its_frame_buffers_instead_of_faulting_in_new_pages(tmp_path, monkeypatch):
    """WRITER_MALLOC, measured: the writer's minor page faults per 640 x 480 frame (225 pages of 4 KiB)."""
    frames = 60
    from myolearn.io.bag import WRITER_MALLOC

    tuned = _writer_faults(tmp_path / "tuned", frames, monkeypatch, dict(WRITER_MALLOC))
    default = _writer_faults(tmp_path / "default", frames, monkeypatch, {})  # glibc's own settings
    assert default > 225 * frames  # each frame's buffers are new pages (about 2 frames' worth here)
    assert tuned < 20 * frames  # the same pages reused (about 8 faults a frame here)


@pytest.mark.parametrize("background", [False, "process"])
def test_compressed_image_streams(tmp_path, background):
    """JPEG and PNG frames as sensor_msgs/msg/CompressedImage: PNG exact, JPEG close, both far smaller."""
    yy, xx = np.mgrid[0:480, 0:640]
    frame = np.stack([xx * 255 // 639, yy * 255 // 479, (xx + yy) * 255 // 1118], axis=-1).astype(np.uint8)
    with Recorder(tmp_path / "s", background=background, durable=True) as rec:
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
    with pytest.raises(ValueError, match="compression"):
        Recorder(tmp_path / "s2").add_stream("/emg", "array", compression="jpeg")


def test_bad_input(tmp_path):
    rec = Recorder(tmp_path / "s")
    rec.add_stream("/emg", "array")
    with pytest.raises(KeyError, match="not declared"):
        rec.array("/nope", 0.0, [1.0])
    with pytest.raises(ValueError, match="declared as 'array'"):
        rec.event("/emg", 0.0, "x")
    with pytest.raises(ValueError, match="background"):
        Recorder(tmp_path / "s2", background="fork")
    with pytest.raises(ValueError, match="uint8"):
        rec.add_stream("/cam", "image")
        rec.image("/cam", 0.0, np.zeros((4, 4, 3)))
    with pytest.raises(ValueError, match="kind"):
        rec.add_stream("/x", "video")
    rec.close()


@pytest.mark.slow
@pytest.mark.parametrize("background", [False, "process"])
def test_kill_9_loses_at_most_the_last_second(tmp_path, background):
    """``kill -9`` of the recording process: the closed segments read back (at most the open second lost);
    with a writer process nothing handed over is lost at all, as the writer finalises on its own."""
    session = tmp_path / "crash"
    script = textwrap.dedent(f"""
        import time, sys
        from myolearn.io.bag import Recorder
        rec = Recorder({str(session)!r}, segment_seconds=1.0, background={background!r})
        rec.add_stream("/emg", "array", labels=["a", "b"])
        print("ready", flush=True)
        k = 0
        while True:
            rec.array("/emg", time.time(), [k, -k])
            k += 1
            time.sleep(0.005)
    """)
    p = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True)
    assert p.stdout.readline().strip() == "ready"
    time.sleep(3.3)
    t_kill = time.time()
    os.kill(p.pid, signal.SIGKILL)
    p.wait()
    deadline = time.monotonic() + 30  # the writer process (if any) finishes on its own
    while background and time.monotonic() < deadline and not all(
            (s / "metadata.yaml").exists() for s in session.glob("segment_*")):
        time.sleep(0.1)
    pb = Playback(session)
    msgs = list(pb)
    if background:
        assert not pb.skipped and t_kill - msgs[-1].t <= 0.1  # all handed over, the open segment finalised
    else:
        assert len(pb.skipped) <= 1  # only the segment open at the kill is lost
        assert t_kill - msgs[-1].t <= 1.2  # at most the last second (plus a write's latency)
    ks = [int(m.data[0]) for m in msgs]
    assert ks == list(range(len(ks)))  # nothing before it is missing or out of order


def test_ctrl_c_to_the_process_group_closes_the_recording_whole(tmp_path):
    """Ctrl-C reaches the terminal's whole process group; the writer process is outside it and finishes."""
    session = tmp_path / "ctrl_c"
    script = textwrap.dedent(f"""
        import time
        from myolearn.io.bag import Recorder
        with Recorder({str(session)!r}, segment_seconds=0.2, background="process") as rec:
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
    assert p.stdout.readline().strip() == "ready"
    time.sleep(1.0)
    os.killpg(p.pid, signal.SIGINT)
    n = int(p.stdout.readline())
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
        w.write(c, 7_000_000_000, ts1.serialize_ros1(
            F1(layout=L1(dim=[D1(label="x,y", size=2, stride=2)], data_offset=0), data=np.array([3.0, 4.0])),
            F1.__msgtype__))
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


def test_paced_playback_keeps_time(tmp_path):
    with Recorder(tmp_path / "p") as rec:
        rec.add_stream("/x", "array")
        for k in range(11):
            rec.array("/x", 10.0 + 0.02 * k, [k])
    t0 = time.monotonic()
    n = sum(1 for _ in Playback(tmp_path / "p").messages(paced=True))
    assert n == 11 and time.monotonic() - t0 >= 0.19
