"""Load a launch file (TOML, docs/launch.md): the LCM nodes `dany launch` starts and supervises.

No `lcm` import here: the file is checked before anything is opened or started."""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from orchestrator.errors import DanyError
from orchestrator.lcm.url import DEFAULT_URL
from orchestrator.scenario import (
    FMU_NAME,
    _describe,
    _Table,
    is_file,
    printable,
    quote,
    read_toml,
    show_number,
    suggestion,
)

POLICIES = ("restart", "stop")
# What a node runs: an FMU through its map file (`dany node`), or a hardware process through its
# configuration file (`dany servo-io`, `dany zmp-sensor`; docs/hardware.md).
KINDS = ("fmu", "servo-io", "zmp-sensor")
CHANNEL = re.compile(r"[A-Za-z0-9_.\-/]+")  # an LCM channel name (map files, hardware files)


@dataclass(frozen=True)
class NodeSpec:
    name: str
    map: Path  # the node's map file, or a hardware node's configuration file (relative to the launch file)
    on_exit: str  # "restart" or "stop"
    max_restarts: int
    set: tuple[str, ...]  # overrides passed as --set: "FMU.VAR=VALUE" (fmu), "KEY=VALUE" (hardware)
    key: str  # where it is in the launch file: "node[i]"
    kind: str = "fmu"  # one of KINDS


@dataclass(frozen=True)
class Launch:
    path: Path
    url: str | None  # [launch] url, None when not given
    status_interval: float  # s between periodic status lines; 0: only on changes
    start_timeout: float  # s a node may take from its start to its first heartbeat
    stop_timeout: float  # s a node may take to exit after SIGTERM before it is killed
    realtime: bool  # the nodes run with `--realtime` (SCHED_FIFO, zero wake-up latency; docs/lcm.md)
    nodes: tuple[NodeSpec, ...]  # in start order

    def names(self) -> list[str]:
        return [n.name for n in self.nodes]

    def select(self, only: list[str]) -> tuple[NodeSpec, ...]:
        """The nodes named in `only`, in the file's order. DanyError for an unknown name."""
        for name in only:
            if name not in self.names():
                raise DanyError(f"--only: no node {quote(name)} in {printable(self.path)}"
                                f"{suggestion(name, self.names())} (nodes: {', '.join(self.names())})")
        return tuple(n for n in self.nodes if n.name in only)


def load_launch(path: str | Path) -> Launch:
    """Read and check a launch file. Raises DanyError with a one-line message."""
    path = Path(path)
    data = read_toml(path, "launch file")

    root = _Table(data, "", path)
    settings = _Table(root.get("launch", dict, {}), "launch", path)
    nodes = root.get("node", list, [])
    root.done()
    url = settings.get("url", str, None)
    status_interval = _non_negative(settings, "status_interval", 1.0)
    start_timeout = _positive(settings, "start_timeout", 20.0)
    stop_timeout = _positive(settings, "stop_timeout", 5.0)
    realtime = settings.get("realtime", bool, False)
    settings.done()
    if url is not None and ("://" not in url or not url.isprintable()):
        raise settings.error("launch.url", f"expected an LCM URL like '{DEFAULT_URL}', got {quote(url)}")

    if not nodes:
        raise root.error("node", "no nodes: add a [[node]] table with a name and a map")
    specs: list[NodeSpec] = []
    for i, item in enumerate(nodes):
        spec = _node(i, item, path)
        for other in specs:
            if other.name == spec.name:
                raise root.error(f"{spec.key}.name", f"node {quote(spec.name)} is already defined in {other.key}")
        specs.append(spec)
    return Launch(path, url, status_interval, start_timeout, stop_timeout, realtime, tuple(specs))


def _positive(t: _Table, name: str, default: float) -> float:
    value = t.get(name, float, default)
    if value <= 0:
        raise t.error(t.where(name), f"must be a positive number of seconds, got {value:g}")
    return value


def _non_negative(t: _Table, name: str, default: float) -> float:
    value = t.get(name, float, default)
    if value < 0:
        raise t.error(t.where(name), f"must be 0 (only on changes) or a positive number of seconds, got {value:g}")
    return value


def _node(i: int, data: Any, path: Path) -> NodeSpec:
    key = f"node[{i}]"
    if not isinstance(data, dict):
        raise DanyError(f"{printable(path)}: {key}: expected a table ([[node]]), got {_describe(data)}")
    t = _Table(data, key, path)
    name = t.get("name", str)
    map_path = t.path("map")
    on_exit = t.get("on_exit", str, "stop")
    max_restarts = t.get("max_restarts", int, 3)
    overrides = t.get("set", list, [])
    kind = t.get("kind", str, "fmu")
    t.done()
    if kind not in KINDS:
        raise t.error(f"{key}.kind", f"unknown kind {quote(kind)}{suggestion(kind, KINDS)} "
                                     f"(expected one of: {', '.join(KINDS)})")
    # The name is part of the channel HEARTBEAT_<name> and of the file <name>.json
    if not FMU_NAME.fullmatch(name):
        raise t.error(f"{key}.name", f"expected letters, digits, '_' or '-' (a channel and file name), "
                                     f"got {quote(name)}")
    if not is_file(map_path):
        what = "map file" if kind == "fmu" else f"{kind} file"
        raise t.error(f"{key}.map", f"{what} not found: {printable(map_path)}")
    if on_exit not in POLICIES:
        raise t.error(f"{key}.on_exit", f"unknown policy {quote(on_exit)}{suggestion(on_exit, POLICIES)} "
                                        f"(expected one of: {', '.join(POLICIES)})")
    if max_restarts < 0:
        raise t.error(f"{key}.max_restarts", f"must be 0 or more, got {show_number(max_restarts)}")
    for j, item in enumerate(overrides):
        variable, eq, _ = item.partition("=") if isinstance(item, str) else ("", "", "")
        if isinstance(item, str) and not item.isprintable():  # one command-line argument (no NUL), one line
            raise t.error(f"{key}.set[{j}]", f"expected one line of text, got {quote(item)} (control characters)")
        if kind != "fmu":
            if not eq or not variable.strip():
                raise t.error(f"{key}.set[{j}]", f"expected 'KEY=VALUE', got {_describe(item)}")
        elif not eq or "." not in variable.strip(".") or not variable.strip():
            raise t.error(f"{key}.set[{j}]", f"expected 'FMU.VAR=VALUE', got {_describe(item)}")
    return NodeSpec(name, map_path, on_exit, max_restarts, tuple(overrides), key, kind)
