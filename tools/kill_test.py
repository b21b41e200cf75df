"""Kill -9 the process driving an arm at random moments; measure how soon every joint stops.

    python tools/kill_test.py [--kills 20] [--profiles smart_arm bento bento_mx2] [--seed 0] [--no-supervisor]

Per kill: a virtual bus for the profile (its servos' stops at the full
range, so only the driver and its safety keep the limits) logs every
servo's state each 5 ms of bus time and at every write; a driver process
(``drive``, below: a :class:`~myolearn.runtime.live.arms.DynamixelArm` with
its supervisor, commanding random velocities at 50 Hz, many towards a
limit) runs; after a random number of its commands it is killed with
SIGKILL. A joint's stop time is the bus time from the kill until it stops
moving for good (to the log's 5 ms, moving: torque on and, Protocol 1.0,
present position != goal position, Protocol 2.0, present velocity != 0). Prints per profile the
median and largest stop time (ms) and whether any joint passed a limit, as JSON. ``--no-supervisor``: no
supervisor (Protocol 2.0: the Bus Watchdog alone).

The functions are used by tests/test_arm_safety.py.
"""

from __future__ import annotations

import argparse
import json
import os
import random
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

WINDOW_S = 0.5  # s of bus time after the kill that must be logged before judging
RT_SERVOS = 70  # the virtual servos' SCHED_FIFO priority where permitted: hardware answers whatever the host does


class DriverEnded(RuntimeError):
    """The driver stopped on its own before the kill (on a loaded host: the Bus Watchdog stopped a late loop)."""


def model_of(profile) -> str:
    return "x" if profile.protocol == 2.0 else ("ax12" if profile.full_range == 1023 else "mx")


def moving(rec: dict) -> bool:
    """Whether a logged servo state is moving (torque on, and not at its goal / at zero velocity)."""
    if not rec["torque"]:
        return False
    if rec["watchdog"] is None:  # Protocol 1.0
        return rec["position"] != rec["goal_position"]
    return rec["watchdog"] != -1 and rec["velocity"] != 0


def read_log(path: Path) -> list[dict]:
    """The complete lines of a virtual bus's log (a line being appended as it is read is left for later)."""
    out = []
    if not path.exists():
        return out
    with open(path) as f:
        for line in f:
            try:
                out.append(json.loads(line))
            except json.JSONDecodeError:
                if not line.endswith("\n"):  # being appended as it is read: it and the rest are left for later
                    break  # (iterating on would read the rest of this line as a line of its own)
                if f.read(1):
                    raise
    return out


def wait_logged(path: Path, until: float, deadline_s: float = 30.0) -> list[dict]:
    """The log once it holds a state at bus time >= ``until`` (s); polls with a bounded deadline."""
    end = time.monotonic() + deadline_s
    while True:
        recs = read_log(path) if path.exists() else []
        if recs and recs[-1]["t"] >= until:
            return recs
        if time.monotonic() > end:
            raise TimeoutError(f"the virtual bus's log {path} did not reach t = {until:.3f} s")
        time.sleep(0.005)


def stop_times(recs: list[dict], t_kill: float, ids) -> dict[int, float]:
    """Per servo: s of bus time from ``t_kill`` until it stopped moving for good (0 if it was not moving)."""
    out = {}
    for sid in ids:
        mine = [r for r in recs if r["id"] == sid and r["t"] >= t_kill]
        last_moving = max((r["t"] for r in mine if moving(r)), default=None)
        if last_moving is None:
            out[sid] = 0.0
        else:  # stopped by the next state logged after its last moving one
            after = [r["t"] for r in mine if r["t"] > last_moving]
            out[sid] = (after[0] if after else float("inf")) - t_kill
    return out


def passed_limits(recs: list[dict], profile) -> list[dict]:
    """Logged states outside the profile's limits."""
    lim = dict(zip(profile.ids, profile.count_limits, strict=True))
    return [r for r in recs if not lim[r["id"]][0] <= r["position"] <= lim[r["id"]][1]]


def _read_for(stream, seconds: float) -> str:
    """What ``stream`` gives until its end or ``seconds`` s."""
    import select

    out, end, fd = b"", time.monotonic() + seconds, stream.fileno()
    while (left := end - time.monotonic()) > 0:
        if not select.select([fd], [], [], left)[0]:
            break
        chunk = os.read(fd, 65536)
        if not chunk:
            break
        out += chunk
    return out.decode(errors="replace")


def start_driver(profile_name: str, port: str, *, supervise: bool = True, seed: int = 0) -> subprocess.Popen:
    """The driver process; it prints one line per command."""
    cmd = [sys.executable, os.path.abspath(__file__), "drive", profile_name, port, str(seed)]
    if not supervise:
        cmd.append("--no-supervisor")
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, bufsize=1)


def one_kill(profile_name: str, rng: random.Random, *, supervise: bool = True, tmp: Path | None = None) -> dict:
    """Drive, kill at a random command, measure: {"stop_ms": {id: ms}, "passed": [...], "commands": n}."""
    from myolearn.arms.profiles import get_profile
    from myolearn.arms.virtual_dynamixel import VirtualDynamixelBus

    p = get_profile(profile_name)
    full = [(0, p.full_range)] * len(p.ids)
    mid = [(lo + hi) // 2 for lo, hi in p.count_limits]
    tmp = Path(tempfile.mkdtemp()) if tmp is None else tmp
    log = tmp / f"bus-{profile_name}-{rng.randrange(1 << 30)}.jsonl"
    with VirtualDynamixelBus(
        int(p.protocol), p.ids, mid, full, model=model_of(p), log=str(log), rt_priority=RT_SERVOS
    ) as vb:
        drv = start_driver(profile_name, vb.port, supervise=supervise, seed=rng.randrange(1 << 30))
        try:
            at = rng.randint(5, 100)  # commands (50 Hz: 0.1-2 s of driving)
            for k in range(at):
                line = drv.stdout.readline()
                if not line:
                    raise DriverEnded(f"the driver ended after {k} commands: {_read_for(drv.stderr, 5.0)}")
            t_kill = time.monotonic()
            os.kill(drv.pid, signal.SIGKILL)
        finally:
            drv.kill()
            drv.wait()
        recs = wait_logged(log, t_kill + WINDOW_S)
        err = _read_for(drv.stderr, 5.0)  # (the supervisor, orphaned, holds it: bounded)
    stops = stop_times(recs, t_kill, p.ids)
    return {"stop_ms": {i: 1e3 * s for i, s in stops.items()}, "passed": passed_limits(recs, p), "commands": at,
            "supervisor": err.strip().splitlines()[-1:] if err else []}  # fmt: skip


def drive(profile_name: str, port: str, seed: int, supervise: bool) -> int:
    """Random velocities at 50 Hz, each held 0.1-0.5 s, most towards a limit at full speed; forever."""
    import numpy as np

    from myolearn.runtime.live.arms import DynamixelArm

    rng = np.random.default_rng(seed)
    # (the ordinary policy, as the tests' live sessions on a virtual bus run: a SCHED_FIFO loop busy-polling the
    # SDK and the real-time servo process exhaust the kernel's real-time budget on a loaded 2-core host)
    arm = DynamixelArm(profile_name, port, timeout_ms=20.0, supervise=supervise)
    m = arm.bus.max_speed
    with arm:
        k, v = 0, np.zeros(len(arm.joints))
        t = time.monotonic()
        while True:
            if k % rng.integers(5, 26) == 0:
                v = rng.choice([-m, -m // 2, 0, m // 2, m], size=len(arm.joints)).astype(float)
            arm.read()
            arm.command(v, arm.native_unit)
            print(k, flush=True)
            k += 1
            t += 0.02
            time.sleep(max(t - time.monotonic(), 0.0))


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv and argv[0] == "drive":
        return drive(argv[1], argv[2], int(argv[3]), "--no-supervisor" not in argv)
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--kills", type=int, default=20)
    ap.add_argument("--profiles", nargs="+", default=["smart_arm", "bento", "bento_mx2"])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--no-supervisor", action="store_true")
    args = ap.parse_args(argv)
    rng, out = random.Random(args.seed), {}
    with tempfile.TemporaryDirectory() as d:
        for name in args.profiles:
            worst, per_kill, passed, example, ended = [], [], 0, None, 0
            while len(worst) < args.kills:
                try:
                    r = one_kill(name, rng, supervise=not args.no_supervisor, tmp=Path(d))
                except DriverEnded as e:  # not a kill: counted, and another one run
                    ended += 1
                    print((str(e).strip().splitlines() or ["the driver ended"])[-1], file=sys.stderr)
                    continue
                worst.append(max(r["stop_ms"].values()))
                per_kill.extend(r["stop_ms"].values())
                passed += len(r["passed"])
                example = example or (r["passed"][0] if r["passed"] else None)
            worst.sort()
            out[name] = {
                "kills": args.kills,
                "supervisor": not args.no_supervisor,
                "stop_ms_median": round(sorted(per_kill)[len(per_kill) // 2], 1),
                "stop_ms_max": round(worst[-1], 1),
                "slowest_joint_ms_median": round(worst[len(worst) // 2], 1),
                "states_past_a_limit": passed,
                "drivers_ended_before_the_kill": ended,
            }
            if example is not None:
                out[name]["first_state_past_a_limit"] = example
            print(json.dumps({name: out[name]}), file=sys.stderr, flush=True)
    print(json.dumps(out, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
