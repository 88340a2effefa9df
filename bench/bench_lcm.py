"""The balance loop over LCM at 500 Hz (issue 7), next to the floors of the same machine.

1. A 500 Hz variant of launch/sim_lcm.toml, generated at run time into a temp dir: every node
   period of 1 ms becomes 2 ms, every `every = N` is halved so that the channel rates in Hz stay
   the same (ZMP 50 Hz, FOOT_FORCE, SERVO_PULSE and ANKLE_TORQUE 100 Hz), the fuzzy node is
   unchanged (triggered by ZMP, 20 ms), the gait walks for the whole run (gait.steps). Six nodes:
   fuzzy, robot, kinematics, pendulum, servo, gait (the issue counts five; the pendulum needs the
   kinematics node for its input). It runs under `dany launch --duration S --stats DIR` while a
   recorder in this process records every channel. Per node, from its statistics file:
     - step time p50/p99 and CPU share;
     - wake-up jitter p99, target <= 0.5 ms: for the periodic gait the lateness of its wake-up
       behind its tick, for the triggered nodes the reaction time from a message's arrival;
     - deadline misses over the run, target 0.
   End-to-end ages, matched by source_utime (the first and last second of ZMP samples left out):
     - ZMP publication -> first JOINT_COMMAND carrying its sample: p50/p99, target p99 <= 4 ms
       (two periods);
     - ZMP publication -> the BALANCE_COMMAND computed from it: p50/p99, target p99 <= 1 ms;
     - the fraction of ZMP samples inside the support polygon (a sanity figure).
2. The floors, with the same real-time settings as the nodes (SCHED_FIFO and a zero
   /dev/cpu_dma_latency request where permitted, a 1 us timer slack), each in processes of its own:
     a. a bare LCM ping-pong between two Python processes on a private URL at 500 Hz: one-way
        latency (round trip / 2) p50/p99;
     b. a bare periodic Python loop at 500 Hz sleeping in select() until absolute deadlines, as the
        node does: wake-up lateness p50/p99/max and the wake-ups later than 1 ms (the node's late
        tolerance at 500 Hz, half a period): the platform's floor for deadline misses.
   The node figures are printed as ratios to these floors where they compare.

Timings are printed (`BENCH name=lcm_… key=value` lines for bench/run.py), never asserted."""

from __future__ import annotations

import argparse
import json
import math
import re
import select
import struct
import subprocess
import sys
import tempfile
import time
import tomllib
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from orchestrator.lcm.realtime import Realtime, precise_timers  # noqa: E402
from tests.lcm_helpers import HostCpu, Recorder, dany_process, private_url  # noqa: E402

LAUNCH = ROOT / "launch" / "sim_lcm.toml"
BASE_PERIOD = 0.001  # s: the loop's period in launch/nodes/
FACTOR = 2  # the variant's periods are this many times longer: 500 Hz
RATE = 1.0 / (BASE_PERIOD * FACTOR)  # Hz
NODES = ("fuzzy", "robot", "kinematics", "pendulum", "servo", "gait")
TARGET_JITTER = 0.5e-3  # s, p99
TARGET_MISSES = 0
TARGET_ZMP_TO_COMMAND = 4e-3  # s, p99: two periods
TARGET_ZMP_TO_BALANCE = 1e-3  # s, p99
MARGIN = 1.0  # s of ZMP samples left out of the ages at the start and at the end of the run
PING, PONG = "BENCH_PING", "BENCH_PONG"
ROLE_TIMEOUT = 120.0  # s a floor process may take


class BenchError(Exception):
    """An expected failure (a launch or a node that failed, no traffic): one line, exit 1."""


# --- the 500 Hz variant ---------------------------------------------------------------------------


def _toml_key(key: str) -> str:
    return key if re.fullmatch(r"[A-Za-z0-9_-]+", key) else json.dumps(key)


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int | float):
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value)  # a JSON string is a TOML basic string
    if isinstance(value, list):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{ " + ", ".join(f"{_toml_key(k)} = {_toml_value(v)}" for k, v in value.items()) + " }"
    raise BenchError(f"cannot write {value!r} as TOML")


def _is_tables(value: Any) -> bool:
    return isinstance(value, list) and bool(value) and all(isinstance(v, dict) for v in value)


def _toml_lines(data: dict[str, Any], prefix: str = "") -> list[str]:
    lines = [f"{_toml_key(k)} = {_toml_value(v)}" for k, v in data.items()
             if not isinstance(v, dict) and not _is_tables(v)]
    for key, value in data.items():
        name = prefix + _toml_key(key)
        if isinstance(value, dict):
            lines += ["", f"[{name}]", *_toml_lines(value, name + ".")]
        elif _is_tables(value):
            for item in value:
                lines += ["", f"[[{name}]]", *_toml_lines(item, name + ".")]
    return lines


def write_toml(path: Path, data: dict[str, Any]) -> None:
    """Write data as TOML, checked by reading it back."""
    text = "\n".join(_toml_lines(data)).lstrip("\n") + "\n"
    if tomllib.loads(text) != data:
        raise BenchError(f"{path.name}: the generated TOML does not read back as written")
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text, encoding="utf-8")


def variant_map(path: Path) -> dict[str, Any]:
    """A map file at 500 Hz: the 1 ms period doubled, every `every` halved, absolute paths."""
    data = tomllib.loads(path.read_text(encoding="utf-8"))
    node, fmu = data["node"], data["fmu"]
    if math.isclose(node["period"], BASE_PERIOD):
        node["period"] = BASE_PERIOD * FACTOR
    for key in ("path", "robot"):
        if key in fmu:
            fmu[key] = str((path.parent / fmu[key]).resolve())
    for pub in data.get("publish", []):
        if "every" in pub:
            if pub["every"] % FACTOR:
                raise BenchError(f"{path.name}: {pub['channel']}: every = {pub['every']} cannot be divided by {FACTOR}")
            pub["every"] //= FACTOR
    return data


def gait_steps(gait_map: dict[str, Any], duration: float) -> int:
    """Steps enough for the gait to walk the whole run."""
    step_period = float(gait_map["fmu"].get("parameters", {}).get("step_period", 2.0))
    return math.ceil(duration / step_period) + 1


def write_variant(folder: Path, duration: float) -> Path:
    """The 500 Hz launch file and its map files in folder; the launch file's path."""
    launch = tomllib.loads(LAUNCH.read_text(encoding="utf-8"))
    for node in launch["node"]:
        source = (LAUNCH.parent / node["map"]).resolve()
        data = variant_map(source)
        if node["name"] == "gait":
            node["set"] = [*node.get("set", []), f"gait.steps={gait_steps(data, duration)}"]
        target = folder / "nodes" / source.name
        write_toml(target, data)
        node["map"] = str(target)
    path = folder / "sim_lcm_500hz.toml"
    write_toml(path, launch)
    return path


# --- running it -----------------------------------------------------------------------------------


def _tail(text: str, lines: int = 5) -> str:
    errors = [line for line in text.splitlines() if line.startswith("error:")]
    return "; ".join(errors or text.strip().splitlines()[-lines:])


def run_launch(launch: Path, duration: float, stats: Path) -> tuple[Recorder, str, str]:
    """Launch the variant on a private URL with a recorder listening; (recorder, launcher stdout, stderr)."""
    url = private_url()
    recorder = Recorder(url)
    try:
        with HostCpu() as host:
            proc = dany_process("launch", launch, "--url", url, "--duration", f"{duration:g}", "--stats", stats)
            try:
                out, err = proc.communicate(timeout=duration + 120)
            except subprocess.TimeoutExpired:
                proc.terminate()  # the launcher stops its nodes in order
                out, err = proc.communicate(timeout=60)
                raise BenchError(f"dany launch did not end within {duration + 120:g} s: {_tail(err)}") from None
    finally:
        recorder.stop()
    # The figures below mean little where the hypervisor took the CPUs meanwhile (tests/lcm_helpers).
    print(f"  during the run {host}")
    print(f"BENCH name=lcm_host host_steal={host.steal:.4f} starved={int(host.starved)}")
    if proc.returncode != 0:
        raise BenchError(f"dany launch failed (exit code {proc.returncode}): {_tail(err)}")
    return recorder, out, err


def load_stats(folder: Path) -> dict[str, dict[str, Any]]:
    stats = {}
    for name in NODES:
        path = folder / f"{name}.json"
        if not path.is_file():
            raise BenchError(f"node {name} wrote no statistics ({path.name} missing)")
        stats[name] = json.loads(path.read_text(encoding="utf-8"))
    return stats


# --- figures --------------------------------------------------------------------------------------


def percentile(values: Iterable[float], q: float) -> float:
    a = np.asarray(list(values), dtype=np.float64)
    return float(np.percentile(a, q)) if a.size else math.nan


def ms(seconds: float) -> str:
    return f"{seconds * 1e3:.3f}"


def first_by_source(messages: list[Any]) -> dict[int, int]:
    """source_utime -> the utime of the first message carrying it."""
    first: dict[int, int] = {}
    for m in messages:
        if m.source_utime not in first or m.utime < first[m.source_utime]:
            first[m.source_utime] = m.utime
    return first


def ages(recorder: Recorder) -> dict[str, Any]:
    """End-to-end ages (s) from each ZMP publication, and the ZMP inside fraction."""
    zmp = recorder.decoded("ZMP")
    if len(zmp) < 10:
        raise BenchError(f"only {len(zmp)} ZMP messages recorded: the loop did not run")
    start, end = zmp[0].utime + MARGIN * 1e6, zmp[-1].utime - MARGIN * 1e6
    window = [m for m in zmp if start <= m.utime <= end]
    balance = first_by_source(recorder.decoded("BALANCE_COMMAND"))
    command = first_by_source(recorder.decoded("JOINT_COMMAND"))
    to_balance = [(balance[m.source_utime] - m.utime) * 1e-6 for m in window if m.source_utime in balance]
    to_command = [(command[m.source_utime] - m.utime) * 1e-6 for m in window if m.source_utime in command]
    return {"samples": len(window), "to_balance": to_balance, "to_command": to_command,
            "inside": sum(bool(m.inside) for m in zmp) / len(zmp), "zmp_messages": len(zmp)}


def report_node(name: str, s: dict[str, Any]) -> None:
    periodic = s["trigger"] is None
    kind = "periodic" if periodic else "triggered"
    jitter = "wake-up lateness" if periodic else f"reaction to {s['trigger']}"
    step, wake = s["step_time"], s["wake_jitter"]
    print(f"  {name:<10} {kind:<9} step p50 {ms(step['p50'])} / p99 {ms(step['p99'])} ms, {jitter} p99 "
          f"{ms(wake['p99'])} ms (target <= {ms(TARGET_JITTER)}), cpu {s['cpu_share']:.1%}, deadline misses "
          f"{s['deadline_misses']} in {s['steps']} steps (target {TARGET_MISSES})")
    print(f"BENCH name=lcm_node_{name} kind={kind} period_ms={ms(s['period'])} step_p50_ms={ms(step['p50'])} "
          f"step_p99_ms={ms(step['p99'])} jitter_p99_ms={ms(wake['p99'])} jitter_max_ms={ms(wake['max'])} "
          f"target_jitter_p99_ms={ms(TARGET_JITTER)} cpu_share={s['cpu_share']:.3f} misses={s['deadline_misses']} "
          f"steps={s['steps']} target_misses={TARGET_MISSES}")


def report_ages(a: dict[str, Any]) -> None:
    b50, b99 = percentile(a["to_balance"], 50), percentile(a["to_balance"], 99)
    c50, c99 = percentile(a["to_command"], 50), percentile(a["to_command"], 99)
    n = a["samples"]
    print(f"  end-to-end, {n} ZMP samples (the first and last {MARGIN:g} s left out):")
    print(f"    ZMP -> BALANCE_COMMAND: p50 {ms(b50)} / p99 {ms(b99)} ms (target p99 <= {ms(TARGET_ZMP_TO_BALANCE)}), "
          f"{len(a['to_balance'])}/{n} matched")
    print(f"    ZMP -> JOINT_COMMAND:   p50 {ms(c50)} / p99 {ms(c99)} ms (target p99 <= {ms(TARGET_ZMP_TO_COMMAND)}), "
          f"{len(a['to_command'])}/{n} matched")
    print(f"    ZMP inside the support polygon: {a['inside']:.1%} of {a['zmp_messages']} samples")
    print(f"BENCH name=lcm_e2e zmp_to_balance_p50_ms={ms(b50)} zmp_to_balance_p99_ms={ms(b99)} "
          f"target_balance_p99_ms={ms(TARGET_ZMP_TO_BALANCE)} zmp_to_command_p50_ms={ms(c50)} "
          f"zmp_to_command_p99_ms={ms(c99)} target_command_p99_ms={ms(TARGET_ZMP_TO_COMMAND)} samples={n} "
          f"matched_balance={len(a['to_balance'])} matched_command={len(a['to_command'])} "
          f"zmp_inside={a['inside']:.4f}")


# --- the floors (each role runs in a process of its own) ------------------------------------------


def enter_realtime() -> Realtime:
    """The nodes' settings: SCHED_FIFO, zero wake-up latency, 1 us timer slack (before LCM starts)."""
    realtime = Realtime()
    realtime.enter()
    precise_timers()
    return realtime


def sleep_until(due: float) -> None:
    """Sleep in select() until the perf_counter time due, as the node waits for its tick."""
    while (left := due - time.perf_counter()) > 0:
        select.select([], [], [], left)


def open_lcm(url: str) -> Any:
    import lcm

    try:
        return lcm.LCM(url)
    except Exception as e:
        raise BenchError(f"cannot open LCM at '{url}': {e}") from None


def role_pong(url: str) -> dict[str, Any]:
    """Answer every ping at once, until terminated."""
    lc = open_lcm(url)
    lc.subscribe(PING, lambda channel, data: lc.publish(PONG, data))
    fd = lc.fileno()
    while True:
        if select.select([fd], [], [], 1.0)[0]:
            lc.handle()


def role_ping(url: str, count: int, rate: float) -> dict[str, Any]:
    """Round trips (s) of `count` pings at `rate` Hz on absolute deadlines."""
    lc = open_lcm(url)
    replies: list[int] = []
    lc.subscribe(PONG, lambda channel, data: replies.append(struct.unpack("<q", data)[0]))
    fd = lc.fileno()

    def round_trip(seq: int, timeout: float) -> float | None:
        replies.clear()
        start = time.perf_counter()
        lc.publish(PING, struct.pack("<q", seq))
        while seq not in replies:
            left = start + timeout - time.perf_counter()
            if left <= 0:
                return None
            if select.select([fd], [], [], left)[0]:
                lc.handle()
        return time.perf_counter() - start

    listening = time.perf_counter() + 10.0
    while round_trip(-1, 0.05) is None:  # until the pong process answers
        if time.perf_counter() > listening:
            raise BenchError("the pong process did not answer within 10 s")
    rtts: list[float] = []
    lost = 0
    t0 = time.perf_counter()
    for k in range(count):
        sleep_until(t0 + (k + 1) / rate)
        rtt = round_trip(k, 0.1)
        if rtt is None:
            lost += 1
        else:
            rtts.append(rtt)
    return {"rtt": rtts, "lost": lost}


def role_loop(seconds: float, rate: float) -> dict[str, Any]:
    """Wake-up lateness (s) of a bare loop at `rate` Hz; like the node, ticks overrun are skipped."""
    period = 1.0 / rate
    ticks = round(seconds * rate)
    lateness: list[float] = []
    skipped = 0
    t0 = time.perf_counter()
    k = 1
    while k <= ticks:
        due = t0 + k * period
        sleep_until(due)
        late = time.perf_counter() - due
        lateness.append(late)
        behind = int(late // period) if late >= period else 0
        skipped += behind
        k += behind + 1
    return {"lateness": lateness, "skipped": skipped}


def run_role(*args: str) -> dict[str, Any]:
    """Run this file in another role and return its JSON result."""
    try:
        proc = subprocess.run([sys.executable, __file__, "--role", *args], capture_output=True, text=True,
                              cwd=ROOT, timeout=ROLE_TIMEOUT)
    except subprocess.TimeoutExpired:
        raise BenchError(f"floor '{args[0]}' did not end within {ROLE_TIMEOUT:g} s") from None
    if proc.returncode != 0:
        raise BenchError(f"floor '{args[0]}' failed (exit code {proc.returncode}): {_tail(proc.stderr)}")
    return json.loads(proc.stdout)


def ping_pong(count: int) -> dict[str, Any]:
    url = private_url()
    pong = subprocess.Popen([sys.executable, __file__, "--role", "pong", "--url", url], cwd=ROOT,
                            stdout=subprocess.DEVNULL)  # its errors go to our stderr
    try:
        return run_role("ping", "--url", url, "--count", str(count))
    finally:
        pong.terminate()
        pong.communicate(timeout=10)


def report_ping_pong(result: dict[str, Any]) -> dict[str, float]:
    one_way = [r / 2 for r in result["rtt"]]
    p50, p99, top = percentile(one_way, 50), percentile(one_way, 99), max(one_way, default=math.nan)
    print(f"  floor, bare LCM ping-pong at {RATE:g} Hz, {len(one_way)} round trips ({result['lost']} lost): "
          f"one-way p50 {ms(p50)} / p99 {ms(p99)} / max {ms(top)} ms")
    print(f"BENCH name=lcm_floor_pingpong one_way_p50_ms={ms(p50)} one_way_p99_ms={ms(p99)} one_way_max_ms={ms(top)} "
          f"round_trips={len(one_way)} lost={result['lost']}")
    return {"p50": p50, "p99": p99}


def report_loop(result: dict[str, Any], seconds: float) -> dict[str, float]:
    lateness, overrun = result["lateness"], result["skipped"]
    tolerance = 0.5 / RATE  # the node's late tolerance: half a period
    p50, p99, top = percentile(lateness, 50), percentile(lateness, 99), max(lateness, default=math.nan)
    late = sum(x > tolerance for x in lateness)
    ticks = len(lateness) + overrun
    print(f"  floor, bare periodic loop at {RATE:g} Hz for {seconds:g} s, {len(lateness)} wake-ups: lateness "
          f"p50 {ms(p50)} / p99 {ms(p99)} / max {ms(top)} ms, {late} later than {ms(tolerance)} ms and {overrun} "
          f"ticks overrun: {late + overrun} misses as a node counts them")
    print(f"BENCH name=lcm_floor_loop late_p50_ms={ms(p50)} late_p99_ms={ms(p99)} late_max_ms={ms(top)} "
          f"later_than_{tolerance * 1e3:g}ms={late} overrun={overrun} misses={late + overrun} ticks={ticks}")
    return {"p50": p50, "p99": p99, "miss_rate": (late + overrun) / ticks if ticks else math.nan}


def report_ratios(stats: dict[str, dict[str, Any]], a: dict[str, Any], pp: dict[str, float],
                  loop: dict[str, float]) -> None:
    def ratio(x: float, y: float) -> str:
        return f"{x / y:.1f}" if y > 0 and math.isfinite(x) and math.isfinite(y) else "nan"

    gait = stats["gait"]
    balance = ratio(percentile(a["to_balance"], 99), pp["p99"])
    command = ratio(percentile(a["to_command"], 99), pp["p99"])
    jitter = ratio(gait["wake_jitter"]["p99"], loop["p99"])
    miss_rate = gait["deadline_misses"] / gait["steps"] if gait["steps"] else math.nan
    print(f"  against the floors: ZMP -> BALANCE_COMMAND p99 = {balance}x and ZMP -> JOINT_COMMAND p99 = {command}x "
          f"the ping-pong one-way p99 (the command's age includes the wait for the gait's next tick);\n"
          f"    gait wake-up lateness p99 = {jitter}x the bare loop's; gait misses "
          f"{miss_rate:.3%} of its ticks, the bare loop {loop['miss_rate']:.3%}")
    print(f"BENCH name=lcm_vs_floor balance_p99_over_pingpong={balance} command_p99_over_pingpong={command} "
          f"gait_jitter_p99_over_loop={jitter} gait_miss_rate={miss_rate:.5f} "
          f"loop_miss_rate={loop['miss_rate']:.5f}")


def realtime_warnings(text: str) -> list[str]:
    """The real-time settings a node or a floor process could not have (its warning lines)."""
    return sorted({m.group(1).strip() for m in re.finditer(r"warning: (no [^(]*)", text)})


def report_realtime(launcher_stderr: str, floors: Iterable[dict[str, Any]]) -> None:
    nodes = realtime_warnings(launcher_stderr)
    floor = sorted({w.split("(")[0].strip() for f in floors for w in f["warnings"]})
    print(f"  real-time settings (SCHED_FIFO, cpu_dma_latency): nodes {'; '.join(nodes) or 'all granted'}, "
          f"floors {'; '.join(floor) or 'all granted'}")


# --- main -----------------------------------------------------------------------------------------


def bench(duration: float, loop_seconds: float, round_trips: int) -> None:
    print(f"LCM balance loop at {RATE:g} Hz (launch/sim_lcm.toml, periods x{FACTOR}), {duration:g} s:", flush=True)
    with tempfile.TemporaryDirectory(prefix="bench_lcm_") as tmp:
        launch = write_variant(Path(tmp), duration)
        recorder, out, err = run_launch(launch, duration, Path(tmp) / "stats")
        stats = load_stats(Path(tmp) / "stats")
    reason = re.search(r"^stop-all reason=(\S+)", out, re.M)
    print(f"  launch ended: reason={reason.group(1) if reason else '?'}")
    for name in NODES:
        report_node(name, stats[name])
    a = ages(recorder)
    report_ages(a)
    pong_result = ping_pong(round_trips)
    loop_result = run_role("loop", "--seconds", f"{loop_seconds:g}")
    pp = report_ping_pong(pong_result)
    loop = report_loop(loop_result, loop_seconds)
    report_ratios(stats, a, pp, loop)
    report_realtime(err, (pong_result, loop_result))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--duration", type=float, default=60.0, help="s of the 500 Hz loop (default 60)")
    parser.add_argument("--loop-seconds", type=float, default=20.0, help="s of the bare loop floor (default 20)")
    parser.add_argument("--round-trips", type=int, default=2000, help="ping-pong round trips (default 2000)")
    parser.add_argument("--role", choices=("ping", "pong", "loop"), help=argparse.SUPPRESS)
    parser.add_argument("--url", help=argparse.SUPPRESS)
    parser.add_argument("--count", type=int, default=2000, help=argparse.SUPPRESS)
    parser.add_argument("--seconds", type=float, default=20.0, help=argparse.SUPPRESS)
    args = parser.parse_args()
    try:
        if args.role is None:
            bench(args.duration, args.loop_seconds, args.round_trips)
            return 0
        realtime = enter_realtime()  # held (the latency request) until the process ends
        roles: dict[str, Callable[[], dict[str, Any]]] = {
            "pong": lambda: role_pong(args.url),
            "ping": lambda: role_ping(args.url, args.count, RATE),
            "loop": lambda: role_loop(args.seconds, RATE),
        }
        print(json.dumps({**roles[args.role](), "warnings": realtime.warnings}))
        return 0
    except BenchError as e:
        print(f"bench_lcm: error: {e}", file=sys.stderr, flush=True)
        return 1


if __name__ == "__main__":
    sys.exit(main())
