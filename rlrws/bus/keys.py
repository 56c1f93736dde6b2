"""Key builders for every key of the architecture table, as suffixes under the run prefix.

Nodes address keys by suffix (`truth/signal`); `full_key` puts the run prefix in front. The
`@clock/` and `node/` keys are control keys of the runtime: they are never counted by the
lockstep barrier.

The lockstep protocol's keys start with a verbatim chunk (`@clock`): Zenoh's wildcards never
match a chunk that begins with `@`, so a subscription to `**` (a recorder, a monitor) gets
the run's data and heartbeats but not the grants and acks, 30 % of a lockstep run's messages.
They are addressed explicitly by the nodes and the coordinator, and `CLOCK_ALL` names them
for whoever wants them too (`rlrws-record --with-clock`).
"""

from __future__ import annotations

import re

TRUTH_SIGNAL = "truth/signal"
TRUTH_VEHICLES = "truth/vehicles"
V2X_AIR = "v2x/air"
OBU_V2X = "obu/v2x"
OBU_GNSS = "obu/gnss"
WARNER_WARNING = "warner/warning"
WARNER_PREDICTION = "warner/prediction"
CLOCK_ROOT = "@clock"
CLOCK_GRANT = f"{CLOCK_ROOT}/grant"
CLOCK_ACK_ALL = f"{CLOCK_ROOT}/ack/*"
CLOCK_ALL = f"{CLOCK_ROOT}/**"
NODE_ROOT = "node"
NODE_PREFIX = f"{NODE_ROOT}/"
NODE_STATUS_ALL = f"{NODE_ROOT}/*/status"
NODE_ALIVE_ALL = f"{NODE_ROOT}/*/alive"
CONTROL_ROOTS = (CLOCK_ROOT, NODE_ROOT)
V2X_KEYS = (V2X_AIR, OBU_V2X, OBU_GNSS)

_CHUNK_RE = re.compile(r"^[A-Za-z0-9_.-]{1,64}$")


def _chunk(what: str, value: str) -> str:
    if not _CHUNK_RE.match(value):
        raise ValueError(f"{what} {value!r} must be 1-64 characters of [A-Za-z0-9_.-]")
    return value


def shadow_warning(warner: str) -> str:
    """`shadow/<warner>/warning`: the warnings of a shadow warner (recorded and scored by the
    rig, shown to nobody)."""
    return f"shadow/{_chunk('warner name', warner)}/warning"


def truth_signal(rsu: str) -> str:
    """`truth/signal/<rsu>`: the controller truth of an extra RSU's intersection (the rig
    computes it from that intersection's plan; `truth/signal` is the rig junction's)."""
    return f"{TRUTH_SIGNAL}/{_chunk('RSU name', rsu)}"


def check_suffix(key: str) -> str:
    """Return a key suffix (chunks of [A-Za-z0-9_.-] joined by /) if valid, else ValueError."""
    for chunk in key.split("/"):
        _chunk("key chunk", chunk)
    return key


def can(channel: str) -> str:
    """`can/<channel>`: one CAN frame per sample (see `rlrws.bus.can_zenoh`)."""
    return f"can/{_chunk('CAN channel', channel)}"


def can_ready(channel: str) -> str:
    """`can/<channel>/@ready`: the opening handshake of the python-can plugin's buses on that
    channel (queries only; `@` keeps it out of every wildcard)."""
    return f"{can(channel)}/@ready"


def node_status(name: str) -> str:
    """`node/<name>/status`: the node's JSON heartbeat."""
    return f"node/{_chunk('node name', name)}/status"


def node_alive(name: str) -> str:
    """`node/<name>/alive`: the node's liveliness token (gone when the process is)."""
    return f"node/{_chunk('node name', name)}/alive"


def clock_grant(name: str) -> str:
    """`@clock/grant/<name>`: grants for that node alone (the pipeline's); `@clock/grant`
    holds the rounds to several nodes at once."""
    return f"{CLOCK_GRANT}/{_chunk('node name', name)}"


def clock_ack(name: str) -> str:
    """`@clock/ack/<name>`: the node's lockstep acknowledgement."""
    return f"{CLOCK_ROOT}/ack/{_chunk('node name', name)}"


def check_name(name: str) -> str:
    """Return a node name if it can be a key chunk, else raise ValueError."""
    return _chunk("node name", name)


def full_key(prefix: str, suffix: str) -> str:
    """The absolute key of `suffix` in the run under `prefix`."""
    return f"{prefix}/{suffix}"


def suffix_of(prefix: str, key: str) -> str:
    """The suffix of an absolute key under `prefix`; ValueError if it is not under it."""
    head = prefix + "/"
    if not key.startswith(head):
        raise ValueError(f"key {key!r} is not under {prefix!r}")
    return key[len(head) :]


def is_control(suffix: str) -> bool:
    """True for the runtime's own keys (grants, acks, heartbeats), never counted by lockstep."""
    return suffix.split("/", 1)[0] in CONTROL_ROOTS
