"""dany log and dany replay on real LCM traffic (loopback multicast, a UDP port of their own): a log
round trip read back by lcm.EventLog (the wheel's reader, an independent implementation) and by
ours, a replay recorded again (the same messages in order, the same spacing), the replay options,
split/rotate/increment, and our writer's files played by lcm-logplayer."""

from __future__ import annotations

import signal
import statistics
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from orchestrator.monitor.eventlog import Event, EventLogReader
from tests.cosim_helpers import dany
from tests.lcm_helpers import Recorder, private_url
from tests.log_helpers import UNKNOWN, Logger, Sample, decoded, known_messages, publish, same, write_log

pytestmark = pytest.mark.usefixtures("lcm_multicast")  # LCM multicast loops back (conftest)

SAMPLES = known_messages()  # 300 messages in about 1.2 s
SELF_TEST = "LCM_SELF_TEST"


@pytest.fixture(autouse=True)
def _no_logger_left() -> Iterator[None]:
    yield
    Logger.kill_all()  # the dany log processes a failed test left running


def lcm_events(path: Path) -> list[tuple[int, int, str, bytes]]:
    import lcm

    log = lcm.EventLog(str(path), "r")
    try:
        return [(e.eventnum, e.timestamp, e.channel, bytes(e.data)) for e in log]
    finally:
        log.close()


def our_events(path: Path) -> list[Event]:
    """The events of a log but LCM's own: every LCM instance that starts on the URL publishes an
    LCM_SELF_TEST message, recorded as any other (lcm-logger records them too)."""
    return [e for e in EventLogReader(path) if e.channel != SELF_TEST]


def pairs(events: list[Event]) -> list[tuple[str, bytes]]:
    return [(e.channel, e.data) for e in events]


SENT: list[float] = []  # when `recorded` handed each sample to LCM [s]


@pytest.fixture(scope="module")
def recorded(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """SAMPLES published once, logged by three `dany log` at once: everything (stopped by SIGINT),
    only ZMP|FOOT_FORCE (SIGTERM), and all but HEARTBEAT_.*|UNKNOWN_TYPE (--invert)."""
    tmp = tmp_path_factory.mktemp("log")
    url = private_url()
    loggers = {"all": Logger(tmp / "run.lcmlog", url),
               "some": Logger(tmp / "some.lcmlog", url, "--channel", "ZMP|FOOT_FORCE"),
               "invert": Logger(tmp / "invert.lcmlog", url, "-c", f"HEARTBEAT_.*|{UNKNOWN}", "--invert")}
    try:
        SENT[:] = publish(url, SAMPLES)
        time.sleep(0.3)
        stopped = {name: logger.stop(signal.SIGTERM if name == "some" else signal.SIGINT)
                   for name, logger in loggers.items()}
    finally:
        Logger.kill_all()
    for name, proc in stopped.items():
        assert proc.returncode == 0, proc.stderr
        assert "Traceback" not in proc.stderr
        assert f"logged {sum(1 for _ in EventLogReader(loggers[name].path))} events" in proc.stdout
    return {name: logger.path for name, logger in loggers.items()}


def test_log_round_trip_read_by_lcm_and_by_ours(recorded: dict[str, Path]) -> None:
    theirs = lcm_events(recorded["all"])
    everything = list(EventLogReader(recorded["all"]))
    assert [(e.number, e.timestamp, e.channel, e.data) for e in everything] == theirs
    assert [e.number for e in everything] == list(range(len(everything)))
    ours = our_events(recorded["all"])
    assert pairs(ours) == [(s.channel, s.data) for s in SAMPLES]  # every message, in order, the unknown one too
    stamps = [e.timestamp for e in ours]
    assert stamps == sorted(stamps)
    assert abs(stamps[0] / 1e6 - time.time()) < 120  # wall-clock microseconds
    # the logger's timestamps follow the publisher's spacing (nominally 2 ms, 6 ms, ...; compared
    # with the spacing it actually sent, so that the publisher's own sleep jitter does not count)
    gaps = [(b - a) / 1e6 for a, b in zip(stamps, stamps[1:], strict=False)]
    sent = [b - a for a, b in zip(SENT, SENT[1:], strict=False)]
    # Within half the 4 ms between the two gaps: the stamps are the receive times, whatever the
    # load on a shared machine adds (typically 0.1-0.5 ms; no timing target here, bench_log has it).
    errors = sorted(abs(g - s) for g, s in zip(gaps, sent, strict=True))
    assert errors[len(errors) // 2] < 2e-3, errors[-10:]


def test_channel_regex_and_invert(recorded: dict[str, Path]) -> None:
    some = pairs(our_events(recorded["some"]))
    assert some == [(s.channel, s.data) for s in SAMPLES if s.channel in ("ZMP", "FOOT_FORCE")]
    invert = pairs(our_events(recorded["invert"]))
    assert invert == [(s.channel, s.data) for s in SAMPLES if not s.channel.startswith("HEARTBEAT_")
                      and s.channel != UNKNOWN]


def test_replay_recorded_again_equal_and_paced(recorded: dict[str, Path], tmp_path: Path) -> None:
    url = private_url()
    again = Logger(tmp_path / "again.lcmlog", url)
    replay = dany("replay", recorded["all"], "--url", url)
    time.sleep(0.3)
    proc = again.stop()
    assert replay.returncode == 0, replay.stderr
    assert f"published {len(list(EventLogReader(recorded['all'])))} events" in replay.stdout
    assert proc.returncode == 0, proc.stderr
    original, replayed = our_events(recorded["all"]), our_events(again.path)
    assert pairs(replayed) == pairs(original)
    for a, b in zip(original, replayed, strict=True):
        message = decoded(a.data)
        assert message is None or same(vars_of(message), vars_of(decoded(b.data)))
    span = (original[-1].timestamp - original[0].timestamp) / 1e6
    replay_span = (replayed[-1].timestamp - replayed[0].timestamp) / 1e6
    assert replay_span == pytest.approx(span, rel=0.03, abs=0.01)
    gaps = [(b.timestamp - a.timestamp) / 1e6 for a, b in zip(original, original[1:], strict=False)]
    replay_gaps = [(b.timestamp - a.timestamp) / 1e6 for a, b in zip(replayed, replayed[1:], strict=False)]
    errors = sorted(abs(a - b) for a, b in zip(gaps, replay_gaps, strict=True))
    # the 2 ms / 6 ms pattern kept (within half their difference; no timing target here)
    assert statistics.median(errors) < 2e-3, errors[-10:]


def vars_of(message: object) -> list[object]:
    return [getattr(message, name) for name in message.__slots__]


def replay_into_recorder(log: Path, *args: str) -> tuple[subprocess.CompletedProcess[str], Recorder, float]:
    """Replay the log with options into a recorder; also the replay's wall time."""
    url = private_url()
    rec = Recorder(url)
    try:
        start = time.monotonic()
        proc = dany("replay", log, "--url", url, *args)
        wall = time.monotonic() - start
        time.sleep(0.3)
    finally:
        rec.stop()
    return proc, rec, wall


def received(rec: Recorder) -> list[tuple[float, str, bytes]]:
    """Every message of the recorder, in order of arrival."""
    return sorted(((t, channel, data) for channel, items in rec.messages.items() if channel != SELF_TEST
                   for t, data in items), key=lambda item: item[0])


def test_replay_window_remap_suppress(recorded: dict[str, Path]) -> None:
    events = our_events(recorded["all"])
    t0 = next(iter(EventLogReader(recorded["all"]))).timestamp  # --from/--to count from the log's first event
    start = (events[0].timestamp - t0) / 1e6 + 0.3  # (an LCM_SELF_TEST may come well before the samples)
    proc, rec, _ = replay_into_recorder(recorded["all"], "--from", f"{start:.6f}", "--to", f"{start + 0.4:.6f}",
                                        "--remap", "ZMP=ZMP_REPLAY", "--remap", "ESTOP=ESTOP_2",
                                        "--suppress", "HEARTBEAT_.*", "--suppress", "FOOT_.*")
    assert proc.returncode == 0, proc.stderr
    remap = {"ZMP": "ZMP_REPLAY", "ESTOP": "ESTOP_2"}
    window = (round(start * 1e6), round((start + 0.4) * 1e6))
    expected = [(remap.get(e.channel, e.channel), e.data) for e in events
                if window[0] <= e.timestamp - t0 <= window[1] and not e.channel.startswith(("HEARTBEAT_", "FOOT_"))]
    assert len(expected) > 50
    assert [(c, d) for _, c, d in received(rec)] == expected
    assert "ZMP" not in rec.messages


def test_replay_speed(recorded: dict[str, Path]) -> None:
    events = our_events(recorded["all"])
    span = (events[-1].timestamp - events[0].timestamp) / 1e6
    proc, rec, _ = replay_into_recorder(recorded["all"], "--speed", "2", "--channel", "JOINT_COMMAND|ZMP")
    assert proc.returncode == 0, proc.stderr
    got = received(rec)
    assert [(c, d) for _, c, d in got] == [(e.channel, e.data) for e in events if e.channel in ("JOINT_COMMAND", "ZMP")]
    joint = [e for e in events if e.channel in ("JOINT_COMMAND", "ZMP")]
    expected = (joint[-1].timestamp - joint[0].timestamp) / 1e6 / 2
    assert got[-1][0] - got[0][0] == pytest.approx(expected, rel=0.05, abs=0.02)
    assert expected > 0.4 * span
    fast, rec, wall = replay_into_recorder(recorded["all"], "--speed", "0", "--channel", "ZMP")
    assert fast.returncode == 0, fast.stderr
    assert [d for _, _, d in received(rec)] == [e.data for e in events if e.channel == "ZMP"]
    zmp = [e for e in events if e.channel == "ZMP"]
    times = [t for t, _, _ in received(rec)]
    assert times[-1] - times[0] < 0.2 * (zmp[-1].timestamp - zmp[0].timestamp) / 1e6


def test_replay_of_a_damaged_log_plays_the_readable_part(recorded: dict[str, Path], tmp_path: Path) -> None:
    events = list(EventLogReader(recorded["all"]))
    damaged = tmp_path / "damaged.lcmlog"
    cut = events[100].offset + 10  # inside the header of event 100
    damaged.write_bytes(recorded["all"].read_bytes()[:cut])
    proc, rec, _ = replay_into_recorder(damaged, "--speed", "0", "--channel", "ESTOP|HEARTBEAT_.*|JOINT_COMMAND")
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines()[-1] == (
        f"error: {damaged}: byte {events[100].offset}: truncated event header: 10 of 28 bytes, then the file ends "
        "(after 100 good events)")
    assert len(rec.messages["JOINT_COMMAND"]) == sum(e.channel == "JOINT_COMMAND" for e in events[:100])


def test_replay_loop_until_stopped(recorded: dict[str, Path]) -> None:
    url = private_url()
    rec = Recorder(url)
    try:
        proc = subprocess.Popen([sys.executable, "-m", "orchestrator", "replay", str(recorded["all"]), "--url", url,
                                 "--loop", "--speed", "4", "--channel", "ZMP"], stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True)
        time.sleep(2.0)  # about 6 passes of 0.3 s
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=10)
        time.sleep(0.2)
    finally:
        rec.stop()
    assert proc.returncode == 0, err
    zmp = [e.data for e in our_events(recorded["all"]) if e.channel == "ZMP"]
    got = [d for _, d in rec.messages["ZMP"]]
    assert len(got) > 3 * len(zmp)
    assert got[: 3 * len(zmp)] == 3 * zmp
    assert "passes" in out


def test_split_increment_duration(tmp_path: Path) -> None:
    """--split-mb with --increment: FILE.00, .01, ... (a name that exists is skipped), each file
    exceeding N MiB by its last event only; --duration ends the recording by itself."""
    url = private_url()
    base = tmp_path / "split.lcmlog"
    (tmp_path / "split.lcmlog.01").write_bytes(b"an earlier file")
    limit = 0.02  # MiB
    samples = [Sample("JOINT_COMMAND", s.data, 0.001) for s in known_messages(400) if s.channel == "JOINT_COMMAND"]
    logger = Logger(base, url, "--increment", "--split-mb", str(limit), "--duration", "2.5",
                    "--realtime")
    publish(url, samples)
    out, err = logger.proc.communicate(timeout=20)
    assert logger.proc.returncode == 0, err
    files = sorted(tmp_path.glob("split.lcmlog.*"))
    names = [f.name for f in files]
    total = sum(len(s.data) + 28 + len("JOINT_COMMAND") for s in samples)
    expected_files = 1 + int(total // (limit * (1 << 20)))
    assert names[:3] == ["split.lcmlog.00", "split.lcmlog.01", "split.lcmlog.02"]
    assert (tmp_path / "split.lcmlog.01").read_bytes() == b"an earlier file"
    logs = [f for f in files if f.name != "split.lcmlog.01"]
    assert len(logs) in (expected_files, expected_files + 1)
    events = []
    for f in logs:
        mine = our_events(f)
        assert [e.number for e in EventLogReader(f)] == list(range(len(list(EventLogReader(f)))))
        assert [(e[2], e[3]) for e in lcm_events(f) if e[2] != SELF_TEST] == pairs(mine)
        if f != logs[-1]:
            size = f.stat().st_size
            assert size > limit * (1 << 20) >= size - mine[-1].size
        events += mine
    assert pairs(events) == [(s.channel, s.data) for s in samples]


def test_rotate_on_sighup(tmp_path: Path) -> None:
    """--rotate K: SIGHUP starts the next file (as with lcm-logger); the last K files are kept."""
    url = private_url()
    logger = Logger(tmp_path / "r.lcmlog", url, "--rotate", "2")
    batches = [known_messages(20, gaps=(0.002,)) for _ in range(3)]
    for i, batch in enumerate(batches):
        publish(url, batch)
        time.sleep(0.3)
        if i < 2:
            logger.proc.send_signal(signal.SIGHUP)
            time.sleep(0.3)
    proc = logger.stop()
    assert proc.returncode == 0, proc.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.lcmlog.0", "r.lcmlog.1"]
    assert pairs(our_events(tmp_path / "r.lcmlog.0")) == [(s.channel, s.data) for s in batches[2]]
    assert pairs(our_events(tmp_path / "r.lcmlog.1")) == [(s.channel, s.data) for s in batches[1]]


def test_quiet_duration(tmp_path: Path) -> None:
    proc = dany("log", "-o", tmp_path / "q.lcmlog", "--url", private_url(), "--duration", "0.3", "--quiet")
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout == "" and proc.stderr == ""
    assert all(e.channel == SELF_TEST for e in EventLogReader(tmp_path / "q.lcmlog"))


def test_logger_refuses_bad_options(tmp_path: Path) -> None:
    existing = tmp_path / "x.lcmlog"
    existing.write_bytes(b"")
    cases = {
        (str(existing),): "the file exists (--force overwrites it",
        (str(tmp_path / "a"), "--split-mb", "1"): "--split-mb needs --increment or --rotate",
        (str(tmp_path / "b"), "--increment", "--rotate", "2"): "--increment and --rotate",
        (str(tmp_path / "c"), "--rotate", "0"): "argument --rotate: expected a whole number of at least 1, got '0'",
        (str(tmp_path / "d"), "--channel", "(", "--duration", "1"): "--channel: not a regular expression",
    }
    for args, message in cases.items():
        proc = dany("log", "-o", *args)
        assert proc.returncode == 2, (args, proc.stderr)
        assert proc.stderr.startswith("error: ") and message in proc.stderr, proc.stderr


def test_our_writer_played_by_lcm_logplayer(tmp_path: Path) -> None:
    import lcm

    samples = known_messages(60, gaps=(0.001,))
    path = tmp_path / "ours.lcmlog"
    stamps = write_log(path, samples)
    assert [(e[1], e[2], e[3]) for e in lcm_events(path)] == [(t, s.channel, s.data) for t, s in
                                                              zip(stamps, samples, strict=True)]
    url = private_url()
    rec = Recorder(url)
    try:
        proc = subprocess.run([str(Path(lcm.__file__).parent.parent / "bin" / "lcm-logplayer"), "-l", url, str(path)],
                              capture_output=True, text=True, timeout=30)
        time.sleep(0.3)
    finally:
        rec.stop()
    assert proc.returncode == 0, proc.stderr
    assert [(c, d) for _, c, d in received(rec)] == [(s.channel, s.data) for s in samples]
