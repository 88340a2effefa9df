"""A scenario resolved against its FMUs' model descriptions: every name checked, every
connection type- and unit-checked, start values collected, the stepping order fixed."""

from __future__ import annotations

import fnmatch
import re
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path

from fmpy.model_description import ModelDescription, ModelVariable

from orchestrator.errors import DanyError
from orchestrator.fmu import KINDS, kind_of, parse_value, read_model, settable, unit_of
from orchestrator.inputs import CsvTable, load_csv_table
from orchestrator.report import ResolvedReport
from orchestrator.report import resolve as resolve_reports
from orchestrator.scenario import (
    Connection,
    ConstantInput,
    FmuSpec,
    Scenario,
    Simulation,
    TableInput,
    quote_key,
    suggestion,
)

Value = float | int | bool | str
ErrorFactory = Callable[[str, str], DanyError]


@dataclass(frozen=True)
class Port:
    """One variable of one FMU."""

    fmu: str
    var: ModelVariable

    @property
    def name(self) -> str:
        return f"{self.fmu}.{self.var.name}"

    @property
    def kind(self) -> str:
        return kind_of(self.var)


@dataclass
class FmuPlan:
    spec: FmuSpec
    md: ModelDescription
    variables: dict[str, ModelVariable]
    start_values: dict[str, tuple[ModelVariable, Value]] = field(default_factory=dict)  # set before init

    @property
    def name(self) -> str:
        return self.spec.name


@dataclass
class TableSource:
    table: CsvTable
    targets: list[Port]  # one per table column
    key: str


@dataclass
class System:
    scenario: Scenario
    fmus: dict[str, FmuPlan]  # in listing order
    order: list[str]  # stepping order (Gauss-Seidel; Jacobi steps them all from the same values)
    connections: list[tuple[Port, Port]]
    constants: list[tuple[Port, Value]]
    tables: list[TableSource]
    recorded: list[Port]
    warnings: list[str]
    reports: list[ResolvedReport] = field(default_factory=list)


def parse_assignment(text: str) -> tuple[str, str]:
    """'fmu.var=value' -> ('fmu.var', 'value')."""
    name, sep, value = text.partition("=")
    name = name.strip()
    if not sep or "." not in name or name.startswith(".") or name.endswith(".") or not value.strip():
        raise DanyError(f"--set {text}: expected FMU.VARIABLE=VALUE")
    return name, value


def build_system(scenario: Scenario, overrides: Iterable[str] = ()) -> System:
    """Resolve and check a scenario; `overrides` are command-line 'fmu.var=value' settings that
    take precedence over the scenario's values. Raises DanyError with a one-line message."""
    return _Builder(scenario).build(list(overrides))


def resolve_fmu(path: Path, spec: FmuSpec, overrides: Iterable[str] = ()) -> FmuPlan:
    """One FMU outside a scenario (an LCM node's): its model description and start values from the
    robot file, the parameters and the 'fmu.var=value' overrides, by the same rules as a
    scenario's FMUs. Errors name `path` and the spec's key."""
    scenario = Scenario(path, Simulation(0.0, 1.0, 1.0, "gauss-seidel", None), {spec.name: spec})
    builder = _Builder(scenario)
    plan = builder.fmus[spec.name] = builder._load_fmu(spec)
    builder._parameters(plan)
    for text in overrides:
        builder._override(text, [])
    return plan


class _Builder:
    def __init__(self, scenario: Scenario) -> None:
        self.scenario = scenario
        self.error: ErrorFactory = scenario.error
        self.fmus: dict[str, FmuPlan] = {}
        self.sources: dict[str, str] = {}  # driven input "fmu.var" -> the key that drives it
        self.warnings: list[str] = []

    def build(self, overrides: list[str]) -> System:
        sc = self.scenario
        for spec in sc.fmus.values():
            self.fmus[spec.name] = self._load_fmu(spec)

        connections = [self._connection(src, dst, c.key) for c in sc.connections for src, dst in self._expand(c)]
        constants: list[tuple[Port, Value]] = []
        tables: list[TableSource] = []
        for item in sc.inputs:
            if isinstance(item, ConstantInput):
                constants.append(self._constant(item))
            else:
                tables.append(self._table(item))
        for plan in self.fmus.values():
            self._parameters(plan)
        for text in overrides:
            self._override(text, constants)

        self._warn_unconnected()
        recorded = self._record(sc.record)
        reports = self._reports(recorded)
        order = list(sc.simulation.order) if sc.simulation.order else self._dependency_order(connections)
        return System(sc, self.fmus, order, connections, constants, tables, recorded, self.warnings, reports)

    # --- FMUs and their start values ----------------------------------------------------------

    def _load_fmu(self, spec: FmuSpec) -> FmuPlan:
        if not spec.path.is_file():
            hint = " (run `make build` first)" if "build" in spec.path.resolve().parts else ""
            raise self.error(f"{spec.key}.path", f"FMU file not found: {spec.path}{hint}")
        try:
            md = read_model(spec.path)
        except DanyError as e:
            raise self.error(f"{spec.key}.path", str(e)) from None
        plan = FmuPlan(spec, md, {v.name: v for v in md.modelVariables})
        steps = self.scenario.simulation.steps
        if steps % spec.decimation and not md.coSimulation.canHandleVariableCommunicationStepSize:
            raise self.error(f"{spec.key}.decimation", f"the {steps} steps are not a multiple of {spec.decimation}, "
                                                       "and the FMU cannot take a shorter last step")
        if spec.robot is not None:
            self._robot_parameters(plan, spec.robot)
        return plan

    def _robot_parameters(self, plan: FmuPlan, path: Path) -> None:
        key = f"{plan.spec.key}.robot"
        if not path.is_file():
            raise self.error(key, f"robot file not found: {path}")
        from orchestrator.robot import load_robot

        values = load_robot(path).fmu_parameters()
        missing = []
        for v in plan.variables.values():
            if not v.name.startswith(("robot.", "servo.")) or not settable(v) or v.causality == "input":
                continue
            if v.name not in values:
                missing.append(v.name)
                continue
            value = values[v.name]
            if v.type == "Integer" and float(value).is_integer():
                value = int(value)
            try:
                plan.start_values[v.name] = (v, parse_value(v, value))
            except ValueError as e:
                raise self.error(key, f"{path}: {e}") from None
        if missing:
            self.warnings.append(f"{self.scenario.path}: {key}: the robot file has no value for "
                                 f"{', '.join(missing)} (they keep their start values)")

    def _parameters(self, plan: FmuPlan) -> None:
        for name, value in plan.spec.parameters.items():
            key = f"{plan.spec.key}.parameters.{quote_key(name)}"
            v = self._variable(plan, name, key)
            port = Port(plan.name, v)
            if not settable(v):
                raise self.error(key, f"'{port.name}' cannot be set: it is {_role(v)}")
            if port.name in self.sources:
                raise self.error(key, f"'{port.name}' already has a source: {self.sources[port.name]}")
            try:
                plan.start_values[name] = (v, parse_value(v, value))
            except ValueError as e:
                raise self.error(key, str(e)) from None
            if v.causality == "input":
                self.sources[port.name] = key

    def _override(self, text: str, constants: list[tuple[Port, Value]]) -> None:
        """--set FMU.VAR=VALUE: a start value, or the new value of a constant input."""
        name, value = parse_assignment(text)

        def error(_: str, message: str) -> DanyError:
            return DanyError(f"--set {text}: {message}")

        port = self._resolve(name, "--set", error)
        if not settable(port.var):
            raise error("", f"'{name}' cannot be set: it is {_role(port.var)}")
        try:
            parsed = parse_value(port.var, value)
        except ValueError as e:
            raise error("", str(e)) from None
        for i, (p, _) in enumerate(constants):
            if p.name == name:
                constants[i] = (p, parsed)
                return
        source = self.sources.get(name)
        plan = self.fmus[port.fmu]
        if source is not None and source != "--set" and not source.startswith(plan.spec.key):
            raise error("", f"'{name}' is driven by {source}; --set cannot override it")
        plan.start_values[port.var.name] = (port.var, parsed)
        if port.var.causality == "input":
            self.sources[name] = "--set"

    # --- names --------------------------------------------------------------------------------

    def _variable(self, plan: FmuPlan, name: str, key: str) -> ModelVariable:
        v = plan.variables.get(name)
        if v is None:
            ref = f"{plan.name}.{name}"
            raise self.error(key, f"unknown variable '{ref}'"
                                  f"{suggestion(ref, [f'{plan.name}.{n}' for n in plan.variables])}")
        return v

    def _resolve(self, ref: str, key: str, error: ErrorFactory | None = None) -> Port:
        error = error or self.error
        fmu, _, name = ref.partition(".")
        plan = self.fmus.get(fmu)
        if plan is None:
            raise error(key, f"unknown FMU '{fmu}' in '{ref}'{suggestion(fmu, self.fmus)}")
        v = plan.variables.get(name)
        if v is None:
            raise error(key, f"unknown variable '{ref}'{suggestion(ref, [f'{fmu}.{n}' for n in plan.variables])}")
        return Port(fmu, v)

    def _target(self, ref: str, key: str) -> Port:
        """An input that something drives: it must be an input, of a connectable type, with no
        other source."""
        port = self._resolve(ref, key)
        if port.var.causality != "input":
            raise self.error(key, f"'{ref}' is {_role(port.var)}, not an input")
        if port.kind not in KINDS:
            raise self.error(key, f"'{ref}' is a {port.var.type}; only Real, Integer and Boolean can be driven")
        if ref in self.sources:
            raise self.error(key, f"'{ref}' already has a source: {self.sources[ref]}")
        self.sources[ref] = key.split(".", 1)[0]  # "connections[i]" or "inputs[i]"
        return port

    # --- connections and inputs ---------------------------------------------------------------

    def _expand(self, c: Connection) -> list[tuple[str, str]]:
        """One connection, or a pattern with one '*' on each side ("gait.cmd.*" -> "servo.cmd.*"):
        every output matching `from`, connected to `to` with the '*' part substituted."""
        stars = c.source.count("*"), c.target.count("*")
        if stars == (0, 0):
            return [(c.source, c.target)]
        if stars != (1, 1):
            raise self.error(c.key, "a connection pattern needs exactly one '*' in 'from' and one in 'to'")
        fmu = c.source.partition(".")[0]
        plan = self.fmus.get(fmu)
        if plan is None:
            raise self.error(f"{c.key}.from", f"unknown FMU '{fmu}' in '{c.source}'{suggestion(fmu, self.fmus)}")
        pattern = re.compile(re.escape(c.source).replace(r"\*", "(.+)"))
        pairs = [
            (ref, c.target.replace("*", m.group(1)))
            for name, v in plan.variables.items()
            if v.causality == "output" and (m := pattern.fullmatch(ref := f"{fmu}.{name}"))
        ]
        if not pairs:
            raise self.error(f"{c.key}.from", f"the pattern '{c.source}' matches no output of FMU '{fmu}'")
        return pairs

    def _connection(self, source: str, target: str, key: str) -> tuple[Port, Port]:
        src = self._resolve(source, f"{key}.from")
        if src.var.causality != "output":
            raise self.error(f"{key}.from", f"'{source}' is {_role(src.var)}, not an output")
        if src.kind not in KINDS:
            raise self.error(f"{key}.from", f"'{source}' is a {src.var.type}; only Real, Integer and Boolean "
                                            f"can be connected")
        dst = self._target(target, f"{key}.to")
        if src.var.type != dst.var.type:
            raise self.error(key, f"type mismatch: '{source}' is {src.var.type}, '{target}' is {dst.var.type} "
                                  f"(no implicit conversion)")
        su, du = unit_of(src.var), unit_of(dst.var)
        if su != du:
            raise self.error(key, f"unit mismatch: '{source}' is in {_unit(su)}, '{target}' in {_unit(du)}")
        return src, dst

    def _constant(self, item: ConstantInput) -> tuple[Port, Value]:
        port = self._target(item.target, f"{item.key}.to")
        try:
            return port, parse_value(port.var, item.value)
        except ValueError as e:
            raise self.error(f"{item.key}.value", str(e)) from None

    def _table(self, item: TableInput) -> TableSource:
        where = f"{self.scenario.path}: {item.key}.csv"
        table = load_csv_table(item.csv, where)
        for column in item.columns:
            if column not in table.names:
                raise self.error(f"{item.key}.columns.{quote_key(column)}",
                                 f"no column '{column}' in {item.csv.name}{suggestion(column, table.names)}")
        targets = []
        for c, column in enumerate(table.names):
            renamed = column in item.columns
            key = f"{item.key}.columns.{quote_key(column)}" if renamed else f"{item.key}.csv"
            ref = item.columns.get(column, column)
            if not renamed and ("." not in ref or ref.startswith(".")):
                raise self.error(key, f"{item.csv.name}: column '{column}' is not 'FMU.VARIABLE' "
                                      f"(rename it with {item.key}.columns)")
            port = self._target(ref, key)
            if port.kind != "Real":
                self._check_discrete_column(port, table, c, where)
            targets.append(port)
        return TableSource(table, targets, item.key)

    @staticmethod
    def _check_discrete_column(port: Port, table: CsvTable, c: int, where: str) -> None:
        allowed = "0 or 1" if port.var.type == "Boolean" else "a whole number"
        for r, value in enumerate(table.values[:, c]):
            ok = value in (0.0, 1.0) if port.var.type == "Boolean" else float(value).is_integer()
            if not ok:
                raise DanyError(f"{where}: {table.path.name} line {table.lines[r]}: column '{table.names[c]}' "
                                f"drives the {port.var.type} '{port.name}' and needs {allowed}, got {value:g}")

    def _warn_unconnected(self) -> None:
        loose = [f"{plan.name}.{v.name}" for plan in self.fmus.values() for v in plan.variables.values()
                 if v.causality == "input" and f"{plan.name}.{v.name}" not in self.sources
                 and v.name not in plan.start_values]
        if loose:
            self.warnings.append(f"{self.scenario.path}: unconnected inputs keep their start values: "
                                 f"{', '.join(loose)}")

    # --- recording and order ------------------------------------------------------------------

    def _record(self, patterns: tuple[str, ...] | None) -> list[Port]:
        def recordable(v: ModelVariable) -> bool:
            return kind_of(v) in KINDS

        if patterns is None:
            return [Port(p.name, v) for p in self.fmus.values() for v in p.variables.values()
                    if v.causality == "output" and kind_of(v) in KINDS]
        ports: dict[str, Port] = {}
        for i, pattern in enumerate(patterns):
            key = f"record.signals[{i}]"
            # A pattern records signals (inputs, outputs, locals); a parameter only by its exact name.
            wild = any(ch in pattern for ch in "*?[")
            matched = [Port(p.name, v) for p in self.fmus.values() for v in p.variables.values()
                       if recordable(v) and (not wild or v.causality in ("input", "output", "local"))
                       and fnmatch.fnmatchcase(f"{p.name}.{v.name}", pattern)]
            if not matched:
                if not wild:
                    port = self._resolve(pattern, key)
                    raise self.error(key, f"'{pattern}' is a {port.var.type}; only Real, Integer and Boolean "
                                          f"variables can be recorded")
                names = [f"{p.name}.{v.name}" for p in self.fmus.values() for v in p.variables.values()
                         if recordable(v)]
                raise self.error(key, f"pattern '{pattern}' matches no variable{suggestion(pattern, names)}")
            for port in matched:
                ports.setdefault(port.name, port)
        return list(ports.values())

    def _reports(self, recorded: list[Port]) -> list[ResolvedReport]:
        """Resolve the scenario's reports; their signals are recorded too (appended)."""
        ports = {f"{p.name}.{v.name}": Port(p.name, v) for p in self.fmus.values() for v in p.variables.values()
                 if kind_of(v) in KINDS and v.causality in ("input", "output", "local")}
        reports = resolve_reports(self.scenario.reports, list(ports), self.error)
        have = {p.name for p in recorded}
        for r in reports:
            for name in (*r.a, *r.b):
                if name not in have:
                    recorded.append(ports[name])
                    have.add(name)
        return reports

    def _dependency_order(self, connections: list[tuple[Port, Port]]) -> list[str]:
        """Topological order of the connection graph; ties and cycles broken by listing order."""
        before: dict[str, set[str]] = {name: set() for name in self.fmus}
        for src, dst in connections:
            if src.fmu != dst.fmu:
                before[dst.fmu].add(src.fmu)
        order: list[str] = []
        remaining = list(self.fmus)
        while remaining:
            ready = next((n for n in remaining if before[n] <= set(order)), remaining[0])
            order.append(ready)
            remaining.remove(ready)
        return order


def _role(v: ModelVariable) -> str:
    names = {"input": "an input", "output": "an output", "parameter": "a parameter",
             "calculatedParameter": "a calculated parameter", "local": "a local variable",
             "independent": "the independent variable"}
    role = names.get(v.causality, f"a {v.causality} variable")
    if v.variability == "constant":
        role = "a constant"
    return role


def _unit(unit: str | None) -> str:
    return f"[{unit}]" if unit else "no unit"
