"""A UDP address of the field ports, `HOST:PORT`: the warner's V2X listener, rsu-sim's
forward. Loopback is the default everywhere; a field set-up names the interface or the
receiver it needs."""

from __future__ import annotations

import ipaddress

DEFAULT_V2X_PORT = 47900
MAX_DATAGRAM_BYTES = 65507


def parse_udp_address(text: str) -> tuple[str, int]:
    """(host, port) of `HOST:PORT` with an IPv4 or IPv6 (`[::1]:PORT`) address; ValueError
    naming what is wrong."""
    host, sep, port_text = text.rpartition(":")
    host = host.removeprefix("[").removesuffix("]")
    try:
        ipaddress.ip_address(host)
        port = int(port_text)
    except ValueError:
        raise ValueError(
            f"{text!r} is not HOST:PORT with an IP address (e.g. 127.0.0.1:47900)"
        ) from None
    if not sep or not 0 < port < 65536:
        raise ValueError(f"{text!r}: the port must be 1..65535")
    return host, port
