"""`dany spy`, the terminal UI, as a person uses it: in a tmux session of 200 x 50 (a tmux server
of its own), with the test publisher running (tests/spy_publisher.py), keys sent with
`send-keys` and the screen read with `capture-pane -p`. Every wait polls the screen until the
text is there, with a timeout."""

from __future__ import annotations

import os
import re
import shlex
import shutil
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest

from tests.conftest import ROOT
from tests.lcm_helpers import private_url
from tests.spy_publisher import TEST_RATES, UNKNOWN_FINGERPRINT

pytestmark = [
    pytest.mark.usefixtures("lcm_multicast"),
    pytest.mark.skipif(shutil.which("tmux") is None, reason="tmux is not installed"),
]

BRAILLE = re.compile("[\u2801-\u28ff]")
FILTER_BOX = "▊▔▔▔"  # the top edge of the filter's input box


class Screen:
    """A tmux server and session of its own running one command."""

    def __init__(self, command: str, rc_file: Path) -> None:
        self.socket = f"dany-spy-test-{os.getpid()}-{time.monotonic_ns()}"
        self.rc_file = rc_file
        env = {k: v for k, v in os.environ.items() if k != "TMUX"}
        env["TERM"] = "xterm-256color"
        shell = f"cd {shlex.quote(str(ROOT))} && {command}; echo $? > {shlex.quote(str(rc_file))}"
        self.tmux("new-session", "-d", "-x", "200", "-y", "50", "-s", "spy", shell, env=env)

    def tmux(self, *args: str, env: dict[str, str] | None = None) -> str:
        return subprocess.run(["tmux", "-L", self.socket, *args], capture_output=True, text=True, check=True,
                              env=env).stdout

    def text(self) -> str:
        return self.tmux("capture-pane", "-p", "-t", "spy")

    def keys(self, *keys: str, literal: bool = False) -> None:
        self.tmux("send-keys", "-t", "spy", *(["-l"] if literal else []), *keys)
        time.sleep(0.15)

    def wait(self, predicate: Callable[[str], bool | object], what: str, timeout: float = 15.0) -> str:
        deadline = time.monotonic() + timeout
        screen = ""
        while time.monotonic() < deadline:
            screen = self.text()
            if predicate(screen):
                return screen
            time.sleep(0.2)
        raise AssertionError(f"{what}: not on the screen within {timeout} s:\n{screen}")

    def wait_for(self, pattern: str, timeout: float = 15.0) -> str:
        return self.wait(lambda s: re.search(pattern, s, re.M), repr(pattern), timeout)

    def press(self, key: str, predicate: Callable[[str], bool | object], what: str, timeout: float = 20.0) -> str:
        """key, pressed again every 5 s until predicate holds of the screen (for keys whose repeat
        does no more than the first press). Why: an app the host starves reads the Escape and the
        next key at once, and a terminal's ESC followed by a key is that key with Alt; a person
        who sees nothing happen presses again."""
        deadline = time.monotonic() + timeout
        while True:
            self.keys(key)
            try:
                return self.wait(predicate, what, min(5.0, max(0.1, deadline - time.monotonic())))
            except AssertionError:
                if time.monotonic() >= deadline:
                    raise

    def filter(self, regex: str) -> str:
        """/ REGEX Enter, waiting for the input box to open and to close."""
        self.press("/", lambda s: FILTER_BOX in s, "the filter's input box")
        self.keys(regex, literal=True)
        self.wait(lambda s: f"filter /{regex}/" in s, f"the filter /{regex}/ applied")
        self.keys("Enter")
        return self.wait(lambda s: FILTER_BOX not in s, "the filter's input box closed")

    def alive(self) -> bool:
        proc = subprocess.run(["tmux", "-L", self.socket, "has-session", "-t", "spy"], capture_output=True)
        return proc.returncode == 0

    def close(self) -> None:
        subprocess.run(["tmux", "-L", self.socket, "kill-server"], capture_output=True, check=False)


def channel_rows(screen: str) -> dict[str, str]:
    """The channel table's rows by channel (the left panel, above the node table)."""
    rows = {}
    for line in screen.splitlines():
        m = re.match(r"│ ([A-Z][A-Za-z_]+)\s+(.*?)│", line)
        if m and not line.startswith("│ channel"):
            rows[m.group(1)] = m.group(2)
    return rows


def rates(screen: str) -> dict[str, float] | None:
    """The Hz column by channel, if every test channel is there within 10 % of its rate."""
    rows = channel_rows(screen)
    out = {}
    for name, (type_name, hz) in TEST_RATES.items():
        if name not in rows:
            return None
        fields = rows[name].split()
        out[name] = float(fields[3] if type_name is None else fields[2])
        if abs(out[name] - hz) > 0.1 * hz:
            return None
    return out


def chart(screen: str) -> list[str]:
    """The chart's lines with dots in them (the right panels start where the top borders meet)."""
    lines = screen.splitlines()
    split = lines[1].index("╮╭") + 1
    return [line[split:] for line in lines if BRAILLE.search(line[split:])]


@pytest.fixture
def screen(tmp_path: Path) -> Iterator[Screen]:
    url = private_url()
    pub = subprocess.Popen([sys.executable, "-m", "tests.spy_publisher", "--url", url, "--duration", "90"], cwd=ROOT,
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    s = Screen(f"{shlex.quote(sys.executable)} -m orchestrator spy --url {shlex.quote(url)}", tmp_path / "rc")
    try:
        yield s
    finally:
        s.close()
        pub.kill()
        pub.wait()


def test_channels_fields_chart_filter_pause_quit(screen: Screen) -> None:
    # The channel table: every channel with its type and its rate.
    text = screen.wait(lambda s: rates(s) is not None, "every channel at its rate", 20)
    rows = channel_rows(text)
    for name, (type_name, _) in TEST_RATES.items():
        if type_name is None:
            assert rows[name].split()[:2] == ["?", UNKNOWN_FINGERPRINT.hex()]
        else:
            assert rows[name].split()[0] == type_name
    # The node table: both heartbeats, the fault with its reason.
    assert re.search(r"alpha\s+running\s+\d+\s+2\s+0\s+0\s", text)
    assert re.search(r"beta\s+fault\s+\d+\s+5\s+1\s+3\s+[\d.]+\s+input ZMP stale", text)

    # The filter: / opens it, the table shows only what matches; Enter keeps it.
    screen.filter("ZMP")
    text = screen.wait(lambda s: set(channel_rows(s)) == {"ZMP"}, "only ZMP after the filter")
    screen.keys("Enter")  # selects the (only) row: its fields
    text = screen.wait_for(r"ZMP  zmp_t, 107 bytes")
    assert re.search(r"margin = 0\.0123 m\b", text)
    assert re.search(r"world_x = nan m\b", text)
    assert re.search(r"support_x_max = 0\.1 m\b", text)
    assert re.search(r"source = 1 \(SOURCE_VIRTUAL_ROBOT\)", text)
    assert re.search(r"inside = true", text)
    seq = lambda s: int(re.search(r"seq = (\d+)", s).group(1))  # noqa: E731
    first = seq(text)
    assert seq(screen.wait(lambda s: seq(s) > first, "the fields updated live")) > first

    # p on ctrl_y (the 7th line below the root) plots it; the chart moves.
    screen.keys(*["Down"] * 7)
    screen.keys("p")
    text = screen.wait(lambda s: "● ZMP.ctrl_y" in s and len(chart(s)) >= 5, "the chart of ZMP.ctrl_y")
    assert re.search(r"●\s+ctrl_y = ", text)  # marked in the tree
    time.sleep(1.5)
    assert chart(screen.text()) != chart(text), "the chart did not change"

    # A second field of another channel on the same chart. Escape: back to the channels; / then
    # Escape removes the filter.
    screen.keys("Escape")
    screen.press("/", lambda s: FILTER_BOX in s, "the filter's input box")
    screen.press("Escape", lambda s: FILTER_BOX not in s, "the filter's input box closed")
    text = screen.wait(lambda s: set(TEST_RATES) <= set(channel_rows(s)), "every channel again")
    assert "filter /" not in text
    screen.filter("GAIT")
    screen.keys("Enter")
    text = screen.wait_for(r"GAIT_STATE  gait_state_t")
    assert re.search(r"left_target \[m\], 3 elements", text)
    assert re.search(r"\[2\] Z = -0\.25 m", text)
    assert re.search(r"phase = 1 \(PHASE_LEFT_SUPPORT\)", text)
    screen.keys(*["Down"] * 8)  # zmp_ref_y
    screen.keys("p")
    text = screen.wait(lambda s: "● GAIT_STATE.zmp_ref_y" in s and "● ZMP.ctrl_y" in s, "two series on the chart")

    # space pauses the view: nothing moves; space again resumes.
    screen.keys("Space")
    paused = screen.wait_for(r"PAUSED")
    time.sleep(1.0)
    assert channel_rows(screen.text()) == channel_rows(paused)
    screen.keys("Space")
    screen.wait(lambda s: "PAUSED" not in s and channel_rows(s) != channel_rows(paused), "the view running again")

    # q quits, exit code 0.
    screen.keys("q")
    deadline = time.monotonic() + 10
    while screen.alive() and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not screen.alive()
    assert screen.rc_file.read_text().strip() == "0"


def test_unknown_channel_shows_its_fingerprint(screen: Screen) -> None:
    screen.wait(lambda s: "MYSTERY" in channel_rows(s), "the MYSTERY channel")
    screen.filter("MYST")
    screen.keys("Enter")
    text = screen.wait_for(r"MYSTERY  unknown type, fingerprint deadbeef00112233, 32 bytes")
    assert "first bytes: de ad be ef 00 11 22 33 00 01 02" in text
    screen.keys("p")  # nothing numeric to plot: a notice, no crash
    screen.wait_for(r"select a numeric field")
    screen.keys("q")
