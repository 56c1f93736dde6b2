"""One config model for every Zenoh session of the project.

Every process of a run talks over loopback only: multicast scouting is off, endpoints are
explicit `tcp/127.0.0.1:PORT` (or `tcp/[::1]:PORT`) and keys live under one prefix per run, so
runs in parallel never meet. The topology is a star: one session (the run's hub,
`python -m rlrws.bus.hub`) listens as a Zenoh *router*; every other session connects to it as a
client. A router forwards between its clients, so no peer ever needs to discover another one,
which is what multicast scouting would otherwise be for.

A client session names its credentials file (`credentials_file`, `rlrws.bus.access`) and
authenticates with it; the hub names its access file (`access_file`: the users' dictionary and
the access-control policy). Neither secret is ever part of the settings or a command line: the
settings hold the files' paths, read when the session opens. A hub without an access file lets
any local process join (bench setups only, `python -m rlrws.bus.hub --no-auth`).
"""

from __future__ import annotations

import json
import re
import socket
import tomllib
from pathlib import Path
from typing import Any, Literal, TypeVar

import zenoh
from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    ValidationError,
    field_validator,
    model_validator,
)

from rlrws.bus.access import (
    Credentials,
    CredentialsError,
    acl_config,
    load_credentials,
    load_hub_access,
)
from rlrws.common.input_errors import validation_message
from rlrws.common.settings_file import SETTINGS_DIR, SettingsPath, StrictNumbers
from rlrws.common.toml_text import loads_toml

DEFAULT_PORT = 7447


def free_port() -> int:
    """A TCP port on 127.0.0.1 that is free right now: a run's or a bench's hub listens on it."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


MAX_PAYLOAD_BYTES = 60_000
"""The largest payload a node sends: the LowLatency transport does not fragment, so a message
with its key and attachment must fit one 65,535-byte batch (the largest here, a MAP or the
truth of a long platoon, is a few kB)."""
CONNECT_RETRY = {"period_init_ms": 20, "period_max_ms": 200, "period_increase_factor": 2}
"""How often a client retries reaching the hub (Zenoh's default: after 1 s, then up to 4 s)."""
M = TypeVar("M", bound=BaseModel)
_ENDPOINT_RE = re.compile(r"^tcp/(?:127\.0\.0\.1|\[::1\]):(\d{1,5})$")
_RUN_ID_RE = re.compile(r"^[A-Za-z0-9_-]{1,64}$")


def check_endpoint(endpoint: str) -> str:
    """Return `endpoint` if it is a loopback TCP endpoint with a port, else raise ValueError."""
    match = _ENDPOINT_RE.match(endpoint)
    if match is None or not 1 <= int(match.group(1)) <= 65535:
        raise ValueError(
            f"endpoint {endpoint!r} is not allowed: use tcp/127.0.0.1:PORT or tcp/[::1]:PORT "
            "with PORT in 1..65535 (the rig talks over loopback only)"
        )
    return endpoint


class BusSettings(StrictNumbers):
    """Where a process's Zenoh session listens or connects, and the run it belongs to."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    run_id: str = Field("default", description="names the run; keys live under rlrws/<run_id>")
    endpoints: list[str] = Field(
        default_factory=lambda: [f"tcp/127.0.0.1:{DEFAULT_PORT}"],
        min_length=1,
        description="listen on these (listen=True) or connect to them",
    )
    listen: bool = Field(False, description="True for the hub session that others connect to")
    mode: Literal["client", "peer", "router"] = Field(
        "client", description="Zenoh mode; the hub is a router, everyone else a client"
    )
    connect_timeout_s: float = Field(
        10.0, gt=0, description="how long a connecting session retries before failing"
    )
    lowlatency: bool = Field(
        True,
        description="Zenoh's LowLatency unicast transport (no batching queue, no QoS "
        "priorities, which nothing here uses; payloads up to MAX_PAYLOAD_BYTES)",
    )
    credentials_file: SettingsPath | None = Field(
        None, description="a client's credentials (rlrws.bus.access); None: unauthenticated"
    )
    access_file: SettingsPath | None = Field(
        None, description="the hub's users and access control; None: anyone may join"
    )

    @field_validator("run_id")
    @classmethod
    def _check_run_id(cls, run_id: str) -> str:
        if not _RUN_ID_RE.match(run_id):
            raise ValueError(f"run_id {run_id!r} must be 1-64 characters of [A-Za-z0-9_-]")
        return run_id

    @field_validator("endpoints")
    @classmethod
    def _check_endpoints(cls, endpoints: list[str]) -> list[str]:
        return [check_endpoint(e) for e in endpoints]

    @model_validator(mode="after")
    def _check_mode(self) -> BusSettings:
        if self.listen and self.mode == "client":
            raise ValueError("a client session cannot listen: use mode='router' for the hub")
        if self.access_file is not None and not self.listen:
            raise ValueError("access_file is the hub's: a connecting session has credentials_file")
        if self.credentials_file is not None and self.listen:
            raise ValueError("credentials_file is a client's: the hub has access_file")
        return self

    @property
    def prefix(self) -> str:
        """The key prefix of the run: `rlrws/<run_id>`."""
        return f"rlrws/{self.run_id}"

    @classmethod
    def hub(cls, run_id: str, port: int = DEFAULT_PORT) -> BusSettings:
        """Settings of the session every other process of the run connects to."""
        return cls(run_id=run_id, endpoints=[f"tcp/127.0.0.1:{port}"], listen=True, mode="router")

    def connecting(
        self, mode: Literal["client", "peer"] = "client", credentials_file: Path | None = None
    ) -> BusSettings:
        """Settings for a session that connects to this one's endpoints (with those
        credentials)."""
        update = {"listen": False, "mode": mode, "access_file": None}
        return self.model_copy(update={**update, "credentials_file": credentials_file})

    def load_credentials(self) -> Credentials | None:
        """The client's credentials (CredentialsError if the file is missing, readable by
        others or malformed); None for an unauthenticated session."""
        if self.credentials_file is None:
            return None
        return load_credentials(self.credentials_file)


def zenoh_config(settings: BusSettings, credentials: Credentials | None = None) -> zenoh.Config:
    """Build the Zenoh config of a session: loopback endpoints only, no multicast, no gossip,
    no shared memory, and (by default) the LowLatency transport: every message is written at
    once instead of going through the batching queue and its task, which costs the hub,
    through which every message of a run passes, a good part of its CPU (single-red in
    lockstep: about 8 % of the wall time, docs/performance.md).

    Gossip is off too: in a star every session learns routes from the router, and gossip would
    only make peers try to connect to one another.

    `credentials` (a client's, from its credentials file) go into Zenoh's user-password
    authentication; a hub with an access file gets its dictionary and access control.
    """
    config = zenoh.Config()
    listen = list(settings.endpoints) if settings.listen else []
    connect = [] if settings.listen else list(settings.endpoints)
    timeout_ms = int(settings.connect_timeout_s * 1000)
    _insert(config, "mode", settings.mode)
    _insert(config, "scouting/multicast/enabled", False)
    _insert(config, "scouting/gossip/enabled", False)
    _insert(config, "scouting/delay", 0)  # nothing to scout for: a router waited 0.5 s in open
    _insert(config, "listen/endpoints", listen)
    _insert(config, "listen/exit_on_failure", True)
    _insert(config, "connect/endpoints", connect)
    if connect:
        _insert(config, "connect/timeout_ms", timeout_ms)
        _insert(config, "connect/exit_on_failure", True)
        # the processes of a run start together with its hub: retry soon, not after Zenoh's
        # default 1 s (the warner would wait for it)
        _insert(config, "connect/retry", CONNECT_RETRY)
    # No shared memory: by default Zenoh puts a message over 3 kB (a prediction, a batch)
    # into a 16 MB segment in /dev/shm that the receivers map, with two watchdog threads per
    # session. Over loopback the copy is cheaper than that (half of a warm run's page faults,
    # 24,000 of them), and a process killed by SIGKILL leaves its segment behind.
    _insert(config, "transport/shared_memory/enabled", False)
    if settings.lowlatency:
        # Zenoh asks for QoS off with it. A session that does not offer it still connects:
        # the transport is agreed when the session is established.
        _insert(config, "transport/unicast/lowlatency", True)
        _insert(config, "transport/unicast/qos/enabled", False)
    if credentials is not None:
        _insert(config, "transport/auth/usrpwd/user", credentials.user)
        _insert(config, "transport/auth/usrpwd/password", credentials.password)
    if settings.access_file is not None:
        hub = load_hub_access(settings.access_file)
        if hub.policy.run_id != settings.run_id:
            raise CredentialsError(
                f"access file {settings.access_file} is for run {hub.policy.run_id!r}, "
                f"not {settings.run_id!r}"
            )
        _insert(config, "transport/auth/usrpwd/dictionary_file", str(hub.dictionary_file))
        _insert(config, "access_control", acl_config(hub.policy))
    check_loopback_only(config)
    return config


def check_loopback_only(config: zenoh.Config) -> None:
    """Raise ValueError unless `config` has multicast scouting off and loopback endpoints only.

    Tests call it on every config the project builds; `zenoh_config` calls it on its result.
    """
    multicast = json.loads(config.get_json("scouting/multicast/enabled"))
    if multicast is not False:
        raise ValueError(f"multicast scouting must be disabled, got {multicast!r}")
    for section in ("listen", "connect"):
        endpoints = json.loads(config.get_json(f"{section}/endpoints"))
        if isinstance(endpoints, dict):  # Zenoh's per-mode defaults were left in place
            raise ValueError(f"{section}/endpoints must be set explicitly, got {endpoints!r}")
        for endpoint in endpoints:
            check_endpoint(endpoint)


def open_session(settings: BusSettings, credentials: Credentials | None = None) -> zenoh.Session:
    """Open a Zenoh session from `settings` (a client authenticating with `credentials`, by
    default those of its credentials file); ConnectionError naming the endpoint if the hub
    cannot be reached or refuses the credentials (Zenoh says only that the connection timed
    out), or naming the file if a credentials or access file is unusable."""
    role = "listen on" if settings.listen else "connect to"
    where = f"{settings.endpoints} ({settings.mode}) for run {settings.run_id}"
    try:
        if credentials is None:
            credentials = settings.load_credentials()
        config = zenoh_config(settings, credentials)
    except CredentialsError as err:
        raise ConnectionError(f"cannot {role} {where}: {err}") from None
    try:
        return zenoh.open(config)
    except zenoh.ZError as err:
        user = f" as {credentials.user!r}" if credentials is not None else " unauthenticated"
        hint = (
            f"{user} (a hub with access control refuses unknown or wrong credentials)"
            if not settings.listen
            else ""
        )
        raise ConnectionError(f"cannot {role} {where}{hint}: {err}") from err


def _insert(config: zenoh.Config, path: str, value: Any) -> None:
    config.insert_json5(path, json.dumps(value))


class SettingsFileError(ValueError):
    """A settings file that is missing, unreadable or does not match its model."""


def load_settings_file(model: type[M], path: str | Path) -> M:
    """Read a settings model from a .json or .toml file; errors name the file and the field.
    Relative `SettingsPath` fields are resolved against the file's folder."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as err:
        raise SettingsFileError(f"cannot read settings file {path}: {err.strerror}") from None
    try:
        raw = loads_toml(text) if path.suffix == ".toml" else json.loads(text)
    except (tomllib.TOMLDecodeError, json.JSONDecodeError) as err:
        raise SettingsFileError(f"settings file {path} is not valid {path.suffix}: {err}") from None
    try:
        return model.model_validate(raw, context={SETTINGS_DIR: path.parent})
    except ValidationError as err:
        raise SettingsFileError(
            f"settings file {path}: {validation_message(err, raw, model)}"
        ) from None
