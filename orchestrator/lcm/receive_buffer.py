"""The socket receive buffer of an LCM udpm URL. The kernel's default (net.core.rmem_default,
208 KiB here) holds about 200 datagrams: 50 ms of the balance loop's 4,000 messages/s, 20 ms at
10,000/s. A receiving process that waits longer for a core (a shared or virtual machine steals
tens of ms) loses what does not fit, unseen by LCM. Every process of ours asks for seconds."""

from __future__ import annotations

from pathlib import Path

MAX_BUFFER = 16 << 20  # bytes asked for at most


def with_receive_buffer(url: str) -> str:
    """url with `recv_buf_size` = net.core.rmem_max (the most the kernel grants; at most 16 MiB),
    unless it is no udpm URL or sets the option itself."""
    if not url.startswith("udpm://") or "recv_buf_size=" in url:
        return url
    try:
        size = min(int(Path("/proc/sys/net/core/rmem_max").read_text()), MAX_BUFFER)
    except (OSError, ValueError):
        size = 4 << 20
    return f"{url}{'&' if '?' in url else '?'}recv_buf_size={size}"
