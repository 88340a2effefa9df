"""`dany launch LAUNCH.toml`: start LCM nodes as supervised child processes (docs/launch.md).

One single-threaded loop (select on the LCM socket and the children's output pipes, at most
POLL s per turn) receives the heartbeats, relays the nodes' output, reaps exited children,
applies their on_exit policy and prints the status lines. stdout carries only the launcher's
own lines (one event per line, `<event> <node> key=value ...`); the nodes' stdout and stderr go
to the launcher's stderr, each line prefixed with `[<node>] `."""

from __future__ import annotations

import argparse
import functools
import json
import os
import select
import signal
import subprocess
import sys
import tempfile
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path
from types import ModuleType
from typing import IO, Any

from orchestrator.arguments import POSITIVE
from orchestrator.errors import DanyError
from orchestrator.lcm.launch_file import DEFAULT_URL, Launch, NodeSpec, load_launch
from orchestrator.lcm.receive_buffer import with_receive_buffer
from orchestrator.scenario import suggestion

POLL = 0.05  # s: the longest turn of the loop, so a node's exit is reported well within 0.5 s
SILENT_AFTER = 0.5  # s without a heartbeat before a node shows as `silent`
RATE_WINDOW = 1_000_000  # us of heartbeats the step rate is measured over
HEARTBEAT_STATES = ("starting", "running", "fault", "stopping")  # heartbeat_t.state 0..3
SIGNALS = (signal.SIGINT, signal.SIGTERM)
ESTOP_CHANNEL = "ESTOP"


class LaunchFailed(DanyError):
    """A node failed (start timeout, death under on_exit = "stop", too many restarts): exit 3."""

    exit_code = 3


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The arguments of `dany launch` (the CLI wires the subcommand and calls main)."""
    parser.add_argument("launch", type=Path, metavar="LAUNCH.toml")
    parser.add_argument("--url", default=None, metavar="URL",
                        help="LCM URL for the launcher and every node (default: $LCM_DEFAULT_URL, "
                             f"else the file's [launch] url, else {DEFAULT_URL})")
    parser.add_argument("--only", action="append", default=[], metavar="NAME[,NAME...]",
                        help="start only these nodes, in the file's order (repeatable)")
    parser.add_argument("--duration", type=POSITIVE, default=None, metavar="S",
                        help="stop all cleanly S seconds after the last node started")
    parser.add_argument("--stats", type=Path, default=None, metavar="DIR",
                        help="each node writes its statistics to DIR/<name>.json")
    parser.add_argument("--set", action="append", default=[], metavar="NODE.KEY=VALUE",
                        help="override for one node: an FMU node's parameter (NODE.VAR=VALUE) or a hardware node's "
                             "key, e.g. servo_io.port=/dev/ttyUSB0 (repeatable)")
    parser.add_argument("--emulate", action="store_true",
                        help="start `dany emulate` first and point the hardware nodes' ports at its "
                             "pseudo-terminals (docs/hardware.md)")


def main(args: argparse.Namespace) -> int:
    launch = load_launch(args.launch)
    items = [args.only] if isinstance(args.only, str) else args.only or []  # one string or a list (repeated)
    only = [name.strip() for item in items for name in item.split(",") if name.strip()]
    nodes = launch.select(only) if only else launch.nodes
    if args.duration is not None and not args.duration > 0:
        raise DanyError(f"--duration: must be a positive number of seconds, got {args.duration:g}")
    url = args.url or os.environ.get("LCM_DEFAULT_URL") or launch.url or DEFAULT_URL
    nodes = with_overrides(nodes, getattr(args, "set", None) or [])
    if getattr(args, "emulate", False):
        nodes = emulated(launch, nodes)
    stats: Path | None = args.stats
    if stats is not None:
        try:
            stats.mkdir(parents=True, exist_ok=True)
        except OSError as e:
            raise DanyError(f"--stats: cannot create {stats}: {e.strerror or e}") from None
    return Supervisor(launch, nodes, url, stats, functools.partial(node_command, realtime=launch.realtime)) \
        .run(args.duration)


def with_overrides(nodes: tuple[NodeSpec, ...], items: list[str]) -> tuple[NodeSpec, ...]:
    """`--set NODE.KEY=VALUE`: appended to that node's own settings (after the launch file's)."""
    extra: dict[str, list[str]] = {}
    names = [n.name for n in nodes]
    for item in items:
        target, eq, value = item.partition("=")
        node, dot, key = target.strip().partition(".")
        if not eq or not dot or not key or not value.strip():
            raise DanyError(f"--set {item}: expected NODE.KEY=VALUE")
        if node not in names:
            raise DanyError(f"--set {item}: no node '{node}'{suggestion(node, names)} (nodes: {', '.join(names)})")
        spec = next(n for n in nodes if n.name == node)
        extra.setdefault(node, []).append(f"{node}.{key}={value}" if spec.kind == "fmu" else f"{key}={value}")
    return tuple(replace(n, set=n.set + tuple(extra.get(n.name, []))) for n in nodes)


EMULATOR = "emulate"  # the name of the emulator node `--emulate` adds


def emulated(launch: Launch, nodes: tuple[NodeSpec, ...]) -> tuple[NodeSpec, ...]:
    """The nodes with `dany emulate` in front and the hardware nodes' ports on its ptys (symlinks
    in a fresh temporary folder); the controller's protocol and the robot are the servo node's."""
    from orchestrator.hardware.config import load_servo_io, load_zmp_sensor
    from orchestrator.hardware.process import parse_overrides

    links = Path(tempfile.mkdtemp(prefix="dany-emulate-"))
    servo, board = links / "servo-controller", links / "foot-board"
    args = ["--servo-link", str(servo), "--board-link", str(board)]
    out = []
    for n in nodes:
        if n.kind == "servo-io":
            config = load_servo_io(n.map, parse_overrides(list(n.set), f"{n.key}.set"))
            args += ["--protocol", config.protocol, "--device", str(config.device), "--robot", str(config.robot.path)]
            n = replace(n, set=n.set + (f"port={servo}",))
        elif n.kind == "zmp-sensor":
            load_zmp_sensor(n.map, parse_overrides(list(n.set), f"{n.key}.set"))
            n = replace(n, set=n.set + (f"port={board}",))
        out.append(n)
    if not any(n.kind in ("servo-io", "zmp-sensor") for n in nodes):
        raise DanyError(f"--emulate: {launch.path} has no servo-io or zmp-sensor node to emulate the hardware of")
    spec = NodeSpec(EMULATOR, launch.path, "stop", 0, tuple(args), "--emulate", "emulate")
    return (spec, *out)


def node_command(spec: NodeSpec, url: str, stats: Path | None, realtime: bool = False) -> list[str]:
    """The command line of one node through this interpreter: `dany node` for an FMU, the
    hardware process otherwise."""
    if spec.kind == "emulate":
        return [sys.executable, "-m", "orchestrator", "emulate", "--url", url, "--name", spec.name, *spec.set,
                *(["--realtime"] if realtime else [])]
    command = "node" if spec.kind == "fmu" else spec.kind
    cmd = [sys.executable, "-m", "orchestrator", command, str(spec.map), "--url", url, "--name", spec.name]
    if realtime:
        cmd.append("--realtime")
    for item in spec.set:
        cmd += ["--set", item]
    if stats is not None:
        cmd += ["--stats", str(stats / f"{spec.name}.json")]
    return cmd


def open_lcm(lcm: ModuleType, url: str) -> Any:
    """An LCM instance, or DanyError with the library's reason: it prints that to fd 2 itself, so
    fd 2 is captured meanwhile to keep the error to one line."""
    sys.stderr.flush()
    saved = os.dup(2)
    with tempfile.TemporaryFile() as captured:
        os.dup2(captured.fileno(), 2)
        try:
            lc, error = lcm.LCM(with_receive_buffer(url)), None
        except Exception as e:  # RuntimeError("Couldn't create LCM")
            lc, error = None, e
        finally:
            os.dup2(saved, 2)
            os.close(saved)
        captured.seek(0)
        said = captured.read().decode("utf-8", "replace").strip()
    if error is None:
        if said:  # a warning: pass it on
            print(said, file=sys.stderr)
        return lc
    reason = said.splitlines()[-1].removeprefix("Error: ") if said else str(error)
    raise DanyError(f"cannot open LCM at '{url}': {reason}")


def drain_lcm(lc: Any, limit: int) -> None:
    """Handle every LCM message already waiting, without blocking; at most `limit` (a flood on a
    channel cannot starve the rest of a loop)."""
    fd = lc.fileno()
    for _ in range(limit):
        if not select.select([fd], [], [], 0)[0]:
            return
        lc.handle()


def describe_exit(code: int) -> str:
    """`code=N`, or `signal=SIGNAME` for a child ended by a signal (Popen's negative code)."""
    if code >= 0:
        return f"code={code}"
    try:
        return f"signal={signal.Signals(-code).name}"
    except ValueError:
        return f"signal={-code}"


@dataclass(frozen=True)
class Ending:
    """Why the launch ends: `reason` for the stop-all line; `error` (one line) when it failed."""

    reason: str
    error: str | None = None


class Node:
    """One supervised node: its current process, its last heartbeat and its step-rate window."""

    def __init__(self, spec: NodeSpec) -> None:
        self.spec = spec
        self.proc: subprocess.Popen[bytes] | None = None
        self.restarts = 0
        self.spawned = 0.0  # monotonic time of the current process's start
        self.exit: str | None = None  # describe_exit() once the current process has ended
        self.beat: Any = None  # the current process's last heartbeat_t, None before its first
        self.beat_at = 0.0  # monotonic time it arrived
        self.samples: deque[tuple[int, int]] = deque()  # (utime, steps) of recent heartbeats
        self.shown: tuple[str, int] | None = None  # (state, restarts) of the last status line

    @property
    def name(self) -> str:
        return self.spec.name

    def reset(self, proc: subprocess.Popen[bytes]) -> None:
        self.proc, self.spawned, self.exit = proc, time.monotonic(), None
        self.beat, self.samples = None, deque()

    def on_heartbeat(self, beat: Any) -> None:
        self.beat, self.beat_at = beat, time.monotonic()
        self.samples.append((beat.utime, beat.steps))
        while len(self.samples) > 2 and self.samples[-1][0] - self.samples[0][0] > RATE_WINDOW:
            self.samples.popleft()

    def state(self, now: float) -> str:
        if self.proc is None:
            return "pending"
        if self.exit is not None:
            return "exited"
        if self.beat is None:
            return "waiting"
        if now - self.beat_at > SILENT_AFTER:
            return "silent"
        state = self.beat.state
        return HEARTBEAT_STATES[state] if 0 <= state < len(HEARTBEAT_STATES) else f"state{state}"

    def rate(self) -> float:
        """Steps per second over the last ~1 s of heartbeats (their own utime, not arrival time)."""
        if len(self.samples) < 2:
            return 0.0
        (t0, s0), (t1, s1) = self.samples[0], self.samples[-1]
        return (s1 - s0) * 1e6 / (t1 - t0) if t1 > t0 else 0.0

    def status_line(self, now: float) -> str:
        state = self.state(now)
        b = self.beat
        fresh = b is not None and state not in ("silent", "exited")
        line = (f"status {self.name} state={state} rate={self.rate() if fresh else 0.0:.1f} "
                f"steps={b.steps if b else 0} misses={b.deadline_misses if b else 0} "
                f"decode_errors={b.decode_errors if b else 0} stale_inputs={b.stale_inputs if b else 0} "
                f"restarts={self.restarts}")
        if b is not None and b.last_error:
            line += f" last_error={json.dumps(b.last_error)}"
        return line


@dataclass
class _Pipe:
    node: Node
    file: IO[bytes]
    partial: bytes = b""  # the start of a line not yet complete


class Supervisor:
    def __init__(self, launch: Launch, specs: tuple[NodeSpec, ...], url: str, stats: Path | None,
                 command: Callable[[NodeSpec, str, Path | None], list[str]] = node_command) -> None:
        self.launch, self.url, self.stats, self.command = launch, url, stats, command
        self.nodes = [Node(spec) for spec in specs]  # in start order
        self.by_channel = {f"HEARTBEAT_{n.name}": n for n in self.nodes}
        self.pipes: dict[int, _Pipe] = {}  # by fd: the children's stdout and stderr
        self.starting: Node | None = None  # the node whose first heartbeat the start phase waits for
        self.signalled: str | None = None  # the name of the first SIGINT/SIGTERM received
        self.stopping = False
        self.kill_now = False  # a second signal during the stop: SIGKILL what is left
        self.next_status = 0.0
        self.lc: Any = None
        self.heartbeat_cls: Any = None
        self.estops = 0  # estop_t messages sent (their seq)

    # --- the run ------------------------------------------------------------------------------

    def run(self, duration: float | None) -> int:
        import lcm

        from orchestrator.lcm.types import package

        self.heartbeat_cls = package().heartbeat_t
        self.lc = open_lcm(lcm, self.url)
        for channel in self.by_channel:
            self.lc.subscribe(channel, self._on_heartbeat)
        previous = {sig: signal.signal(sig, self._on_signal) for sig in SIGNALS}
        self._say(f"launch {self.launch.path} url={self.url} nodes={','.join(n.name for n in self.nodes)}")
        ending = Ending("error", "the launcher failed")  # replaced unless an exception escapes
        try:
            ending = self._start_all() or self._supervise(duration)
        finally:
            unclean = self._stop_all(ending.reason)
            for sig, handler in previous.items():
                signal.signal(sig, handler)
        if ending.error is not None:
            raise LaunchFailed(ending.error)
        if unclean:
            raise LaunchFailed(f"not every node stopped cleanly: {', '.join(unclean)}")
        return 0

    def _start_all(self) -> Ending | None:
        """Start the nodes in order, each after the previous one's first heartbeat."""
        for node in self.nodes:
            self._spawn(node)
            self.starting = node
            deadline = node.spawned + self.launch.start_timeout
            while node.beat is None:
                now = time.monotonic()
                if self.signalled:
                    return Ending(f"signal={self.signalled}")
                if now >= deadline:
                    return Ending("start-timeout", f"node '{node.name}' sent no heartbeat on HEARTBEAT_{node.name} "
                                                   f"within {self.launch.start_timeout:g} s of its start "
                                                   f"(launch.start_timeout; LCM URL {self.url})")
                ending = self._turn(min(POLL, deadline - now))
                if ending is not None:
                    return ending
            self.starting = None
        return None

    def _supervise(self, duration: float | None) -> Ending:
        end = time.monotonic() + duration if duration is not None else None
        while True:
            if self.signalled:
                return Ending(f"signal={self.signalled}")
            now = time.monotonic()
            if end is not None and now >= end:
                return Ending("duration")
            ending = self._turn(POLL if end is None else min(POLL, end - now))
            if ending is not None:
                return ending

    def _turn(self, timeout: float) -> Ending | None:
        """One turn of the loop: messages and output, then exits and their policy, then status."""
        self._wait(timeout)
        for node in self.nodes:
            if self._reap(node):
                ending = self._on_exit(node)
                if ending is not None:
                    return ending
        self._status()
        return None

    def _on_exit(self, node: Node) -> Ending | None:
        """Apply the node's on_exit policy; an Ending when it stops the launch. A node that died
        (any end but a clean exit 0) engages the e-stop first: the servo driver goes safe."""
        spec, how = node.spec, node.exit or ""
        if how != "code=0":
            self._estop(f"node '{node.name}' exited ({how})")
        if node is self.starting:
            self._say(f"exit {node.name} {how} action=stop-all")
            return Ending("start-failed", f"node '{node.name}' exited before its first heartbeat "
                                          f"({how}; see its output on stderr)")
        if how == "code=0" and spec.on_exit == "restart":  # it finished (its FMU ended): nothing to restart
            self._say(f"exit {node.name} {how} action=none")
            return Ending("finished") if all(n.exit is not None for n in self.nodes) else None
        if spec.on_exit == "restart" and node.restarts < spec.max_restarts:
            node.restarts += 1
            self._say(f"exit {node.name} {how} action=restart restart={node.restarts}/{spec.max_restarts}")
            self._spawn(node)
            return None
        self._say(f"exit {node.name} {how} action=stop-all")
        if spec.on_exit == "restart":
            return Ending("max-restarts", f"node '{node.name}' exited ({how}) after {spec.max_restarts} restarts "
                                          f"(max_restarts = {spec.max_restarts})")
        if how == "code=0":  # finished, under "stop": a clean end of the launch
            return Ending("finished")
        return Ending("node-exit", f"node '{node.name}' exited ({how}); its on_exit is \"stop\"")

    def _stop_all(self, reason: str) -> list[str]:
        """SIGTERM each running node in reverse start order, SIGKILL after stop_timeout. Returns the
        nodes that did not stop cleanly (killed, or an exit code other than 0), as `name (how)`."""
        self.stopping = True
        self._say(f"stop-all reason={reason}")
        unclean = []
        for node in reversed(self.nodes):
            if node.proc is None or node.exit is not None:
                continue
            t0 = time.monotonic()
            node.proc.send_signal(signal.SIGTERM)
            killed = False
            while not self._reap(node):
                if not killed and (self.kill_now or time.monotonic() - t0 >= self.launch.stop_timeout):
                    node.proc.kill()
                    killed = True
                self._wait(POLL)
            line = f"stopped {node.name} {node.exit} in={time.monotonic() - t0:.2f}s"
            self._say(line + " action=kill" if killed else line)
            # Ended by the SIGTERM itself: it was still starting, before its handler was in place
            if node.exit not in ("code=0", "signal=SIGTERM") or killed:
                unclean.append(f"{node.name} ({node.exit}{', killed' if killed else ''})")
        return unclean

    def _estop(self, reason: str) -> None:
        from orchestrator.hardware.estop import REPEATS, estop_message

        for i in range(REPEATS):  # a lost datagram must not lose the e-stop
            self.lc.publish(ESTOP_CHANNEL, estop_message(True, reason, self.estops + i))
        self.estops += REPEATS
        self._say(f"estop reason={json.dumps(reason)}")

    # --- processes ----------------------------------------------------------------------------

    def _spawn(self, node: Node) -> None:
        # Its own process group: a Ctrl-C in the terminal reaches only the launcher, which then
        # stops the nodes in reverse order (a SIGKILLed launcher leaves them running).
        proc = subprocess.Popen(self.command(node.spec, self.url, self.stats), stdin=subprocess.DEVNULL,
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, process_group=0)
        node.reset(proc)
        for file in (proc.stdout, proc.stderr):
            assert file is not None
            os.set_blocking(file.fileno(), False)
            self.pipes[file.fileno()] = _Pipe(node, file)
        extra = f" restart={node.restarts}/{node.spec.max_restarts}" if node.restarts else ""
        self._say(f"start {node.name} pid={proc.pid}{extra}")

    def _reap(self, node: Node) -> bool:
        """True once when the node's current process has ended: its output and its last
        heartbeats are taken in first, so they are not mistaken for those of a restarted process."""
        if node.proc is None or node.exit is not None:
            return False
        code = node.proc.poll()
        if code is None:
            return False
        self._drain_lcm()
        for fd in [fd for fd, pipe in self.pipes.items() if pipe.node is node]:
            self._relay(fd, until_eof=True)
        node.exit = describe_exit(code)
        return True

    # --- messages, output, status -------------------------------------------------------------

    def _wait(self, timeout: float) -> None:
        fd = self.lc.fileno()
        try:
            readable, _, _ = select.select([fd, *self.pipes], [], [], max(0.0, timeout))
        except InterruptedError:
            return
        for ready in readable:
            if ready == fd:
                self._drain_lcm()
            elif ready in self.pipes:
                self._relay(ready)

    def _drain_lcm(self) -> None:
        drain_lcm(self.lc, 1000)

    def _on_heartbeat(self, channel: str, data: bytes) -> None:
        node = self.by_channel.get(channel)
        if node is None or node.proc is None or node.exit is not None:
            return
        try:
            beat = self.heartbeat_cls.decode(data)
        except Exception:  # not a heartbeat_t (another type on the channel, a truncated message)
            return
        first = node.beat is None
        node.on_heartbeat(beat)
        if first:
            self._say(f"ready {node.name} state={node.state(time.monotonic())} "
                      f"in={time.monotonic() - node.spawned:.2f}s")

    def _relay(self, fd: int, until_eof: bool = False) -> None:
        """Copy a child's output to stderr, line by line, prefixed with its node's name."""
        pipe = self.pipes[fd]
        while True:
            try:
                data = os.read(fd, 65536)
            except BlockingIOError:
                data = None
            if data:
                *lines, rest = (pipe.partial + data).split(b"\n")
                for line in lines:
                    self._relay_line(pipe.node, line)
                pipe.partial = rest
                if until_eof:
                    continue
                return
            if data is None and not until_eof:
                return
            # EOF, or a dead child whose pipe is still held open by a process of its own: flush, close
            if pipe.partial:
                self._relay_line(pipe.node, pipe.partial)
            del self.pipes[fd]
            pipe.file.close()
            return

    @staticmethod
    def _relay_line(node: Node, line: bytes) -> None:
        sys.stderr.write(f"[{node.name}] {line.decode('utf-8', 'replace').rstrip()}\n")
        sys.stderr.flush()

    def _status(self) -> None:
        """A status line per node every status_interval, and for a node whenever its state changes."""
        if self.stopping:
            return
        now = time.monotonic()
        interval = self.launch.status_interval
        periodic = interval > 0 and now >= self.next_status
        if periodic:
            self.next_status = now + interval
        for node in self.nodes:
            shown = (node.state(now), node.restarts)
            if periodic or shown != node.shown:
                node.shown = shown
                self._say(node.status_line(now))

    @staticmethod
    def _say(line: str) -> None:
        print(line, flush=True)  # flushed: a pipe reader sees each line as it happens

    def _on_signal(self, signum: int, frame: Any) -> None:
        if self.stopping:
            self.kill_now = True
        elif self.signalled is None:
            self.signalled = signal.Signals(signum).name
