"""`dany spy`: the live traffic view (a textual TUI), `--once` (one snapshot as text or JSON, for
scripts and tests) and `--java` (the lcm wheel's lcm-spy with the dany types' jar).

Imported by the CLI while it builds its parser: nothing heavy at module level (no lcm, no textual)."""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
from pathlib import Path

from orchestrator.arguments import POSITIVE, number
from orchestrator.errors import DanyError


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--url", default=None,
                        help="LCM URL (default: $LCM_DEFAULT_URL, else udpm://239.255.76.67:7667?ttl=0)")
    parser.add_argument("--channel", default=".*", metavar="REGEX",
                        help="subscribe only to the channels this LCM regex matches (the whole name; default .*)")
    parser.add_argument("--window", type=number(0, 3600, lo_open=True), default=5.0, metavar="S",
                        help="the live view's statistics window: rate, bandwidth and jitter over the last S "
                             "seconds (default 5)")
    parser.add_argument("--refresh", type=number(0, 50, lo_open=True), default=4.0, metavar="HZ",
                        help="the live view's updates per second (default 4)")
    parser.add_argument("--once", action="store_true",
                        help="listen --after seconds, print one snapshot (with --json: a JSON document) and exit")
    parser.add_argument("--json", action="store_true", help="with --once: print JSON")
    parser.add_argument("--after", type=POSITIVE, default=2.0, metavar="S",
                        help="with --once: seconds to listen (default 2); the statistics cover all of them")
    parser.add_argument("--java", action="store_true",
                        help="start the lcm wheel's lcm-spy (Java) with build/lcm_types/dany_types.jar")


def run(args: argparse.Namespace) -> int:
    from orchestrator.lcm.url import resolve_url

    url = resolve_url(args.url)
    _check_regex(args.channel)
    if args.java:
        if args.once or args.json:
            raise DanyError("--java starts lcm-spy: it takes no --once or --json")
        return run_java(url)
    if args.json and not args.once:
        raise DanyError("--json needs --once (the live view is a terminal UI)")
    if args.once:  # --after, --window and --refresh are range-checked by argparse
        return _once(url, args.channel, args.after, args.json)
    from orchestrator.lcm.types import package
    from orchestrator.monitor.spy_app import SpyApp
    from orchestrator.monitor.traffic import TrafficProcess

    package()  # the generated types are there
    with TrafficProcess(url, args.channel, window=args.window) as traffic:  # its own process: see its doc
        SpyApp(traffic, url, args.refresh).run()
    return 0


def _check_regex(regex: str) -> None:
    import re

    try:
        re.compile(regex)
    except re.error as e:
        raise DanyError(f"--channel: not a regular expression: {regex!r} ({e})") from None


def _once(url: str, channel: str, seconds: float, as_json: bool) -> int:
    import json

    from orchestrator.lcm.types import package
    from orchestrator.monitor.spy_report import snapshot_json, snapshot_text
    from orchestrator.monitor.traffic import listen

    package()  # the generated types are there (a clear error before listening, not after)
    snapshot = listen(url, channel, seconds)
    if as_json:
        json.dump(snapshot_json(snapshot, url, channel), sys.stdout, indent=1, allow_nan=False)
        sys.stdout.write("\n")
    else:
        print(snapshot_text(snapshot))
    return 0


# --- lcm-spy ----------------------------------------------------------------------------------------


def lcm_spy_command(url: str) -> tuple[list[str], dict[str, str]]:
    """The command line and environment that start the lcm wheel's lcm-spy on `url` with the dany
    types' jar on its CLASSPATH; DanyError (one line) for what is missing."""
    from orchestrator.lcm.types import build_dir

    jar = build_dir() / "lcm_types" / "dany_types.jar"
    if not jar.is_file():
        raise DanyError(f"{_shown(jar)} is missing: `make build` makes it when a JDK (javac, jar) is installed")
    if shutil.which("java") is None:
        raise DanyError("lcm-spy needs Java: no `java` on PATH (install a JRE, e.g. `apt-get install default-jre`)")
    if not os.environ.get("DISPLAY"):
        raise DanyError("lcm-spy is a desktop (Swing) program: $DISPLAY is not set (no X display; "
                        "`dany spy` without --java runs in the terminal)")
    script = _lcm_spy_script()
    classpath = os.pathsep.join(p for p in (str(jar), os.environ.get("CLASSPATH", "")) if p)
    env = dict(os.environ, CLASSPATH=classpath)
    return [script, "--lcm-url", url], env


def _lcm_spy_script() -> str:
    """The wheel's lcm-spy shell script (java -cp lcm.jar:jchart2d… lcm.spy.Spy, appending $CLASSPATH)."""
    import lcm

    script = Path(lcm.LCM_BIN_DIR) / "lcm-spy"
    if not script.is_file():
        raise DanyError(f"the lcm wheel has no lcm-spy ({script} not found)")
    return str(script)


def run_java(url: str) -> int:
    command, env = lcm_spy_command(url)
    try:
        return subprocess.call(command, env=env)
    except KeyboardInterrupt:
        return 0
    except OSError as e:
        raise DanyError(f"cannot start lcm-spy: {e}") from None


def _shown(path: Path) -> str:
    try:
        return str(path.relative_to(Path.cwd()))
    except ValueError:
        return str(path)
