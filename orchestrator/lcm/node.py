"""`dany node MAP.toml`: one FMU as a real-time LCM process (docs/lcm.md).

The FMU runs through the orchestrator's own FMU layer (Slave), with the start values resolved
as in scenarios. Subscribed messages write the FMU's input arrays as they arrive (latest value
held); each step sets the inputs, steps the FMU and publishes the mapped outputs. A periodic node
steps on absolute deadlines t0 + k * period; a triggered node steps once per message on its
trigger channel. Heartbeats go out at 10 Hz on HEARTBEAT_<name>."""

from __future__ import annotations

import gc
import json
import math
import os
import resource
import select
import signal
import sys
import time
from array import array
from pathlib import Path
from typing import Any

import numpy as np

from orchestrator.errors import DanyError, SimulationError
from orchestrator.fmu import KINDS, STATUS_NAMES, Slave, kind_of, start_number
from orchestrator.lcm.launch import drain_lcm, open_lcm
from orchestrator.lcm.map_file import SELF, Binding, NodeMap, Publication, Subscription
from orchestrator.lcm.message_filler import MessageFiller
from orchestrator.lcm.realtime import PERIODIC_PRIORITY, TRIGGERED_PRIORITY, Realtime, enter_realtime, precise_timers
from orchestrator.lcm.types import package
from orchestrator.lcm.url import resolve_url

HEARTBEAT_PERIOD = 0.1  # s
QUEUE_CAPACITY = 1000  # messages per subscription
MAX_CATCH_UP = 20  # ticks a late periodic node steps one by one before it merges the rest
STARTING, RUNNING, FAULT, STOPPING = range(4)
STATE_NAMES = ("starting", "running", "fault", "stopping")


class NodeError(DanyError):
    """The node could not run on (an FMU error, an input that never came): exit 3."""

    exit_code = 3


def utime_now() -> int:
    return time.time_ns() // 1000


class _Input:
    """A subscription at run time: decodes messages into the FMU's input arrays."""

    def __init__(self, sub: Subscription, slave: Slave, index: dict[str, tuple[str, int]]) -> None:
        self.sub, self.channel, self.decode = sub, sub.channel, sub.type.decode
        self.max_age, self.on_stale = sub.max_age, sub.on_stale
        # (field, element index or None, the input array, its index, real?) per binding
        self.writes = [(b.element.field.name, b.element.index, slave.inputs[index[b.var.name][0]].view,
                        index[b.var.name][1], kind_of(b.var) == "Real") for b in sub.bindings]
        self.valid = sub.valid
        self.count = self.invalid = 0
        self.last_arrival: float | None = None  # perf_counter
        self.source_utime = 0
        self.stale = False

    def apply(self, data: bytes) -> bool | None:
        """Decode one message and write its fields; False (nothing written) when it cannot be
        decoded or a mapped real field is not finite; None (nothing written, no error) when the
        message says its data is not valid (subscribe.valid)."""
        try:
            msg = self.decode(data)
            if self.valid is not None and not getattr(msg, self.valid):
                self.invalid += 1
                self.source_utime = int(msg.source_utime)
                return None
            values = []
            for name, i, _, _, real in self.writes:
                value = getattr(msg, name) if i is None else getattr(msg, name)[i]
                if real and not math.isfinite(value):
                    return False
                values.append(value)
        except Exception:  # a foreign type, a wrong fingerprint, a truncated message
            return False
        for (_, _, view, j, _), value in zip(self.writes, values, strict=True):
            view[j] = value
        self.count += 1
        self.last_arrival = time.perf_counter()
        self.source_utime = int(msg.source_utime)
        return True


class _Output(MessageFiller):
    """A publication at run time: fills a message from the FMU's output arrays (and, for echoed
    inputs, its input arrays): values = the output arrays by kind, then the input arrays by kind."""

    def __init__(self, pub: Publication, index: dict[str, tuple[str, int]],
                 in_index: dict[str, tuple[str, int]]) -> None:
        kinds = list(KINDS)

        def locate(b: Binding) -> tuple[int, int]:
            kind, j = index[b.var.name] if b.var.causality == "output" else in_index[b.var.name]
            return (0 if b.var.causality == "output" else len(kinds)) + kinds.index(kind), j

        super().__init__(pub, locate)
        self.channel, self.every = pub.channel, pub.every


class Node:
    def __init__(self, node_map: NodeMap, url: str, stats: Path | None = None, realtime: bool = False) -> None:
        self.map, self.name, self.stats_path = node_map, node_map.name, stats
        self.realtime: Realtime | None = None
        if realtime:  # before LCM starts its receive thread, which inherits the policy
            self.realtime = enter_realtime(TRIGGERED_PRIORITY if node_map.trigger else PERIODIC_PRIORITY,
                                           f"node {self.name}: ")
        import lcm

        self.lc = open_lcm(lcm, url)
        self.fd = self.lc.fileno()
        self.wakeup, self.wakeup_write = os.pipe()
        os.set_blocking(self.wakeup, False)
        os.set_blocking(self.wakeup_write, False)
        self.heartbeat_cls = package().heartbeat_t
        self.heartbeat_channel = f"HEARTBEAT_{self.name}"
        self.state = STARTING
        self.last_error = ""
        self.steps = self.misses = self.decode_errors = self.stale_inputs = self.heartbeats = 0
        self.fmu_time = 0.0
        self.ticks = self.published_ticks = 0  # periods the FMU has advanced; at the last publication
        self.step_time_max = 0.0
        self.step_times = array("d")
        self.jitters = array("d")
        self.stop_requested = False
        self.next_heartbeat = 0.0
        self.slave: Slave | None = None
        self.inputs: list[_Input] = []
        self.outputs: list[_Output] = []
        self.trigger: _Input | None = None
        # (arrival time, valid) of the trigger messages not yet stepped; an invalid one holds the outputs
        self.pending: list[tuple[float, bool]] = []
        self.held = 0  # trigger messages whose data was not valid: no step, the outputs held
        self.started = time.perf_counter()

    # --- heartbeats and state -----------------------------------------------------------------

    def heartbeat(self) -> None:
        msg = self.heartbeat_cls()
        msg.utime = msg.source_utime = utime_now()
        msg.seq = self.heartbeats
        msg.node, msg.state, msg.steps, msg.fmu_time = self.name, self.state, self.steps, self.fmu_time
        msg.deadline_misses, msg.decode_errors, msg.stale_inputs = self.misses, self.decode_errors, self.stale_inputs
        msg.step_time_max, msg.last_error = self.step_time_max, self.last_error[:500]
        self.lc.publish(self.heartbeat_channel, msg.encode())
        self.heartbeats += 1
        self.step_time_max = 0.0
        self.next_heartbeat = time.perf_counter() + HEARTBEAT_PERIOD

    def set_state(self, state: int, why: str = "") -> None:
        if state != self.state:
            self.state = state
            if why or state == RUNNING:
                self.last_error = why
            print(f"node {self.name}: {STATE_NAMES[state]}{': ' + why if why else ''}", file=sys.stderr, flush=True)
            self.heartbeat()

    # --- messages -----------------------------------------------------------------------------

    def _subscribe(self) -> None:
        for i in self.inputs:
            def handler(channel: str, data: bytes, i: _Input = i) -> None:
                applied = i.apply(data)
                if applied is False:
                    self.decode_errors += 1
                elif i is self.trigger:
                    self.pending.append((time.perf_counter(), applied is True))
            # LCM drops messages beyond a subscription's queue (30 by default) without a word; a
            # triggered node must see every message, so the queue holds a second of them.
            self.lc.subscribe(i.channel, handler).set_queue_capacity(QUEUE_CAPACITY)

    def wait(self, until: float) -> None:
        """Handle messages (and heartbeats) until the perf_counter time `until`."""
        while not self.stop_requested:
            now = time.perf_counter()
            if now >= self.next_heartbeat:
                self.heartbeat()
            timeout = min(until, self.next_heartbeat) - now
            if timeout <= 0:
                if now >= until:
                    return
                continue
            readable, _, _ = select.select([self.fd, self.wakeup], [], [], timeout)
            if self.wakeup in readable:
                os.read(self.wakeup, 64)  # the signal's handler has run
            if self.fd in readable:
                self.lc.handle()
                if self.pending:
                    return

    def _drain(self) -> None:
        """Handle every message already waiting, without blocking."""
        drain_lcm(self.lc, QUEUE_CAPACITY)

    def check_inputs(self, now: float) -> bool:
        """Update the stale flags and the state; False when a stale input stops the steps."""
        stopped = False
        reasons = []
        for i in self.inputs:
            # An input ages from its first message on (before it, it holds its start value; an
            # input the node cannot start without is marked init and waited for).
            if i.max_age is None or i.last_arrival is None:
                continue
            age = now - i.last_arrival
            stale = age > i.max_age
            if stale and not i.stale:
                self.stale_inputs += 1
            i.stale = stale
            if stale:
                reasons.append(f"input '{i.channel}' is stale: no message for {age:.3f} s (max_age {i.max_age:g} s)")
                stopped |= i.on_stale == "stop"
        if reasons:
            self.set_state(FAULT, "; ".join(reasons))
        elif self.state == FAULT:
            self.set_state(RUNNING)
        return not stopped

    # --- the FMU ------------------------------------------------------------------------------

    def _load(self) -> None:
        plan = self.map.plan
        slave = self.slave = Slave(self.name, plan.spec.path, plan.md, on_log=self._on_log)
        slave.instantiate()
        slave.setup_experiment(0.0, None)
        for v, value in plan.start_values.values():
            slave.set_start(v, value)
        index: dict[str, tuple[str, int]] = {}
        inputs: dict[str, list[int]] = {k: [] for k in KINDS}
        outputs: dict[str, list[int]] = {k: [] for k in KINDS}
        out_index: dict[str, tuple[str, int]] = {}
        for sub in self.map.subscriptions:
            for b in sub.bindings:
                kind = kind_of(b.var)
                index[b.var.name] = (kind, len(inputs[kind]))
                inputs[kind].append(b.var.valueReference)
        for pub in self.map.publications:
            for b in pub.bindings:
                if b.var.name not in out_index and b.var.causality == "output":
                    kind = kind_of(b.var)
                    out_index[b.var.name] = (kind, len(outputs[kind]))
                    outputs[kind].append(b.var.valueReference)
        slave.bind(inputs, outputs)
        # The inputs start from their start values (or the parameters given in the map file).
        for sub in self.map.subscriptions:
            for b in sub.bindings:
                kind, j = index[b.var.name]
                given = plan.start_values.get(b.var.name)
                start = given[1] if given else b.var.start
                if start is not None:
                    slave.inputs[kind].view[j] = start_number(kind, start)
        self.inputs = [_Input(sub, slave, index) for sub in self.map.subscriptions]
        self.outputs = [_Output(pub, out_index, index) for pub in self.map.publications]
        self.trigger = next((i for i in self.inputs if i.channel == self.map.trigger), None)
        self.sources = {i.channel: i for i in self.inputs}

    def _on_log(self, fmu: str, status: int, category: str, message: str) -> None:
        name = STATUS_NAMES[status] if 0 <= status < len(STATUS_NAMES) else str(status)
        print(f"FMU '{fmu}' {name}: {message}", file=sys.stderr, flush=True)

    def _initialize(self) -> None:
        """Initialization mode; the inputs marked init wait for their first message first."""
        slave = self.slave
        assert slave is not None
        slave.enter_initialization_mode()
        waiting = [i for i in self.inputs if i.sub.init]
        deadline = time.perf_counter() + self.map.startup_timeout
        while waiting and not self.stop_requested:
            waiting = [i for i in waiting if i.count == 0]
            if not waiting:
                break
            if time.perf_counter() > deadline:
                names = ", ".join(f"'{i.channel}' ({i.sub.key}.init)" for i in waiting)
                raise NodeError(f"node {self.name}: no message on {names} within the startup timeout of "
                                f"{self.map.startup_timeout:g} s")
            self.wait(min(deadline, time.perf_counter() + 0.01))
        self.pending.clear()  # messages before the start initialise; they trigger no step
        slave.set_inputs(0.0)
        slave.exit_initialization_mode()
        slave.get_outputs(0.0)

    def _step(self, periods: int = 1) -> bool:
        """Advance the FMU by `periods` periods: one step of that length when the FMU can take
        it, else that many steps of one period back to back. False when the FMU ended the
        simulation."""
        slave = self.slave
        assert slave is not None
        period = self.map.period
        h, count = (periods * period, 1) if slave.variable_steps else (period, periods)
        for _ in range(count):
            t = self.fmu_time
            slave.set_inputs(t)
            ended = slave.do_step(t, h)
            if ended is not None:
                self.fmu_time = ended
                slave.get_outputs(ended)
                return False
            self.fmu_time = t + h
            slave.get_outputs(self.fmu_time)
        self.steps += 1
        self.ticks += periods
        return True

    def _publish(self, sample_utime: int, first: bool = False, held: bool = False) -> None:
        """The publications due after this step; `first`: all of them (initialisation); `held`:
        all of them again with the outputs as they are, for a trigger message that stepped nothing."""
        slave = self.slave
        assert slave is not None
        values = [slave.outputs[k].view.tolist() for k in KINDS] + [slave.inputs[k].view.tolist() for k in KINDS]
        now = utime_now()
        before, ticks = self.published_ticks, self.ticks
        self.published_ticks = ticks
        for out in self.outputs:
            # every n-th period: published when this step crossed a multiple of n
            if not (first or held) and ticks // out.every == before // out.every:
                continue
            source = out.pub.source
            if source == SELF or (source is None and self.trigger is None):
                source_utime = sample_utime
            elif source is not None:
                source_utime = self.sources[source].source_utime
            else:
                source_utime = self.trigger.source_utime
            self.lc.publish(out.channel, out.message(values, now, source_utime))

    # --- running ------------------------------------------------------------------------------

    def run(self) -> int:
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, self._request_stop)
        # A signal writes a byte to this pipe, so that a wait in select() ends at once (a stop
        # then takes milliseconds, not the rest of a timeout: the other nodes see no stale input).
        signal.set_wakeup_fd(self.wakeup_write)
        precise_timers()
        self.heartbeat()
        try:
            self._load()
            self._subscribe()
            self._initialize()
            self._publish(utime_now(), first=True)
            self.set_state(RUNNING)
            gc.collect()
            gc.freeze()  # the set-up's objects are never collected: shorter pauses while stepping
            if self.map.trigger is None:
                self._periodic()
            else:
                self._triggered()
            if self.slave is not None:
                self.slave.terminate()
        except DanyError as e:
            self.last_error = str(e)
            self.state = FAULT
            self.heartbeat()
            if isinstance(e, SimulationError):
                raise NodeError(f"node {self.name}: {e}") from None
            raise
        finally:
            if self.slave is not None:
                self.slave.report_pending()
                self.slave.free()
            if self.realtime is not None:
                self.realtime.leave()
            self._write_stats()
        self.state = STOPPING
        self.heartbeat()
        return 0

    def _request_stop(self, signum: int, frame: Any) -> None:
        self.stop_requested = True

    def _periodic(self) -> None:
        period, late = self.map.period, self.map.late_tolerance
        # Ticks on a grid shared by every periodic node of this machine (CLOCK_MONOTONIC): at
        # multiples of the period, shifted by phase * period, so that a consumer can be placed
        # half a period after its producer instead of beating against it.
        offset = self.map.phase * period
        t0 = math.floor((time.perf_counter() - offset) / period) * period + offset
        k = 1  # tick 0 was the initialisation
        perf, step_times, jitters = time.perf_counter, self.step_times, self.jitters
        while not self.stop_requested:
            due = t0 + k * period
            self.wait(due)
            if self.stop_requested:
                break
            start = perf()
            lateness = start - due
            behind = int(lateness // period) if lateness >= period else 0  # later ticks already due
            # Catching up: each tick due gets its own step and its own messages, back to back, so
            # that the triggered nodes downstream step once per message and stay on this clock.
            # Further behind than MAX_CATCH_UP ticks, the rest are merged into one step.
            merged = max(0, behind - MAX_CATCH_UP)
            for i in range(behind - merged + 1):
                self._drain()  # the inputs as fresh as they are now (also between catch-up ticks)
                sample = utime_now()
                if self.check_inputs(perf()):
                    if not self._step(merged + 1 if i == 0 else 1):
                        self._publish(sample)
                        print(f"node {self.name}: the FMU ended the simulation at t={self.fmu_time:g} s",
                              file=sys.stderr, flush=True)
                        return
                    self._publish(sample)
            end = perf()
            # Tick k is missed when it starts later than its tolerance or ends after the next tick;
            # the ticks caught up (or merged) meanwhile missed theirs too.
            missed = behind + (1 if lateness > late or end > due + (behind + 1) * period else 0)
            self.misses += missed
            elapsed = end - start
            step_times.append(elapsed)
            jitters.append(lateness)
            if elapsed > self.step_time_max:
                self.step_time_max = elapsed
            k += behind + 1

    def _triggered(self) -> None:
        period = self.map.period
        perf, step_times, jitters = time.perf_counter, self.step_times, self.jitters
        while not self.stop_requested:
            if not self.pending:
                self.wait(perf() + HEARTBEAT_PERIOD)
                self.check_inputs(perf())
                continue
            arrival, valid = self.pending.pop(0)
            start = perf()
            sample = utime_now()
            # One step of one period per message: a periodic publisher sends one message per tick,
            # also when it catches up after a miss (docs/lcm.md). A message without valid data
            # (subscribe.valid) steps nothing: the outputs are held and published again.
            if not valid:
                self.held += 1
                self._publish(sample, held=True)
            elif self.check_inputs(start):
                if not self._step(1):
                    self._publish(sample)
                    return
                self._publish(sample)
            end = perf()
            if end > arrival + period:
                self.misses += 1
            step_times.append(end - start)
            jitters.append(start - arrival)
            if end - start > self.step_time_max:
                self.step_time_max = end - start

    # --- statistics ---------------------------------------------------------------------------

    def _write_stats(self) -> None:
        if self.stats_path is None:
            return
        usage = resource.getrusage(resource.RUSAGE_SELF)
        wall = time.perf_counter() - self.started

        def percentiles(values: array) -> dict[str, float]:
            if not values:
                return {"p50": math.nan, "p99": math.nan, "max": math.nan}
            a = np.frombuffer(values, dtype=np.float64)
            return {"p50": float(np.percentile(a, 50)), "p99": float(np.percentile(a, 99)), "max": float(a.max())}

        stats = {
            "node": self.name, "steps": self.steps, "deadline_misses": self.misses,
            "decode_errors": self.decode_errors, "stale_inputs": self.stale_inputs, "held": self.held,
            "invalid_inputs": {i.channel: i.invalid for i in self.inputs if i.valid is not None}, "wall_time": wall,
            "cpu_time": usage.ru_utime + usage.ru_stime, "cpu_share": (usage.ru_utime + usage.ru_stime) / wall,
            "period": self.map.period, "trigger": self.map.trigger,
            "step_time": percentiles(self.step_times), "wake_jitter": percentiles(self.jitters),
        }
        try:
            self.stats_path.parent.mkdir(parents=True, exist_ok=True)
            self.stats_path.write_text(json.dumps(stats, indent=1) + "\n", encoding="utf-8")
        except OSError as e:
            print(f"node {self.name}: cannot write {self.stats_path}: {e}", file=sys.stderr)



def run_node(map_path: Path, url: str | None, overrides: list[str], name: str | None,
             stats: Path | None, realtime: bool = False) -> int:
    from orchestrator.lcm.map_file import load_map

    node_map = load_map(map_path, overrides, name)
    return Node(node_map, resolve_url(url), stats, realtime).run()

