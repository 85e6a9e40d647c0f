"""The TCP sockets this process listens on, read from the kernel (`/proc`), and the check
that the browser viewer's server listens where it was asked to and nowhere else.

Asked of the kernel, not of the server object: whatever serves the page (this package's
server, or a library's that an upgrade changes), a socket bound elsewhere shows here.
"""

from __future__ import annotations

import os
import socket
import sys
from pathlib import Path

from sim.errors import ServeError

LISTEN = "0A"  # the state column of /proc/net/tcp for a listening socket
TABLES = (("/proc/self/net/tcp", socket.AF_INET), ("/proc/self/net/tcp6", socket.AF_INET6))


def listening() -> list[tuple[str, int]]:
    """(address, port) of every TCP socket this process listens on.

    Raises:
        ServeError: The system has no /proc to ask (not Linux).
    """
    fds = Path("/proc/self/fd")
    if not fds.is_dir():
        raise ServeError(
            "cannot list this process's sockets (no /proc/self/fd); allowed: Linux, where "
            "the viewer checks that it listens only where it was asked to"
        )
    inodes = set()
    for fd in os.listdir(fds):
        try:
            target = os.readlink(fds / fd)
        except OSError:  # closed since the listing
            continue
        if target.startswith("socket:["):
            inodes.add(target[len("socket:[") : -1])
    found = []
    for table, family in TABLES:
        path = Path(table)
        if not path.exists():  # a kernel without IPv6
            continue
        for line in path.read_text().splitlines()[1:]:
            columns = line.split()
            local, state, inode = columns[1], columns[3], columns[9]
            if state == LISTEN and inode in inodes:
                address, port = local.split(":")
                found.append((_address(address, family), int(port, 16)))
    return found


def check_listening(address: str, port: int) -> None:
    """That this process listens on (address, port) and on nothing else.

    Raises:
        ServeError: It listens elsewhere too, or not there.
    """
    sockets = listening()
    asked = (socket.inet_ntop(*_packed(address)), port)
    others = [s for s in sockets if s != asked]
    if others or asked not in sockets:
        where = ", ".join(f"{a}:{p}" for a, p in sockets) or "nowhere"
        raise ServeError(
            f"the viewer asked to listen on {asked[0]}:{port} only, but this process "
            f"listens on {where}; refusing to serve"
        )


def _address(hexed: str, family: int) -> str:
    """An address of /proc/net/tcp{,6}: 32-bit words in the host's byte order."""
    raw = bytes.fromhex(hexed)
    if sys.byteorder == "little":
        raw = b"".join(raw[i : i + 4][::-1] for i in range(0, len(raw), 4))
    return socket.inet_ntop(family, raw)


def _packed(address: str) -> tuple[int, bytes]:
    """(family, packed) of a numeric address."""
    for family in (socket.AF_INET, socket.AF_INET6):
        try:
            return family, socket.inet_pton(family, address)
        except OSError:
            continue
    raise ServeError(f"not a numeric address: {address!r}")
