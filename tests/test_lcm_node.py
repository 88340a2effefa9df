"""`dany node`: map-file errors (one line naming file and key, exit 2), and real node processes
on real LCM traffic (loopback multicast, a UDP port per test): inputs and outputs, source_utime
passing, decode errors, stale inputs, deadline accounting, FMU errors, clean shutdown."""

from __future__ import annotations

import json
import math
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np
import pytest

from tests.conftest import FMU_DIR, ROOT, TEST_FMU_DIR
from tests.cosim_helpers import dany, one_error_line, write_file
from tests.lcm_helpers import HostCpu, Recorder, dany_process, private_url

pytestmark = pytest.mark.usefixtures("lcm_multicast")  # LCM multicast loops back (conftest)

SAMPLER = (TEST_FMU_DIR / "sampler.fmu").as_posix()

# The sampler test FMU reports the size and start of each step it is given and the input it saw.
SAMPLER_MAP = f"""
[node]
name = "sampler"
period = 0.01
trigger = "IN"

[fmu]
path = "{SAMPLER}"

[[subscribe]]
channel = "IN"
type = "zmp_t"
inputs = {{ u = "ctrl_y" }}

[[publish]]
channel = "OUT_TIME"
type = "heartbeat_t"
fields = {{ fmu_time = "time", step_time_max = "h", steps = "steps" }}

[[publish]]
channel = "OUT_U"
type = "zmp_t"
fields = {{ ctrl_y = "u_seen" }}
set = {{ valid = true, source = "SOURCE_NN_PLANT" }}
"""


def write(folder: Path, body: str, name: str = "node.toml") -> Path:
    return write_file(folder, body, name)


# --- map-file errors: one per class -----------------------------------------------------------

GAIT = f"""
[node]
period = 0.001
[fmu]
path = "{(FMU_DIR / 'gait.fmu').as_posix()}"
"""
PUBLISH_M = '[[publish]]\nchannel = "B"\ntype = "balance_command_t"\nfields = { M = "balance.M" }\n'
SUB = '[[subscribe]]\nchannel = "B"\ntype = "balance_command_t"\n'
PUB = '[[publish]]\nchannel = "J"\ntype = "joint_command_t"\n'

MAP_ERRORS = {
    "invalid TOML": ("[node\n", "invalid TOML"),
    "unknown key": (GAIT.replace("period", "perod") + PUB + 'fields = { "position[*]" = "cmd.*" }\n',
                    "node.perod: unknown key (did you mean 'period'?)"),
    "unknown table": (GAIT + "[subscribes]\n", "subscribes: unknown key (did you mean 'subscribe'?)"),
    "missing period": (GAIT.replace("period = 0.001", "") + PUB + 'fields = { "position[*]" = "cmd.*" }\n',
                       "node.period: required key is missing"),
    "bad period": (GAIT.replace("0.001", "-1.0") + PUB + 'fields = { "position[*]" = "cmd.*" }\n',
                   "node.period: must be a positive number of seconds, got -1"),
    "wrong type": (GAIT.replace("0.001", "'fast'"), "node.period: expected a number, got the string 'fast'"),
    "missing FMU file": (GAIT.replace("gait.fmu", "none.fmu") + PUB, "fmu.path: FMU file not found"),
    "unknown parameter": (GAIT + "parameters = { step_perod = 1.0 }\n" + PUB,
                          "fmu.parameters.step_perod: unknown variable 'node.step_perod' "
                          "(did you mean 'node.step_period'?)"),
    "no publication": (GAIT, "publish: the node publishes nothing: add a [[publish]] table"),
    "unknown type": (GAIT + SUB.replace("balance_command_t", "balance_t") + 'inputs = { "balance.M" = "M" }\n',
                     "subscribe[0].type: unknown message type 'balance_t' (did you mean 'balance_command_t'?)"),
    "unknown variable": (GAIT + SUB + 'inputs = { "balance.N" = "M" }\n',
                         "subscribe[0].inputs.\"balance.N\": unknown variable 'node.balance.N' "
                         "(did you mean 'node.balance.M'?)"),
    "unknown field": (GAIT + SUB + 'inputs = { "balance.M" = "MM" }\n',
                      "subscribe[0].inputs.\"balance.M\": balance_command_t has no field 'MM' (did you mean 'M'?)"),
    "unit mismatch": (GAIT + SUB + 'inputs = { "balance.M" = "e" }\n',
                      "subscribe[0].inputs.\"balance.M\": unit mismatch: 'node.balance.M' is in [rad], "
                      "field 'e' in [m]"),
    "type mismatch": (GAIT + PUB.replace("joint_command_t", "gait_state_t").replace('"J"', '"G"')
                      + 'fields = { zmp_ref_x = "phase" }\n',
                      "publish[0].fields.zmp_ref_x: type mismatch: 'node.phase' is Integer, field 'zmp_ref_x' is "
                      "double (no implicit conversion)"),
    "not an input": (GAIT + SUB + 'inputs = { "cmd.left.knee" = "M" }\n',
                     "subscribe[0].inputs.\"cmd.left.knee\": 'node.cmd.left.knee' is an output, not an input"),
    "not an output": (GAIT + PUB + 'fields = { "position[0]" = "step_period" }\n',
                      "publish[0].fields.\"position[0]\": 'node.step_period' is a parameter, not an output"),
    "array without index": (GAIT + PUB + 'fields = { position = "cmd.left.knee" }\n',
                            "publish[0].fields.position: field 'position' is an array of 10: give an index"),
    "unknown index constant": (GAIT + PUB + 'fields = { "position[LEFT_KNE]" = "cmd.left.knee" }\n',
                               "joint_command_t has no index constant 'LEFT_KNE' (did you mean 'LEFT_KNEE'?)"),
    "index out of range": (GAIT + PUB + 'fields = { "position[10]" = "cmd.left.knee" }\n',
                           "index 10 is outside 'position' (length 10)"),
    "pattern with one star": (GAIT + PUB + 'fields = { "position[LEFT_KNEE]" = "cmd.*" }\n',
                              "a pattern needs exactly one '*' on each side"),
    "pattern matching nothing": (GAIT + PUB + 'fields = { "position[*]" = "command.*" }\n',
                                 "the pattern 'command.*' matches no output of FMU 'node'"),
    "pattern without constant": (GAIT + PUB.replace("joint_command_t", "gait_state_t")
                                 + 'fields = { "left_target[*]" = "cmd.left.*" }\n',
                                 "'cmd.left.hip_roll' matches, but gait_state_t has no index constant 'HIP_ROLL'"),
    "reserved field": (GAIT + PUB + 'fields = { utime = "step_index" }\n', "field 'utime' is filled by the node"),
    "field filled twice": (GAIT + PUB + 'fields = { "position[*]" = "cmd.*", "position[0]" = "cmd.left.knee" }\n',
                           "field 'position[0]' is already filled by"),
    "input driven twice": (GAIT + SUB + 'inputs = { "balance.M" = "M" }\n'
                           + SUB.replace('"B"', '"C"') + 'inputs = { "balance.M" = "M" }\n' + PUBLISH_M,
                           "subscribe[1].inputs.\"balance.M\": 'node.balance.M' is already driven by "
                           "subscribe[0].inputs"),
    "trigger not subscribed": (GAIT.replace("period = 0.001", "period = 0.001\ntrigger = \"ZMP\"") + PUBLISH_M,
                               "node.trigger: 'ZMP' is not a subscribed channel"),
    "source not subscribed": (GAIT + PUBLISH_M + 'source = "ZMP"\n', "publish[0].source: 'ZMP' is not a subscribed"),
    "unknown constant": (GAIT + PUB.replace("joint_command_t", "zmp_t") + 'fields = { ctrl_y = "zmp_ref.y" }\n'
                         + 'set = { source = "SOURCE_NN" }\n',
                         "publish[0].set.source: zmp_t has no constant 'SOURCE_NN' (did you mean 'SOURCE_NN_PLANT'?)"),
    "bad max_age": (GAIT + SUB + 'inputs = { "balance.M" = "M" }\nmax_age = 0\n' + PUBLISH_M,
                    "subscribe[0].max_age: must be a positive number of seconds, got 0"),
    "bad on_stale": (GAIT + SUB + 'inputs = { "balance.M" = "M" }\non_stale = "panic"\n' + PUBLISH_M,
                     "subscribe[0].on_stale: expected one of: hold, stop; got 'panic'"),
    "valid not a boolean": (GAIT + SUB + 'inputs = { "balance.M" = "M" }\nvalid = "M"\n' + PUBLISH_M,
                            "subscribe[0].valid: expected a boolean field of balance_command_t"),
    "negated non-Boolean": (GAIT + PUB.replace("joint_command_t", "zmp_t") + 'fields = { inside = "!phase" }\n',
                            "'!' negates a Boolean, but 'node.phase' is Integer"),
    "bad channel": (GAIT + PUBLISH_M.replace('"B"', '"a b"'), "publish[0].channel: a channel name is letters"),
}


@pytest.mark.parametrize("case", list(MAP_ERRORS))
def test_map_file_error_is_one_line(tmp_path: Path, case: str) -> None:
    body, expected = MAP_ERRORS[case]
    path = write(tmp_path, body)
    proc = dany("node", path)
    assert proc.returncode == 2, proc.stderr
    line = one_error_line(proc)
    assert line.startswith(f"error: {path}: "), line
    assert expected in line, line


def test_missing_map_file(tmp_path: Path) -> None:
    proc = dany("node", tmp_path / "none.toml")
    assert proc.returncode == 2
    assert one_error_line(proc) == f"error: map file not found: {tmp_path / 'none.toml'}"


def test_bad_set_names_the_option(tmp_path: Path) -> None:
    proc = dany("node", write(tmp_path, GAIT + PUBLISH_M), "--set", "node.step_period=fast")
    assert proc.returncode == 2
    assert one_error_line(proc) == ("error: --set node.step_period=fast: expected a Real value for 'step_period', "
                                    "got 'fast'")


def test_shipped_maps_load(tmp_path: Path) -> None:
    """Every map file of launch/nodes/ is valid against the built FMUs and types."""
    from orchestrator.lcm.map_file import load_map

    maps = sorted((ROOT / "launch" / "nodes").glob("*.toml"))
    assert len(maps) >= 7
    for path in maps:
        node = load_map(path)
        assert node.name == path.stem.removesuffix("_commanded")  # kinematics_commanded: the robot's kinematics
        assert node.publications


def test_dany_run_does_not_import_lcm(tmp_path: Path) -> None:
    scenario = write(tmp_path, f"""
    [simulation]
    stop = 0.5
    step = 0.1
    [fmus.count]
    path = "{(TEST_FMU_DIR / 'counter.fmu').as_posix()}"
    """, "count.toml")
    code = ("import sys; from orchestrator.cli import main; rc = main(['run', sys.argv[1], '-o', sys.argv[2]]); "
            "assert not {'lcm', 'orchestrator.lcm.node', 'orchestrator.lcm.types'} & set(sys.modules), 'lcm imported'; "
            "sys.exit(rc)")
    proc = subprocess.run([sys.executable, "-c", code, str(scenario), str(tmp_path)], capture_output=True, text=True,
                          cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "count.csv").is_file()


# --- running nodes ----------------------------------------------------------------------------

class NodeProcess:
    def __init__(self, proc: subprocess.Popen[str], name: str) -> None:
        self.proc, self.name = proc, name

    def stop(self, sig: int = signal.SIGTERM) -> tuple[int, str]:
        if self.proc.poll() is None:
            self.proc.send_signal(sig)
        try:
            _, err = self.proc.communicate(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            _, err = self.proc.communicate()
        return self.proc.returncode, err


@pytest.fixture
def url() -> str:
    return private_url()


@pytest.fixture
def recorder(url: str) -> Iterator[Recorder]:
    rec = Recorder(url)
    yield rec
    rec.stop()


@pytest.fixture
def start_node(tmp_path: Path, url: str, recorder: Recorder) -> Iterator[Callable[..., NodeProcess]]:
    nodes: list[NodeProcess] = []

    def start(body: str, *args: str, name: str = "sampler", wait: bool = True) -> NodeProcess:
        path = write(tmp_path, body, f"{name}.toml")
        node = NodeProcess(dany_process("node", path, "--url", url, *args), name)
        nodes.append(node)
        if wait:
            recorder.wait_for(f"HEARTBEAT_{name}", lambda m: m.state == 1, timeout=20)
        return node

    yield start
    for node in nodes:
        node.stop(signal.SIGKILL)


def zmp(ctrl_y: float, utime: int, source_utime: int | None = None) -> bytes:
    from orchestrator.lcm.types import package

    msg = package().zmp_t()
    msg.ctrl_y, msg.utime, msg.source_utime, msg.valid = ctrl_y, utime, source_utime or utime, True
    return msg.encode()


def last_heartbeat(recorder: Recorder, name: str) -> object:
    return recorder.decoded(f"HEARTBEAT_{name}")[-1]


def settle(recorder: Recorder, channel: str, count: int, timeout: float = 5.0) -> list[object]:
    deadline = time.time() + timeout
    while time.time() < deadline:
        msgs = recorder.decoded(channel)
        if len(msgs) >= count:
            return msgs
        time.sleep(0.02)
    raise AssertionError(f"{channel}: {len(recorder.decoded(channel))} messages, expected {count}")


def test_triggered_node_steps_once_per_message_and_passes_source_utime(
        start_node: Callable[..., NodeProcess], recorder: Recorder) -> None:
    start_node(SAMPLER_MAP)
    base = time.time_ns() // 1000
    # one period per message, whatever their timing (a late publisher catches up in a burst)
    offsets = [0, 10_000, 20_000, 50_000, 50_100]
    for i, off in enumerate(offsets):
        recorder.publish("IN", zmp(0.01 * (i + 1), base + off, source_utime=1000 + i))
        time.sleep(0.02)
    out = settle(recorder, "OUT_TIME", 1 + len(offsets))  # the initial outputs, then one per message
    steps = out[1:]
    assert [m.steps for m in steps] == [1, 2, 3, 4, 5]
    assert [m.step_time_max for m in steps] == pytest.approx([0.01] * 5)  # the sampler's h
    assert steps[-1].fmu_time == pytest.approx(0.05)
    seen = settle(recorder, "OUT_U", 6)[1:]
    assert [m.ctrl_y for m in seen] == pytest.approx([0.01, 0.02, 0.03, 0.04, 0.05])
    assert [m.source_utime for m in seen] == [1000, 1001, 1002, 1003, 1004]  # the trigger's, passed on
    assert all(m.source == 2 and m.valid for m in seen)  # the constants of the map
    assert all(math.isnan(m.world_x) for m in seen)  # unmapped reals are unknown: NaN
    assert [m.seq for m in seen] == [1, 2, 3, 4, 5]


def test_a_stalled_node_loses_none_of_900_messages(start_node: Callable[..., NodeProcess],
                                                   recorder: Recorder) -> None:
    """Stopped (SIGSTOP: as a host that takes the CPU away) while 900 messages arrive on its trigger
    within 0.2 s: the socket keeps them (the node asks for net.core.rmem_max; the kernel's default
    208 KiB holds about 200 such datagrams) and the node steps once for each, in order."""
    node = start_node(SAMPLER_MAP)
    settle(recorder, "OUT_U", 1)
    node.proc.send_signal(signal.SIGSTOP)
    try:
        base = time.time_ns() // 1000
        for i in range(900):
            recorder.publish("IN", zmp(1e-3 * (i + 1), base + i, source_utime=5000 + i))
            if i % 100 == 99:
                time.sleep(0.02)
    finally:
        node.proc.send_signal(signal.SIGCONT)
    seen = settle(recorder, "OUT_U", 901, timeout=20)[1:]
    assert [m.source_utime for m in seen] == list(range(5000, 5900))
    assert [m.ctrl_y for m in seen] == pytest.approx([1e-3 * (i + 1) for i in range(900)])


def test_undecodable_messages_are_counted_and_dropped(start_node: Callable[..., NodeProcess],
                                                      recorder: Recorder) -> None:
    from orchestrator.lcm.types import package

    start_node(SAMPLER_MAP)
    good = zmp(0.02, time.time_ns() // 1000)
    foreign = package().estop_t()
    foreign.reason = "not a zmp_t"
    wrong_fingerprint = bytes([good[0] ^ 0xFF]) + good[1:]
    bad = [foreign.encode(), wrong_fingerprint, good[:-7], good + b"\0", zmp(math.nan, 1)]
    for data in bad:
        recorder.publish("IN", data)
    time.sleep(0.3)
    recorder.publish("IN", good)
    out = settle(recorder, "OUT_U", 2)
    time.sleep(0.25)
    hb = last_heartbeat(recorder, "sampler")
    assert hb.decode_errors == len(bad)  # foreign, fingerprint, truncated, trailing byte, NaN
    assert hb.state == 1 and hb.steps == 1  # still running; only the good message stepped
    assert len(recorder.decoded("OUT_U")) == 2 and out[1].ctrl_y == 0.02


STALE_MAP = SAMPLER_MAP.replace('[[publish]]', '''[[subscribe]]
channel = "FRESH"
type = "zmp_t"
inputs = {}
max_age = 0.2
on_stale = "@ON_STALE@"

[[publish]]''', 1).replace('trigger = "IN"\n', "")


@pytest.mark.parametrize("on_stale", ["hold", "stop"])
def test_stale_input_gives_fault_and_recovery(start_node: Callable[..., NodeProcess], recorder: Recorder,
                                              on_stale: str) -> None:
    start_node(STALE_MAP.replace("@ON_STALE@", on_stale), wait=False)

    def feed(seconds: float) -> None:
        end = time.time() + seconds
        while time.time() < end:
            recorder.publish("FRESH", zmp(0.0, time.time_ns() // 1000))
            time.sleep(0.02)

    recorder.wait_for("HEARTBEAT_sampler", timeout=20)
    feed(1.0)  # (the node may have said 'fault' before the first message)
    fresh = last_heartbeat(recorder, "sampler")
    assert fresh.state == 1 and fresh.last_error == ""
    time.sleep(0.6)  # nothing on FRESH for longer than max_age
    hb = recorder.wait_for("HEARTBEAT_sampler", lambda m: m.state == 2 and m.seq > fresh.seq, timeout=2)
    assert "input 'FRESH' is stale: no message for" in hb.last_error
    assert hb.stale_inputs == fresh.stale_inputs + 1
    steps_in_fault = [m.steps for m in recorder.decoded("OUT_TIME")[-5:]]
    feed(0.5)
    hb = recorder.wait_for("HEARTBEAT_sampler", lambda m: m.state == 1 and m.seq > hb.seq, timeout=2)
    assert hb.last_error == "" and hb.stale_inputs == fresh.stale_inputs + 1
    faulted = [m for m in recorder.decoded("HEARTBEAT_sampler") if m.state == 2 and m.seq > fresh.seq]
    if on_stale == "stop":  # no steps while an input is stale
        assert len({m.steps for m in faulted}) == 1
    else:  # steps on with the last value
        assert faulted[-1].steps > faulted[0].steps
    assert steps_in_fault


PERIODIC = SAMPLER_MAP.replace('trigger = "IN"\n', "")


def test_periodic_node_counts_misses_and_catches_up(start_node: Callable[..., NodeProcess],
                                                     recorder: Recorder, tmp_path: Path) -> None:
    """Stopped for 0.3 s at 100 Hz: the ~30 ticks missed meanwhile are counted; the node catches
    up with one step and one message per tick for the last 20 (MAX_CATCH_UP) and merges the
    older ones into one longer step (the FMU can take it), so its time stays on the wall clock.
    The stall is the gap in OUT_TIME's sample times; on a starved host (tests/lcm_helpers.HostCpu)
    the node misses further ticks of its own besides."""
    node = start_node(PERIODIC, "--stats", str(tmp_path / "stats.json"))
    time.sleep(0.5)
    with HostCpu() as host:
        before = last_heartbeat(recorder, "sampler")
        sent = len(recorder.decoded("OUT_TIME"))
        stopped = time.time()
        node.proc.send_signal(signal.SIGSTOP)
        time.sleep(0.3)
        node.proc.send_signal(signal.SIGCONT)
        time.sleep(0.5)
        after = last_heartbeat(recorder, "sampler")
    missed = after.deadline_misses - before.deadline_misses
    assert missed >= 29 and (host.starved or missed <= 40), f"{missed} ({host})"
    out = recorder.decoded("OUT_TIME")
    times = [m.utime * 1e-6 for m in out]
    merged = [i for i, m in enumerate(out) if m.step_time_max > 0.015 and i >= sent]
    assert len(merged) == 1, f"{[out[i].step_time_max for i in merged]} ({host})"
    # The merged step and the 20 after it span the stall: from the last tick sampled before the
    # SIGSTOP to the merged step's own, as far as the ticks go (a tick either way: the stop may
    # land between a tick's wake-up and its sample; and up to 5 ms of sampling jitter).
    i = merged[0]
    stall = times[i] - max(t for t in times[:i] if t < stopped)
    assert out[i].step_time_max + 0.01 * 20 == pytest.approx(stall, abs=0.0101 + 0.005), host
    burst = [b - a for a, b in zip(times[i:], times[i + 1:i + 21], strict=False)]
    assert sum(gap < 0.002 for gap in burst) >= (15 if host.starved else 19)  # caught up, each with its message
    elapsed = (after.utime - before.utime) * 1e-6
    assert after.fmu_time - before.fmu_time == pytest.approx(elapsed, abs=0.06 if host.starved else 0.03), host
    rc, err = node.stop()
    assert rc == 0, err
    stats = json.loads((tmp_path / "stats.json").read_text())
    assert stats["deadline_misses"] >= 29 and stats["steps"] > 80
    assert 0 <= stats["cpu_share"] < 1 and stats["step_time"]["p50"] > 0


def test_clean_shutdown_publishes_stopping(start_node: Callable[..., NodeProcess], recorder: Recorder) -> None:
    for sig in (signal.SIGTERM, signal.SIGINT):
        name = f"sampler_{sig.name}"
        node = start_node(PERIODIC, "--name", name, name=name)
        time.sleep(0.2)
        rc, err = node.stop(sig)
        assert rc == 0, err
        assert "Traceback" not in err
        time.sleep(0.1)
        assert last_heartbeat(recorder, name).state == 3  # stopping, the last word


def test_fmu_error_reports_fault_and_exits_3(start_node: Callable[..., NodeProcess], recorder: Recorder) -> None:
    body = f"""
    [node]
    name = "failer"
    period = 0.01
    [fmu]
    path = "{(TEST_FMU_DIR / 'failer.fmu').as_posix()}"
    parameters = {{ t_fail = 0.3 }}
    [[publish]]
    channel = "OUT"
    type = "estop_t"
    fields = {{}}
    set = {{ reason = "a message of constants only" }}
    """
    node = start_node(body, name="failer", wait=False)
    rc = node.proc.wait(timeout=10)
    _, err = node.proc.communicate()
    assert rc == 3
    assert "error: node failer: FMU 'failer' returned fmi2Error from fmi2DoStep at t=0.3 s: " \
           "solver diverged (t_fail=0.3 reached)" in err
    assert "Traceback" not in err
    time.sleep(0.1)
    hb = last_heartbeat(recorder, "failer")
    assert hb.state == 2 and "solver diverged" in hb.last_error


def test_fmu_error_at_start_exits_3(start_node: Callable[..., NodeProcess], recorder: Recorder,
                                    tmp_path: Path) -> None:
    fcl = tmp_path / "broken.fcl"
    fcl.write_text("FUNCTION_BLOCK x\nVAR_INPUT e : REAL\n", encoding="utf-8")
    body = (ROOT / "launch" / "nodes" / "fuzzy.toml").read_text().replace(
        '"../../build/fmus/fuzzy.fmu"', f'"{(FMU_DIR / "fuzzy.fmu").as_posix()}"').replace("init = true", "")
    node = start_node(body, "--set", f"fuzzy.fcl_file={fcl.as_posix()}", name="fuzzy", wait=False)
    rc = node.proc.wait(timeout=20)
    _, err = node.proc.communicate()
    assert rc == 3, err
    assert "broken.fcl" in err and "Traceback" not in err
    assert last_heartbeat(recorder, "fuzzy").state == 2


def test_init_input_never_arriving_is_an_error(start_node: Callable[..., NodeProcess]) -> None:
    body = SAMPLER_MAP.replace('inputs = { u = "ctrl_y" }', 'inputs = { u = "ctrl_y" }\ninit = true') \
        .replace("period = 0.01", "period = 0.01\nstartup_timeout = 0.5")
    node = start_node(body, wait=False)
    rc = node.proc.wait(timeout=20)
    _, err = node.proc.communicate()
    assert rc == 3
    assert err.strip().splitlines()[-1] == ("error: node sampler: no message on 'IN' (subscribe[0].init) within "
                                            "the startup timeout of 0.5 s")


def test_url_from_environment(tmp_path: Path, url: str, recorder: Recorder) -> None:
    path = write(tmp_path, PERIODIC)
    proc = dany_process("node", path, env={"LCM_DEFAULT_URL": url})
    try:
        recorder.wait_for("HEARTBEAT_sampler", lambda m: m.state == 1, timeout=20)
    finally:
        proc.send_signal(signal.SIGTERM)
        proc.communicate(timeout=10)
    assert proc.returncode == 0


COUNTER_MAP = f"""
[node]
name = "counter"
period = 0.01
[fmu]
path = "{(TEST_FMU_DIR / 'counter.fmu').as_posix()}"
[[subscribe]]
channel = "INCREMENT"
type = "heartbeat_t"
inputs = {{ increment = "deadline_misses" }}
[[publish]]
channel = "COUNT"
type = "heartbeat_t"
fields = {{ steps = "count", stale_inputs = "increment" }}   # an output, and an input echoed
[[publish]]
channel = "EVEN"
type = "estop_t"
fields = {{ engaged = "!odd" }}
set = {{ reason = "even" }}
"""


def test_negated_boolean_and_echoed_input(start_node: Callable[..., NodeProcess], recorder: Recorder) -> None:
    from orchestrator.lcm.types import package

    start_node(COUNTER_MAP, name="counter")
    time.sleep(0.2)
    msg = package().heartbeat_t()
    msg.deadline_misses = 3  # the counter now counts in threes
    recorder.publish("INCREMENT", msg.encode())
    time.sleep(0.3)
    counts = recorder.decoded("COUNT")
    evens = recorder.decoded("EVEN")
    n = min(len(counts), len(evens))
    assert n > 30
    for c, e in zip(counts[:n], evens[:n], strict=True):
        assert e.engaged == (c.steps % 2 == 0) and e.reason == "even"  # engaged = not odd
    echoed = [c.stale_inputs for c in counts]
    assert echoed[0] == 1 and echoed[-1] == 3  # the increment as set for each step
    later = [c for c in counts if c.stale_inputs == 3]
    assert [b.steps - a.steps for a, b in zip(later, later[1:], strict=False)] == [3] * (len(later) - 1)


def test_phase_places_the_ticks_in_the_period(start_node: Callable[..., NodeProcess], recorder: Recorder) -> None:
    """Two periodic nodes at 100 Hz on the shared grid, phase 0 and 0.5: their ticks stay half a
    period apart (CLOCK_MONOTONIC, the clock of time.perf_counter on Linux)."""
    start_node(PERIODIC.replace('name = "sampler"', 'name = "a"'), name="a")
    start_node(PERIODIC.replace('name = "sampler"', 'name = "b"').replace("period = 0.01", "period = 0.01\nphase = 0.5")
               .replace('"OUT_TIME"', '"OUT_B"').replace('"OUT_U"', '"OUT_BU"'), name="b")
    time.sleep(1.0)
    period = 0.01
    # publication times on the wall clock: their offset within the period, as a fraction
    a = np.array([m.utime for m in recorder.decoded("OUT_TIME")[-50:]]) * 1e-6
    b = np.array([m.utime for m in recorder.decoded("OUT_B")[-50:]]) * 1e-6
    shift = ((np.median(b % period) - np.median(a % period)) / period) % 1.0
    assert shift == pytest.approx(0.5, abs=0.1)


def test_realtime_settings_and_their_fallback(monkeypatch: pytest.MonkeyPatch) -> None:
    import os

    from orchestrator.lcm.realtime import TRIGGERED_PRIORITY, Realtime

    def refuse(*_: object) -> None:
        raise PermissionError(1, "Operation not permitted")

    monkeypatch.setattr(os, "sched_setscheduler", refuse)
    real_open = os.open

    def open_(path: str, *args: int) -> int:
        return refuse() if path == "/dev/cpu_dma_latency" else real_open(path, *args)  # type: ignore[func-returns-value]

    monkeypatch.setattr(os, "open", open_)
    rt = Realtime()
    rt.enter()
    assert rt.warnings == ["no SCHED_FIFO (Operation not permitted): normal scheduling",
                           "no /dev/cpu_dma_latency (Operation not permitted): CPUs may idle deeply"]
    rt.leave()
    monkeypatch.undo()
    if os.geteuid() != 0:
        pytest.skip("SCHED_FIFO needs root or CAP_SYS_NICE")
    before = os.sched_getscheduler(0), os.sched_getparam(0)
    rt = Realtime()
    try:
        rt.enter(TRIGGERED_PRIORITY)
        assert rt.warnings == []
        assert os.sched_getscheduler(0) == os.SCHED_FIFO and os.sched_getparam(0).sched_priority == TRIGGERED_PRIORITY
    finally:
        rt.leave()
        os.sched_setscheduler(0, before[0], before[1])
