"""The LCM URL a process of ours opens when it is given none (a light module: the spy and the
hardware processes import it without the launch-file loader)."""

from __future__ import annotations

import os

DEFAULT_URL = "udpm://239.255.76.67:7667?ttl=0"  # LCM's own default, loopback only


def resolve_url(url: str | None = None) -> str:
    """--url, else $LCM_DEFAULT_URL, else the loopback group."""
    return url or os.environ.get("LCM_DEFAULT_URL") or DEFAULT_URL
