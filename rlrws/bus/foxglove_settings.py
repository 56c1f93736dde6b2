"""Where a run's live view in Foxglove is served (`rlrws.bus.foxglove_live`), and the error
when it cannot be: light, so that the recorder's settings hold it without the SDK or the
decoders being imported by a recorder that serves nothing."""

from __future__ import annotations

import ipaddress
import socket

from pydantic import ConfigDict, Field, field_validator

from rlrws.common.settings_file import StrictNumbers

DEFAULT_PORT = 8765
"""The port the Foxglove app proposes for a Foxglove WebSocket connection."""


class FoxgloveSettings(StrictNumbers):
    """Where the live view is served."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    host: str = Field(
        "127.0.0.1",
        description="the address the WebSocket server binds: a loopback address only (the "
        "run's data stays on this machine)",
    )
    port: int = Field(
        DEFAULT_PORT,
        ge=0,
        le=65535,
        description="the WebSocket server's TCP port (0: any free one); 8765 is the one the "
        "Foxglove app proposes",
    )

    @field_validator("host")
    @classmethod
    def _loopback(cls, host: str) -> str:
        try:
            loopback = ipaddress.ip_address(host).is_loopback
        except ValueError:
            loopback = False
        if not loopback:
            raise ValueError(
                f"{host!r} is not a loopback address: the live view binds 127.0.0.1 (or "
                "another loopback address) only"
            )
        return host


class LiveViewError(RuntimeError):
    """The live view cannot be served (its port is taken): one line saying where and why."""


def check_free(settings: FoxgloveSettings) -> None:
    """LiveViewError, before anything starts, if the live view's port is taken: bound as the
    SDK's server binds it (SO_REUSEADDR, so only a listener refuses it)."""
    with socket.socket(socket.AF_INET6 if ":" in settings.host else socket.AF_INET) as probe:
        probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            probe.bind((settings.host, settings.port))
        except OSError as err:
            raise LiveViewError(
                f"cannot serve Foxglove on {settings.host}:{settings.port}: {err.strerror}"
            ) from None
