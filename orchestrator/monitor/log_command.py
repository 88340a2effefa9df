"""`dany log -o FILE`: record LCM traffic into an LCM event log, with lcm-logger's useful options
(orchestrator/monitor/logger.py). Nothing heavy at import time: the CLI imports this module to
build its parser."""

from __future__ import annotations

import argparse
from pathlib import Path

from orchestrator.arguments import POSITIVE, integer, number


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("-o", "--output", type=Path, required=True, metavar="FILE",
                   help="the log file (with --increment FILE.00, FILE.01, ...; with --rotate FILE.0, FILE.1, ...)")
    p.add_argument("--url", default=None,
                   help="LCM URL (default: $LCM_DEFAULT_URL, else udpm://239.255.76.67:7667?ttl=0)")
    p.add_argument("-c", "--channel", default=".*", metavar="REGEX",
                   help="log the channels this regular expression matches, whole names (default: .*, all)")
    p.add_argument("-v", "--invert", action="store_true", help="log every channel --channel does not match")
    p.add_argument("--split-mb", type=number(0, 1e6, lo_open=True), default=None, metavar="N",
                   help="start a new file once the current one exceeds N MiB (needs --increment or --rotate)")
    p.add_argument("--rotate", type=integer(1, 10**6), default=None, metavar="K",
                   help="write FILE.0, shifting older files to FILE.1 .. FILE.(K-1); the oldest is deleted")
    p.add_argument("-i", "--increment", action="store_true",
                   help="write FILE.00, FILE.01, ...: the first names that do not exist yet")
    p.add_argument("-f", "--force", action="store_true", help="overwrite FILE if it exists")
    p.add_argument("--duration", type=POSITIVE, default=None, metavar="S", help="stop after S seconds")
    p.add_argument("--queue", type=integer(1, 10**8), default=100_000, metavar="N",
                   help="messages LCM may hold for the logger before it drops some (default 100000)")
    p.add_argument("--realtime", action="store_true",
                   help="SCHED_FIFO, as the nodes run, so that real-time nodes do not starve the logger (needs root "
                        "or CAP_SYS_NICE; falls back with a warning)")
    p.add_argument("-q", "--quiet", action="store_true", help="print nothing but errors")


def run(args: argparse.Namespace) -> int:
    from orchestrator.errors import DanyError
    from orchestrator.lcm.url import resolve_url
    from orchestrator.monitor.logger import LogFiles, Logger, check_options, describe, record

    if args.split_mb is not None and not args.split_mb > 0:
        raise DanyError(f"--split-mb: must be > 0 MiB, got {args.split_mb}")
    check_options(args.channel, args.duration)  # before a file is created
    if args.queue < 1:
        raise DanyError(f"--queue: must be at least 1, got {args.queue}")
    url = resolve_url(args.url)
    files = LogFiles(args.output, args.increment, args.rotate, args.force)
    split = round(args.split_mb * (1 << 20)) if args.split_mb is not None else None
    logger = Logger(files, split)

    def started() -> None:
        if not args.quiet:
            print(f"logging {url} to {logger.writer.path}", flush=True)

    if args.realtime:  # before LCM is opened: its receive thread inherits the policy
        from orchestrator.lcm.realtime import TRIGGERED_PRIORITY, enter_realtime

        enter_realtime(TRIGGERED_PRIORITY)
    recording = record(url, logger, args.channel, args.invert, args.duration, args.queue, started)
    if not args.quiet:
        for line in describe(recording):
            print(line)
    return 0
