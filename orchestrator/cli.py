"""The `dany` command: run scenarios, inspect FMUs, plot results."""

from __future__ import annotations

import argparse
import os
import signal
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, NoReturn

from orchestrator import __version__
from orchestrator.arguments import POSITIVE, integer, number
from orchestrator.errors import DanyError
from orchestrator.stop_signals import BATCH_COMMANDS, checkpoint, deliver, handle_sigterm, reason_of

if TYPE_CHECKING:  # heavy modules, imported by the commands that use them
    from orchestrator.fmu import LogHandler
    from orchestrator.progress import ProgressBar
    from orchestrator.scenario import Scenario
    from orchestrator.system import System

# Monitoring, logs and replay (orchestrator/monitor/<name>_command.py: add_arguments, run).
MONITOR_COMMANDS = {
    "spy": "watch LCM traffic live: channels, rates, decoded fields, plots, nodes",
    "log": "record LCM traffic to an LCM event log",
    "replay": "publish an LCM event log again",
    "export": "convert an LCM event log to CSV files or MCAP",
}


EXIT_CODES = """exit codes:
  0    success
  1    an internal error (a bug: please report it)
  2    bad input: a usage error, or a scenario, robot, CSV or FMU file that is invalid
  3    an FMU failed (the complete rows so far are in the partial result file)
  124  the --timeout expired (rows so far kept)
  130  interrupted with Ctrl-C (rows so far kept)
  143  terminated by SIGTERM (rows so far kept)"""
RUN_EXIT_CODES = EXIT_CODES
VALIDATE_EXIT_CODES = EXIT_CODES.split("\n  124")[0]
RUN_EXAMPLES = """examples:
  dany run scenarios/walk.toml                        results/walk.csv
  dany run scenarios/walk_balance.toml --set gait.step_period=1.0 --set fuzzy.Ge=30
  dany run scenarios/walk.toml --stop 2 --step 0.002 -o /tmp/short.csv
  dany run scenarios/walk.toml --output-interval 0.01 --timeout 60
  dany run scenarios/walk_balance.toml --fmu-log fuzzy --fmu-log gait:logStatusWarning
  dany run scenarios/walk_balance.toml --lcm --realtime     (watch it with `dany spy`)"""
VALIDATE_EXAMPLES = """examples:
  dany validate scenarios/walk_balance.toml
  dany validate my_scenario.toml --set gait.steps=20 --stop 30"""


def _epilog(examples: str, codes: str) -> str:
    return f"{examples}\n\n{codes}"


class _Parser(argparse.ArgumentParser):
    """Usage errors as one line, like every other error."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"error: {message} (see '{self.prog} --help')\n")


def _parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="dany", description="Co-simulation and hardware-runtime toolkit for the Dany walker biped.")
    parser.add_argument("--version", action="version", version=f"dany {__version__}")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND", parser_class=_Parser)

    run = commands.add_parser("run", help="run a co-simulation scenario", description=(
        "Run a scenario (a TOML file, see docs/scenarios.md) and write its results as CSV: DIR/<scenario>.csv "
        "(written as <scenario>.partial.csv while it runs, renamed when the run succeeds; a failed or stopped run "
        "leaves its complete rows in the partial file)."),
        epilog=_epilog(RUN_EXAMPLES, RUN_EXIT_CODES), formatter_class=argparse.RawDescriptionHelpFormatter)
    _scenario_arguments(run)
    run.add_argument("-o", "--output", type=Path, default=Path("results"), metavar="DIR|FILE.csv",
                     help="directory for <scenario>.csv, or the result file itself when it ends in .csv "
                          "(default: results)")
    run.add_argument("--output-file", type=Path, default=None, metavar="FILE.csv",
                     help="the result file (over -o)")
    run.add_argument("--timeout", type=POSITIVE, default=None, metavar="SECONDS",
                     help="stop the run after SECONDS of wall-clock time (exit 124, rows so far kept)")
    run.add_argument("--fmu-log", action="append", default=[], metavar="NAME[:CATEGORIES]",
                     help="the FMU's debug log on stderr: all its log categories, or the comma-separated ones "
                          "given (see `dany info FMU`); repeatable")
    run.add_argument("--progress", action="store_true",
                     help="show a progress bar on stderr (the default when stderr is a terminal)")
    run.add_argument("--lcm", nargs="?", const="", default=None, metavar="URL",
                     help="publish the scenario's [[publish]] messages on LCM as it runs (default URL: "
                          "$LCM_DEFAULT_URL, else udpm://239.255.76.67:7667?ttl=0)")
    run.add_argument("--realtime", nargs="?", type=POSITIVE, const=1.0, default=None, metavar="FACTOR",
                     help="with --lcm: pace the run at FACTOR times real time (default 1)")
    run.add_argument("--mcap", type=Path, default=None, metavar="FILE.mcap",
                     help="also write the results as MCAP (for Foxglove)")

    validate = commands.add_parser(
        "validate", help="check a scenario without running it",
        description="Load and resolve a scenario like `dany run`, instantiate and initialise every FMU with its "
                    "parameters, check the inputs, the record and report tables and the [[publish]] tables; then "
                    "stop before the first step. Writes nothing.",
        epilog=_epilog(VALIDATE_EXAMPLES, VALIDATE_EXIT_CODES), formatter_class=argparse.RawDescriptionHelpFormatter)
    _scenario_arguments(validate)

    info = commands.add_parser("info", help="list an FMU's variables",
                               description="List the variables of an FMU with their causality, type, unit, "
                                           "start value and description.")
    info.add_argument("fmu", type=Path, metavar="FMU")

    plot = commands.add_parser("plot", help="plot a result CSV", description="Plot a result CSV into images.")
    plot.add_argument("csv", type=Path, metavar="RESULT.csv")
    plot.add_argument("-o", "--output", type=Path, default=None, metavar="DIR",
                      help="directory for the images (default: the CSV's directory)")
    plot.add_argument("--signals", default=None, metavar="PATTERN[,PATTERN]",
                      help="plot just these signals (glob patterns such as 'fuzzy.*'), one panel per FMU")

    animate = commands.add_parser("animate", help="animate a result CSV as a GIF",
                                  description="Draw the robot's stick figure (side and front view) over the run.")
    animate.add_argument("csv", type=Path, metavar="RESULT.csv")
    animate.add_argument("-o", "--output", type=Path, default=None, metavar="FILE.gif",
                         help="the GIF to write (default: next to the CSV, <name>.gif)")
    animate.add_argument("--fps", type=number(0, 1000, lo_open=True), default=20.0,
                         help="frames per second (default 20)")
    animate.add_argument("--speed", type=number(0, 1e6, lo_open=True), default=1.0,
                         help="playback speed, 2 = twice real time (default 1)")
    node = commands.add_parser("node", help="run one FMU as a real-time LCM node", description=(
        "Run the FMU of a map file (docs/lcm.md) as an LCM process: subscribed messages feed its inputs, "
        "its outputs are published as typed messages, heartbeats on HEARTBEAT_<name>."))
    node.add_argument("map", type=Path, metavar="MAP.toml")
    node.add_argument("--url", default=None, help="LCM URL (default: $LCM_DEFAULT_URL, else LCM's default)")
    node.add_argument("--name", default=None, help="node name (default: the map file's node.name)")
    node.add_argument("--set", action="append", default=[], metavar="FMU.VAR=VALUE",
                      help="set a parameter or start value, over the map file's (repeatable)")
    node.add_argument("--stats", type=Path, default=None, metavar="FILE.json",
                      help="write timing statistics (step time, wake-up jitter, CPU share) at exit")
    node.add_argument("--realtime", action="store_true",
                      help="SCHED_FIFO and a zero wake-up latency request (needs root or CAP_SYS_NICE; "
                           "falls back with a warning)")

    servo_io = commands.add_parser("servo-io", help="joint commands from LCM to a serial servo controller",
                                   description="Write the pulses of joint_command_t messages to an SSC-32 or a "
                                               "Pololu Maestro (docs/hardware.md), with limits, rate limit, "
                                               "watchdog and e-stop.")
    _hardware_arguments(servo_io)
    zmp = commands.add_parser("zmp-sensor", help="the foot-sensor board to foot_force_t and zmp_t",
                              description="Read the foot-sensor board's frames from a serial port and publish the "
                                          "foot forces and the ZMP (docs/hardware.md); or calibrate the sensors.")
    _hardware_arguments(zmp)
    zmp.add_argument("--tare", action="store_true", help="calibrate the offsets (the robot lifted, no load)")
    zmp.add_argument("--gain", default=None, metavar="SENSOR=MASS",
                     help="calibrate one sensor's gain with a known weight on it, e.g. left.front_left=200g")
    zmp.add_argument("--seconds", type=number(0, 3600, lo_open=True), default=2.0,
                     help="how long a calibration averages (default 2 s)")
    zmp.add_argument("--write", action="store_true", help="write the calibration into the robot file")
    emulate = commands.add_parser("emulate", help="the robot's servo controller and foot-sensor board on ptys",
                                  description="Play the hardware on pseudo-terminals, with the servo and virtual "
                                              "robot FMUs behind it (docs/hardware.md).")
    from orchestrator.hardware.config import add_emulate_arguments  # argparse only

    add_emulate_arguments(emulate)
    estop = commands.add_parser("estop", help="engage (or release) the e-stop",
                                description="Publish estop_t: the servo driver goes to its safe state until released.")
    estop.add_argument("--release", action="store_true", help="release the e-stop")
    estop.add_argument("--reason", default="operator", help="why (shown by the servo driver)")
    estop.add_argument("--channel", default="ESTOP")
    estop.add_argument("--url", default=None, help="LCM URL (default: $LCM_DEFAULT_URL, else LCM's default)")

    import importlib

    for name, text in MONITOR_COMMANDS.items():  # argparse only: each module imports lcm/textual/mcap when it runs
        sub = commands.add_parser(name, help=text, description=text + " (docs/monitoring.md)")
        importlib.import_module(f"orchestrator.monitor.{name}_command").add_arguments(sub)

    identify = commands.add_parser("identify", help="identify the lateral ZMP dynamics (NARX) from a result CSV",
                                   description="Train NARX networks of the lateral ZMP on recorded data "
                                               "(docs/identification.md); write their weights files and a report.")
    identify.add_argument("data", type=Path, metavar="DATA.csv")
    identify.add_argument("--input", default=None, help="the plant input column (default: gait.balance.M; of an LCM "
                                                                    "log: BALANCE_COMMAND.M; "
                                                                    "the M the gait applies)")
    identify.add_argument("--output", default=None,
                          help="the ZMP column (default: robot.zmp_ctrl.y; of an LCM log: ZMP.ctrl_y)")
    identify.add_argument("--sample-time", type=POSITIVE, default=None, metavar="TS",
                          help="resample to TS s (a whole multiple of the file's step); default: the file's step")
    identify.add_argument("--algorithms", default="lm", metavar="A,B",
                          help="trainers: lm, rp, scg, bfgs, oss (default: lm)")
    identify.add_argument("--heldout", type=Path, default=None, metavar="CSV",
                          help="a walk the free-run NRMSE is measured on (default: the data's test block)")
    identify.add_argument("--hidden", type=integer(1, 10000), default=10, help="hidden neurons (default 10)")
    identify.add_argument("--progress", action="store_true",
                          help="a progress bar per trainer on stderr (the default when stderr is a terminal)")
    identify.add_argument("--install", action="store_true",
                          help="make the selected model the NN plant FMU's shipped default "
                               "(fmus/zmp_plant/resources/zmp_default.weights; then make build)")
    identify.add_argument("--restarts", type=integer(1, 10000), default=8, metavar="N",
                          help="train each algorithm from N initial weights (seeds seed..seed+N-1) and keep the best "
                               "validation free run (default 8)")
    identify.add_argument("--epochs", type=integer(1, 10**7), default=1000, help="maximum epochs (default 1000)")
    identify.add_argument("--split", choices=("blocks", "random"), default="blocks",
                          help="train/validation/test 70/15/15 in time blocks (default) or at random")
    identify.add_argument("--seed", type=integer(0, 2**32 - 1), default=0,
                          help="initial weights and random split (default 0)")
    identify.add_argument("-o", "--output-dir", type=Path, default=Path("models"), metavar="DIR",
                          help="directory for the weights files and the report (default: models)")

    launch = commands.add_parser("launch", help="start and supervise a set of LCM nodes", description=(
        "Start the nodes of a launch file (docs/launch.md) as supervised processes and show their status."))
    from orchestrator.lcm.launch import add_arguments  # argparse only; lcm is imported when it runs

    add_arguments(launch)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    try:  # the parser too: building it imports modules, and a Ctrl-C may land there
        args = _parser().parse_args(argv)
        if args.command in BATCH_COMMANDS:
            handle_sigterm()
            checkpoint()
            if args.command != "run":  # `dany run` takes them where its loop begins
                deliver()
        return _dispatch(args)
    except DanyError as e:
        print(f"error: {printable(str(e))}", file=sys.stderr)
        return e.exit_code
    except KeyboardInterrupt as e:  # Ctrl-C or SIGTERM outside the stepping loop
        reason, code = reason_of(e)
        print(f"error: {reason}", file=sys.stderr)
        return code
    except BrokenPipeError:  # e.g. `dany info X.fmu | head`
        sys.stdout = open(os.devnull, "w")  # noqa: SIM115 (keeps the interpreter from failing at exit)
        return 0


def _dispatch(args: argparse.Namespace) -> int:
    if args.command == "run":
        return _run(args)
    if args.command == "validate":
        return _validate(args)
    if args.command == "info":
        return _info(args)
    if args.command == "animate":
        return _animate(args)
    if args.command == "node":
        return _node(args)
    if args.command == "identify":
        return _identify(args)
    if args.command in ("servo-io", "zmp-sensor", "emulate", "estop"):
        return _hardware(args)
    if args.command in MONITOR_COMMANDS:
        import importlib

        return importlib.import_module(f"orchestrator.monitor.{args.command}_command").run(args)
    if args.command == "launch":
        from orchestrator.lcm.launch import main as launch_main

        return launch_main(args)
    return _plot(args)


def printable(text: str) -> str:
    """text with control characters escaped: a message never writes raw bytes of a file to the terminal."""
    if text.isprintable():
        return text
    return "".join(c if c.isprintable() or c == " " else repr(c)[1:-1] for c in text)


def _hardware_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("config", type=Path, metavar="CONFIG.toml")
    p.add_argument("--url", default=None, help="LCM URL (default: $LCM_DEFAULT_URL, else LCM's default)")
    p.add_argument("--name", default=None, help="process name (default: the file's name key)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a key of the file, e.g. port=/dev/ttyUSB0 (repeatable)")
    p.add_argument("--stats", type=Path, default=None, metavar="FILE.json", help="write statistics at exit")
    p.add_argument("--realtime", action="store_true",
                   help="SCHED_FIFO above the FMU nodes (a driver preempts them) and no deep CPU idle; needs root "
                        "or CAP_SYS_NICE, else it runs on with normal scheduling")


def _hardware(args: argparse.Namespace) -> int:
    # A SIGTERM while still importing (a launcher stopping it at once) is a clean stop too.
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(0))
    from orchestrator.hardware.process import parse_overrides

    if args.command == "emulate":
        from orchestrator.hardware.emulate import Emulator

        return Emulator(args).run()
    if args.command == "estop":
        from orchestrator.hardware.estop import send_estop

        return send_estop(args.url, args.channel, not args.release, args.reason)
    overrides = parse_overrides(args.set, "--set")
    if args.name:
        overrides["name"] = f'"{args.name}"'
    if args.command == "servo-io":
        from orchestrator.hardware.config import load_servo_io
        from orchestrator.hardware.servo_io import ServoIo

        return ServoIo(load_servo_io(args.config, overrides), args.url, args.stats, _driver_priority(args)).run()
    from orchestrator.hardware.config import load_zmp_sensor
    from orchestrator.hardware.zmp_sensor import ZmpSensor, calibrate

    config = load_zmp_sensor(args.config, overrides)
    if args.tare or args.gain:
        if args.tare and args.gain:
            raise DanyError("--tare and --gain: one calibration at a time (tare first, then each gain)")
        return calibrate(config, args)
    return ZmpSensor(config, args.url, args.stats, _driver_priority(args)).run()


def _driver_priority(args: argparse.Namespace) -> int | None:
    from orchestrator.lcm.realtime import DRIVER_PRIORITY

    return DRIVER_PRIORITY if args.realtime else None


def _identify(args: argparse.Namespace) -> int:
    import importlib.util

    if importlib.util.find_spec("torch") is None:
        raise DanyError("dany identify needs torch: .venv/bin/pip install -e '.[identify]' (make test installs it)")
    from orchestrator.identify.run import identify

    algorithms = [a.strip() for a in args.algorithms.split(",") if a.strip()]
    if not algorithms:
        raise DanyError("--algorithms: name at least one of lm, rp, scg, bfgs, oss")
    from orchestrator.identify.from_log import is_event_log

    log = is_event_log(args.data)  # an LCM log of the balance loop (dany log): CHANNEL.FIELD names
    args.input = args.input or ("BALANCE_COMMAND.M" if log else "gait.balance.M")
    args.output = args.output or ("ZMP.ctrl_y" if log else "robot.zmp_ctrl.y")
    trained, report = identify(args.data, args.input, args.output, args.output_dir, algorithms, args.sample_time,
                               args.heldout, args.hidden, args.epochs, args.split, args.seed, restarts=args.restarts,
                               progress=True if args.progress else None)
    for t in trained:
        print(f"{t.name}: {t.result.epochs} epochs ({t.result.stop_reason}), validation MSE {t.mse[1]:.3g}, "
              f"validation free run {t.validation_nrmse:.2%}, free-run NRMSE {t.free_run_nrmse:.2%}, {t.weights}")
    print(f"wrote {report}")
    if args.install:
        from orchestrator.identify.export import install

        target = install(args.output_dir / "narx.weights")
        print(f"installed {args.output_dir / 'narx.weights'} as the NN plant FMU's shipped default: {target} "
              "(`make build` packages it into build/fmus/zmp_plant.fmu)")
    return 0


def _node(args: argparse.Namespace) -> int:
    # A SIGTERM while the node is still importing (a launcher stopping it at once) is a clean stop
    # too; the node installs its own handlers as soon as it runs.
    signal.signal(signal.SIGTERM, signal.default_int_handler)
    try:
        from orchestrator.lcm.node import run_node
    except KeyboardInterrupt:
        return 0
    return run_node(args.map, args.url, args.set, args.name, args.stats, args.realtime)


def _info(args: argparse.Namespace) -> int:
    from orchestrator.info import describe_fmu

    print(describe_fmu(args.fmu))
    return 0


def _plot(args: argparse.Namespace) -> int:
    csv: Path = args.csv
    if not csv.is_file():
        raise DanyError(f"result file not found: {csv}")
    from orchestrator.plots import plot_result

    patterns = [p.strip() for p in args.signals.split(",") if p.strip()] if args.signals is not None else None
    if patterns is not None and not patterns:
        raise DanyError("--signals: give at least one pattern, e.g. 'fuzzy.*'")
    for path in plot_result(csv, args.output if args.output is not None else csv.parent, patterns):
        print(path)
    return 0


def _animate(args: argparse.Namespace) -> int:
    csv: Path = args.csv
    if not csv.is_file():
        raise DanyError(f"result file not found: {csv}")
    from orchestrator.animate import animate_result

    path, frames = animate_result(csv, args.output or csv.with_suffix(".gif"), fps=args.fps, speed=args.speed)
    print(f"{path} ({frames} frames)")
    return 0


def _scenario_arguments(p: argparse.ArgumentParser) -> None:
    """The scenario and what may be changed in it from the command line (run, validate)."""
    p.add_argument("scenario", type=Path, metavar="SCENARIO")
    p.add_argument("--set", action="append", default=[], metavar="FMU.VAR=VALUE",
                   help="set a parameter or start value, over the scenario's (repeatable; the value is read as "
                        "in the TOML file)")
    p.add_argument("--start", type=number(), default=None, metavar="S", help="start time [s], over [simulation]")
    p.add_argument("--stop", type=number(), default=None, metavar="S", help="stop time [s], over [simulation]")
    p.add_argument("--step", type=POSITIVE, default=None, metavar="S",
                   help="base communication step [s], over [simulation]")
    p.add_argument("--output-interval", type=POSITIVE, default=None, metavar="S",
                   help="record a row every S seconds (a whole multiple of the step), over [record] interval")


def _load(args: argparse.Namespace) -> tuple[Scenario, System]:
    from orchestrator.scenario import load_scenario
    from orchestrator.system import build_system, parse_assignment

    scenario = load_scenario(args.scenario)
    checkpoint()
    changes = {"start": args.start, "stop": args.stop, "step": args.step, "interval": args.output_interval}
    overrides = []
    for text in args.set:  # --set simulation.stop=5 is --stop 5
        name, value = parse_assignment(text)
        if name in SIMULATION_KEYS:
            changes[SIMULATION_KEYS[name]] = _toml_number(value, f"--set {text}")
        else:
            overrides.append(text)
    if any(v is not None for v in changes.values()):
        from orchestrator.scenario import with_simulation

        scenario = with_simulation(scenario, **changes)
    system = build_system(scenario, overrides)
    checkpoint()
    for warning in system.warnings:
        print(f"warning: {printable(warning)}", file=sys.stderr)
    return scenario, system


SIMULATION_KEYS = {"simulation.start": "start", "simulation.stop": "stop", "simulation.step": "step",
                   "record.interval": "interval"}


def _toml_number(text: str, where: str) -> float:
    """A number written as in the scenario file (TOML's rules)."""
    import tomllib

    try:
        value = tomllib.loads(f"v = {text.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        value = None
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise DanyError(f"{where}: expected a number (as in the scenario file), got {text!r}")
    return float(value)


def _debug_logging(system: System, options: list[str]) -> dict[str, list[str]]:
    """--fmu-log NAME[:CAT,CAT]: the log categories to switch on per FMU (all of them when none given)."""
    wanted: dict[str, list[str]] = {}
    for text in options:
        name, _, cats = text.partition(":")
        plan = system.fmus.get(name)
        if plan is None:
            raise DanyError(f"--fmu-log {text}: no FMU '{name}' in the scenario (FMUs: {', '.join(system.fmus)})")
        available = [c.name for c in plan.md.logCategories]
        chosen = [c.strip() for c in cats.split(",") if c.strip()] if cats else available
        for c in chosen:
            if c not in available:
                raise DanyError(f"--fmu-log {text}: FMU '{name}' has no log category '{c}' "
                                f"(it has: {', '.join(available) or 'none'})")
        wanted[name] = wanted.get(name, []) + [c for c in chosen if c not in wanted.get(name, [])]
    return wanted


def _result_path(args: argparse.Namespace, scenario: Scenario) -> Path:
    if args.output_file is not None:
        return args.output_file
    out: Path = args.output
    if out.suffix.lower() == ".csv" and not out.is_dir():
        return out
    return out / f"{scenario.stem}.csv"


def partial_path(path: Path) -> Path:
    """Where a run writes its rows until it succeeds (then renamed to path)."""
    return path.with_name(f"{path.stem}.partial{path.suffix}")


def _on_log(bar: ProgressBar | None) -> LogHandler:
    from orchestrator.fmu import STATUS_NAMES

    def on_log(fmu: str, status: int, category: str, message: str) -> None:
        if bar is not None:
            bar.clear()
        what = STATUS_NAMES[status] if 0 < status < len(STATUS_NAMES) else f"[{category or 'log'}]"
        print(f"FMU '{fmu}' {what}: {printable(message)}", file=sys.stderr)

    return on_log


def _run(args: argparse.Namespace) -> int:
    from orchestrator.stop_signals import cancel_timeout, start_timeout

    if args.timeout is not None:
        start_timeout(args.timeout)
    try:
        return _run_scenario(args)
    finally:
        if args.timeout is not None:
            cancel_timeout()


def _run_scenario(args: argparse.Namespace) -> int:
    from orchestrator.fmu import format_time
    from orchestrator.master import Master
    from orchestrator.progress import ProgressBar
    from orchestrator.report import Reports
    from orchestrator.results import CsvWriter

    if args.realtime is not None and args.lcm is None:
        raise DanyError("--realtime paces the messages of --lcm: give --lcm too")
    scenario, system = _load(args)
    debug = _debug_logging(system, args.fmu_log)
    sim = scenario.simulation
    bar = ProgressBar(sim.start, sim.stop) if args.progress or sys.stderr.isatty() else None
    path = _result_path(args, scenario)
    partial = partial_path(path)
    try:
        writer = CsvWriter(partial, [p.name for p in system.recorded], [p.kind != "Real" for p in system.recorded])
    except OSError as e:
        raise DanyError(f"cannot write {partial}: {e.strerror or e}") from None
    reports = Reports(system.reports, writer.names)
    writer.observers.append(reports.update)
    master = Master(system, writer, on_log=_on_log(bar), progress=bar, debug_logging=debug)
    publisher = None
    try:
        if args.lcm is not None:
            from orchestrator.lcm.sim_publisher import SimPublisher
            from orchestrator.lcm.url import resolve_url

            publisher = SimPublisher(system, resolve_url(args.lcm), args.realtime)
            publisher.attach(master)
        result = master.run()
    except (DanyError, KeyboardInterrupt):
        writer.close()
        if bar is not None:
            bar.clear()
        last = writer.last_time
        if last is not None:
            print(f"partial results up to t={format_time(last)} s: {partial} ({writer.rows} rows)")
        else:
            partial.unlink(missing_ok=True)  # not even the initial row: nothing to keep
        raise
    os.replace(partial, path)
    if bar is not None:
        bar.draw(result.end_time)
        bar.clear()

    simulated = result.end_time - sim.start
    rtf = simulated / result.wall_time if result.wall_time > 0 else float("inf")
    names = ", ".join(system.order)
    print(f"ran {scenario.path}: {len(system.fmus)} FMU{'s' * (len(system.fmus) != 1)} ({names}), "
          f"{sim.algorithm}")
    print(f"  {result.steps} steps of {sim.step:g} s, t = {sim.start:g} .. {result.end_time:g} s, "
          f"wall time {result.wall_time:.3f} s, real-time factor {rtf:.1f}")
    if result.ended_by is not None:
        print(f"  ended early by FMU '{result.ended_by}' at t={format_time(result.end_time)} s")
    warnings = len(system.warnings) + master.log_warnings
    if warnings:
        print(f"  {warnings} warning{'s' * (warnings != 1)} (see stderr)")
    for line in reports.lines():
        print(f"  {line}")
    if publisher is not None:
        print(f"  {publisher.stats.summary(args.realtime)}")
    print(f"  wrote {path} ({result.rows} rows, {len(system.recorded)} signals)")
    if args.mcap is not None:
        from orchestrator.monitor.export import results_to_mcap

        results_to_mcap(path, args.mcap)
        print(f"  wrote {args.mcap}")
    return 0


def _validate(args: argparse.Namespace) -> int:
    from orchestrator.master import Master

    scenario, system = _load(args)
    publishing = ""
    if scenario.publish:
        from orchestrator.lcm.sim_publisher import SimPublisher

        publications = SimPublisher(system, "", None).publications  # checks the tables; lcm is not imported
        publishing = f"; {len(publications)} [[publish]] message{'s' * (len(publications) != 1)} checked"
    master = Master(system, None, on_log=_on_log(None))
    master.run(initialize_only=True)
    sim = scenario.simulation
    every = f"every {scenario.record_every} steps" if scenario.record_every > 1 else "every step"
    print(f"valid: {scenario.path}: {len(system.fmus)} FMU{'s' * (len(system.fmus) != 1)} "
          f"({', '.join(system.order)}), {sim.algorithm}")
    print(f"  {sim.steps} steps of {sim.step:g} s, t = {sim.start:g} .. {sim.stop:g} s; "
          f"{len(system.connections)} connections, {len(system.constants)} constant and "
          f"{sum(len(t.targets) for t in system.tables)} table inputs")
    print(f"  {len(system.recorded)} signals recorded {every}, {len(system.reports)} reports{publishing}")
    print(f"  every FMU instantiated and initialised at t={sim.start:g} s; nothing stepped, nothing written")
    return 0
