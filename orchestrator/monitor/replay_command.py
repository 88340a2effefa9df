"""`dany replay LOG`: publish an LCM event log again, paced by its timestamps (orchestrator/monitor/replay.py).
Nothing heavy at import time: the CLI imports this module to build its parser."""

from __future__ import annotations

import argparse
from pathlib import Path

from orchestrator.arguments import NON_NEGATIVE


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("log", type=Path, metavar="LOG", help="an LCM event log (dany log, lcm-logger)")
    p.add_argument("--url", default=None,
                   help="LCM URL (default: $LCM_DEFAULT_URL, else udpm://239.255.76.67:7667?ttl=0)")
    p.add_argument("-s", "--speed", type=float, default=1.0, metavar="X",
                   help="playback speed, 2 = twice as fast; 0 or inf: as fast as possible (default 1)")
    p.add_argument("--from", dest="start", type=NON_NEGATIVE, default=None, metavar="S",
                   help="start S seconds after the log's first event")
    p.add_argument("--to", dest="stop", type=NON_NEGATIVE, default=None, metavar="S",
                   help="end S seconds after the log's first event")
    p.add_argument("-c", "--channel", default=None, metavar="REGEX",
                   help="play only the channels this regular expression matches (whole names)")
    p.add_argument("--remap", action="append", default=[], metavar="OLD=NEW",
                   help="publish the log's channel OLD on NEW (repeatable)")
    p.add_argument("--suppress", action="append", default=[], metavar="REGEX",
                   help="do not play the channels this regular expression matches (repeatable)")
    p.add_argument("--loop", action="store_true", help="play the log again and again, until stopped")
    p.add_argument("-q", "--quiet", action="store_true", help="print nothing but errors")


def run(args: argparse.Namespace) -> int:
    import lcm

    from orchestrator.errors import DanyError
    from orchestrator.lcm.launch import open_lcm
    from orchestrator.lcm.realtime import precise_timers
    from orchestrator.lcm.url import resolve_url
    from orchestrator.monitor.replay import check_speed, replay, selection

    select = selection(args.channel, args.suppress, args.remap, args.start, args.stop)
    check_speed(args.speed)
    if not args.log.is_file():
        raise DanyError(f"{args.log}: no such log file")
    url = resolve_url(args.url)
    lc = open_lcm(lcm, url)
    precise_timers()
    if not args.quiet:
        print(f"replaying {args.log} on {url}", flush=True)
    played = replay(args.log, lc.publish, select, args.speed, args.loop)
    if not args.quiet:
        span = f", t = {played.first:.3f} .. {played.last:.3f} s of the log" if played.first is not None else ""
        loops = f", {played.passes} passes" if args.loop else ""
        print(f"published {played.events} events{span}{loops} in {played.seconds:.2f} s")
    if played.error is not None:
        raise played.error
    return 0
