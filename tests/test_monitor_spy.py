"""`dany spy --once`: the statistics and the decoded messages of known traffic (a publisher
process at known rates on a private URL, tests/spy_publisher.py), the node table of the
heartbeats, an unknown type, and the acceptance run against the sim-over-LCM launch."""

from __future__ import annotations

import json
import math
import re
import subprocess
import sys
import time
from typing import Any

import pytest

from tests.conftest import ROOT
from tests.lcm_helpers import HostCpu, dany_process, private_url, realtime_checks
from tests.spy_publisher import SIM_LCM_RATES, TEST_RATES, UNKNOWN_FINGERPRINT, message

pytestmark = pytest.mark.usefixtures("lcm_multicast")  # LCM multicast loops back (conftest)

LISTEN = 3.0  # s


def spy(*args: str, timeout: float = 60.0, env: dict[str, str] | None = None) -> subprocess.CompletedProcess[str]:
    import os

    return subprocess.run([sys.executable, "-m", "orchestrator", "spy", *args], cwd=ROOT, capture_output=True,
                          text=True, timeout=timeout, env=dict(os.environ, **(env or {})))


def publisher(url: str, duration: float) -> subprocess.Popen[str]:
    return subprocess.Popen([sys.executable, "-m", "tests.spy_publisher", "--url", url, "--duration", str(duration)],
                            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def without_times(fields: dict[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in fields.items() if k not in ("utime", "source_utime")}


@pytest.fixture(scope="module")
def report() -> dict[str, Any]:
    """One `spy --once --json --after 3` over the test publisher, started a second before."""
    url = private_url()
    pub = publisher(url, LISTEN + 4.0)
    try:
        time.sleep(1.0)
        proc = spy("--once", "--json", "--after", str(LISTEN), "--url", url)
    finally:
        pub.wait(timeout=30)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout)


def test_every_channel_at_its_rate(report: dict[str, Any]) -> None:
    assert report["schema"] == "dany.spy/1"
    assert report["duration"] == pytest.approx(LISTEN, abs=0.2)
    assert report["window"] == report["duration"]
    assert set(report["channels"]) == set(TEST_RATES)
    for name, (_, hz) in TEST_RATES.items():
        ch = report["channels"][name]
        assert ch["rate"] == pytest.approx(hz, rel=0.10), name
        assert ch["interval"]["mean"] == pytest.approx(1 / hz, rel=0.10), name
        assert ch["count"] >= ch["in_window"] >= 0.9 * hz * LISTEN, name
        assert ch["jitter"] is not None and 0 <= ch["jitter"] < 1 / hz, name
        assert ch["interval"]["p50"] <= ch["interval"]["p99"] <= ch["interval"]["max"], name
        assert 0 <= ch["age"] < 2 / hz + 0.1, name
    assert report["rate"] == pytest.approx(sum(c["rate"] for c in report["channels"].values()))


def test_bandwidth_is_rate_times_size(report: dict[str, Any]) -> None:
    for name, ch in report["channels"].items():
        assert ch["size"] == len(message(name, 0).encode()) if TEST_RATES[name][0] else ch["size"] == 32
        assert ch["bandwidth"] == pytest.approx(ch["rate"] * ch["size"], rel=1e-9), name


def test_decoded_values_are_what_was_published(report: dict[str, Any]) -> None:
    from orchestrator.lcm.types import message_type
    from orchestrator.monitor.messages import to_json

    for name, (type_name, _) in TEST_RATES.items():
        ch = report["channels"][name]
        if type_name is None:
            continue
        assert ch["type"] == type_name and ch["error"] is None, name
        assert ch["fingerprint"] == message_type(type_name).fingerprint.hex()
        got = ch["message"]
        expected = to_json(message_type(type_name), message(name, got["seq"]))
        assert without_times(got) == without_times(expected), name
        assert got["utime"] == got["source_utime"] > 1.6e15  # µs since the epoch
    zmp = report["channels"]["ZMP"]["message"]
    assert zmp["world_x"] == "nan"  # non-finite reals as strings
    assert report["channels"]["JOINT_STATE"]["message"]["velocity"] == ["nan"] * 10
    assert report["channels"]["JOINT_STATE"]["message"]["position"][2] == pytest.approx(-0.2)
    assert math.isclose(zmp["ctrl_y"], 0.05 * math.sin(2 * math.pi * zmp["seq"] / 50))


def test_unknown_type_with_its_fingerprint(report: dict[str, Any]) -> None:
    ch = report["channels"]["MYSTERY"]
    assert ch["type"] is None and ch["message"] is None
    assert ch["fingerprint"] == UNKNOWN_FINGERPRINT.hex()
    assert ch["error"] == "unknown type"
    assert ch["rate"] == pytest.approx(20.0, rel=0.10)


def test_heartbeats_in_the_node_table(report: dict[str, Any]) -> None:
    nodes = {n["node"]: n for n in report["nodes"]}
    assert set(nodes) == {"alpha", "beta"}
    alpha, beta = nodes["alpha"], nodes["beta"]
    assert alpha["channel"] == "HEARTBEAT_alpha" and alpha["state"] == "running"
    assert (alpha["deadline_misses"], alpha["decode_errors"], alpha["stale_inputs"]) == (2, 0, 0)
    assert alpha["last_error"] == ""
    assert alpha["steps"] == 100 * report["channels"]["HEARTBEAT_alpha"]["message"]["seq"]
    assert beta["state"] == "fault"
    assert (beta["deadline_misses"], beta["decode_errors"], beta["stale_inputs"]) == (5, 1, 3)
    assert beta["last_error"] == "input ZMP stale: 0.31 s old"
    assert 0 <= beta["age"] < 0.3


def test_channel_regex_subscribes_to_a_subset() -> None:
    url = private_url()
    pub = publisher(url, 4.0)
    try:
        time.sleep(0.5)
        proc = spy("--once", "--json", "--after", "1.5", "--url", url, "--channel", "HEARTBEAT_.*|ZMP")
        text = spy("--once", "--after", "1", "--url", url)
    finally:
        pub.wait(timeout=30)
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(proc.stdout)
    assert set(doc["channels"]) == {"HEARTBEAT_alpha", "HEARTBEAT_beta", "ZMP"}
    assert doc["subscription"] == "HEARTBEAT_.*|ZMP"
    # without --json: the same tables as text
    assert text.returncode == 0, text.stderr
    row = re.search(r"^GAIT_STATE\s+gait_state_t\s+(\d+)\s+(\d+\.\d)\s", text.stdout, re.M)
    window = re.search(r"^\d+ messages in ([\d.]+) s", text.stdout, re.M)
    assert row is not None and window is not None, text.stdout
    # the rate is the count over the window (what arrived: 200 Hz sent, less where the host stalls)
    assert float(row.group(2)) == pytest.approx(int(row.group(1)) / float(window.group(1)), rel=0.05, abs=0.1)
    assert int(row.group(1)) > 0
    assert re.search(rf"^MYSTERY\s+\? {UNKNOWN_FINGERPRINT.hex()}", text.stdout, re.M)
    assert re.search(r"^beta\s+fault\s+\d+\s+5\s+1\s+3\s+[\d.]+\s+input ZMP stale", text.stdout, re.M)


def test_no_traffic_is_an_empty_report() -> None:
    proc = spy("--once", "--json", "--after", "0.5", "--url", private_url())
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(proc.stdout)
    assert doc["channels"] == {} and doc["nodes"] == [] and doc["messages"] == 0


@pytest.mark.parametrize(("args", "message"), [
    (["--json"], "error: --json needs --once"),
    (["--once", "--after", "0"], "error: argument --after: expected a number greater than 0, got '0'"),
    (["--once", "--channel", "("], "error: --channel: not a regular expression"),
    (["--window=-1"], "error: argument --window: expected a number greater than 0, got '-1'"),
    (["--refresh", "60"], "error: argument --refresh: expected a number of at most 50, got '60'"),
    (["--java", "--once"], "error: --java starts lcm-spy: it takes no --once or --json"),
])
def test_usage_errors_are_one_line(args: list[str], message: str) -> None:
    proc = spy(*args)
    assert proc.returncode == 2
    assert proc.stderr.startswith(message), proc.stderr
    assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr


def test_a_bad_url_is_an_error() -> None:
    proc = spy("--once", "--url", "udpm://999.1.1.1:7667")
    assert proc.returncode == 2
    # (LCM's C library prints its own reason first)
    assert proc.stderr.splitlines()[-1] == ("error: cannot listen on LCM URL 'udpm://999.1.1.1:7667': "
                                            "Couldn't create LCM")


def test_acceptance_sim_lcm_every_channel_at_its_rate() -> None:
    """The sim-over-LCM launch (launch/sim_lcm.toml) watched by `dany spy --once --json --after 3`:
    every channel of the launch at the rate its map file gives, every node running. (The rates and
    the states only where the host gave the machine its CPUs meanwhile: tests/lcm_helpers.HostCpu.)"""
    url = private_url()
    launch = dany_process("launch", ROOT / "launch" / "sim_lcm.toml", "--duration", "8", "--url", url)
    try:
        started = time.time()
        assert launch.stdout is not None
        while time.time() - started < 90:  # the nodes start one after another
            line = launch.stdout.readline()
            if line.startswith("start gait ") or not line:
                break
        assert line.startswith("start gait "), "the launch did not start its gait"
        time.sleep(1.5)  # the walk runs
        with HostCpu() as host:
            proc = spy("--once", "--json", "--after", "3", "--url", url)
    finally:
        launch.communicate(timeout=60)
    assert launch.returncode == 0
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(proc.stdout)
    for name, (type_name, _) in SIM_LCM_RATES.items():
        ch = doc["channels"].get(name)
        assert ch is not None, f"{name} not reported: {sorted(doc['channels'])}"
        assert ch["type"] == type_name and ch["error"] is None, name
        assert ch["bandwidth"] == pytest.approx(ch["rate"] * ch["size"], rel=0.02), name
    assert doc["channels"]["ZMP"]["message"]["valid"] is True
    realtime_checks(host, "the rates and the node states")
    for name, (_, hz) in SIM_LCM_RATES.items():
        rate = doc["channels"][name]["rate"]
        assert rate == pytest.approx(hz, rel=0.10), f"{name}: {rate:.1f} Hz, expected {hz}"
    nodes = {n["node"]: n["state"] for n in doc["nodes"]}
    assert nodes == dict.fromkeys(("fuzzy", "gait", "kinematics", "pendulum", "robot", "servo"), "running")


# --- the pieces, without traffic -------------------------------------------------------------------


def test_index_constants_enum_names_and_units() -> None:
    from orchestrator.lcm.types import message_type
    from orchestrator.monitor.messages import enum_names, index_names, rows

    joint = message_type("joint_state_t")
    assert index_names(joint, "position")[2] == "LEFT_KNEE"
    assert index_names(message_type("gait_state_t"), "left_target") == ("X", "Y", "Z")
    assert index_names(message_type("foot_force_t"), "right") == ("FRONT_LEFT", "FRONT_RIGHT", "REAR_LEFT",
                                                                  "REAR_RIGHT")
    assert enum_names(message_type("heartbeat_t"), "state") == {0: "STARTING", 1: "RUNNING", 2: "FAULT",
                                                                3: "STOPPING"}
    assert enum_names(message_type("gait_state_t"), "support_leg") == {1: "LEG_LEFT", 2: "LEG_RIGHT"}
    assert enum_names(message_type("zmp_t"), "source")[3] == "SOURCE_FOOT_SENSORS"
    assert enum_names(message_type("gait_state_t"), "step_index") == {}
    by_path = {r.path: r for r in rows(joint, message("JOINT_STATE", 0))}
    assert len(by_path) == 3 + 10 + 10 + 1
    knee = by_path["position[2]"]
    assert (knee.label, knee.field.unit, knee.value) == ("LEFT_KNEE", "rad", pytest.approx(-0.2))


def test_decode_reports_what_is_wrong() -> None:
    from orchestrator.monitor.messages import decode, json_value

    data = message("ZMP", 1).encode()
    assert decode(data).message.seq == 1 and decode(data).error is None
    short = decode(data[:-3])
    assert short.type_name == "zmp_t" and short.message is None and "truncated" in short.error
    assert "trailing" in decode(data + b"\0").error
    unknown = decode(b"\1\2\3")
    assert (unknown.type, unknown.fingerprint, unknown.error) == (None, "010203", "unknown type")
    assert json_value([math.nan, math.inf, -math.inf, 1.5, True, 3]) == ["nan", "inf", "-inf", 1.5, True, 3]


def test_chart_draws_the_series_on_one_axis() -> None:
    from orchestrator.monitor.spy_chart import Series, render_chart

    a, b = Series("ZMP", "ctrl_y", "red"), Series("GAIT_STATE", "zmp_ref_y", "green")
    for i in range(200):
        a.points.append((i * 0.05, math.sin(i * 0.1)))
        b.points.append((i * 0.05, 0.5 if i != 100 else math.nan))
    lines = render_chart([a, b], now=10.0, span=10.0, width=80, height=12).plain.splitlines()
    assert len(lines) == 12 and all(len(line) <= 80 for line in lines)
    assert lines[0].startswith("● ZMP.ctrl_y ") and "● GAIT_STATE.zmp_ref_y 0.5" in lines[0]
    assert float(lines[1].split("┤")[0]) == pytest.approx(1.0, abs=0.15)  # the top of the axis
    assert sum(ch >= "\u2801" and ch <= "\u28ff" for line in lines for ch in line) > 100
    assert lines[-1].strip().startswith("└-10 s") and lines[-1].endswith("now")
    empty = render_chart([], now=0.0, span=10.0, width=80, height=12).plain
    assert "no fields plotted" in empty
