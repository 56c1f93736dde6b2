"""Who may do what on a run's bus: credentials per process and the hub's access control.

A run's hub (a Zenoh router) authenticates every client session with Zenoh's user-password
extension (`transport.auth.usrpwd`: a dictionary of `user:password` lines at the hub, one user
and password per client) and enforces Zenoh's `access_control` on what each user's session may
put, subscribe to and declare. A user is a node: its name is the user name, so the hub's rules
per user are rules per process.

The policy is data (`AccessPolicy`: per user, the keys it publishes, the keys it subscribes to,
the liveliness tokens it watches); `acl_config` turns it into Zenoh's config, adding what every
node needs of the runtime's control keys (its own heartbeat, liveliness token and lockstep ack,
the grants). The rig derives the policy from its participant table (`hil.run.participants`).

Receivers also check the envelope's publisher name against the policy (`Writers`): Zenoh does
not tell a subscriber which user published a sample, but the hub lets only the users of
`writers(key)` put on `key`, so a name outside that set is a forgery of an authenticated
process and is dropped. Where one key has several writers (`can/vehicle`: obu-sim and the
warner), a writer can still claim to be the other one (docs/security.md).

`write_run_credentials` makes fresh random passwords for a run and writes them where only the
run's user can read them: a new directory of mode 0700, every file 0600, created with those
modes (never readable in between). Secrets never go on a command line or into a config file:
configs name the credentials file.
"""

from __future__ import annotations

import json
import os
import secrets
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from pydantic import ConfigDict, Field, ValidationError, field_validator

from rlrws.bus import keys
from rlrws.common.settings_file import StrictNumbers

ACCESS_FILE = "access.json"
"""The hub's file in a run's credentials directory: the policy and the dictionary's path."""
DICTIONARY_FILE = "dictionary.txt"
"""Zenoh's user-password dictionary (`user:password` per line), read by the hub only."""
HUB = "hub"
"""The user name no client may take: the hub's own session is the router itself."""

HUB_MODULE = "rlrws.bus.hub"
"""The hub's module (`python -m`), which serves an access table: every authenticated bus's."""


class CredentialsError(ValueError):
    """A credentials or access file that is missing, unreadable, too open or malformed."""


class UserAccess(StrictNumbers):
    """What one user (one node) may do, as key suffixes under the run's prefix: put on
    `publishes`, subscribe to `subscribes`, watch the liveliness tokens of `watches`. Its own
    control keys (heartbeat, liveliness token, lockstep ack, grants) come on top."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    publishes: tuple[str, ...] = ()
    subscribes: tuple[str, ...] = ()
    watches: tuple[str, ...] = ()

    @field_validator("publishes")
    @classmethod
    def _exact(cls, value: tuple[str, ...]) -> tuple[str, ...]:
        for key in value:
            if any(c in key for c in "*$?#"):
                raise ValueError(f"a published key has no wildcards: {key!r}")
        return value


class AccessPolicy(StrictNumbers):
    """A run's access control: for each user, what it may do on `rlrws/<run_id>/...`."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    run_id: str
    users: dict[str, UserAccess]
    clock: str | None = Field(
        None, description="the user whose node grants lockstep time (the rig); None: nobody"
    )

    @field_validator("users")
    @classmethod
    def _names(cls, users: dict[str, UserAccess]) -> dict[str, UserAccess]:
        for name in users:
            keys.check_name(name)
            if name == HUB:
                raise ValueError(f"{HUB!r} is the hub's own name, not a client user")
        return users

    def writers(self) -> dict[str, tuple[str, ...]]:
        """Each data key and the users that may put on it (sorted)."""
        out: dict[str, list[str]] = {}
        for user, access in sorted(self.users.items()):
            for key in access.publishes:
                out.setdefault(key, []).append(user)
        if self.clock is not None:
            out[keys.CLOCK_GRANT] = [self.clock]
        return {key: tuple(users) for key, users in sorted(out.items())}


class Credentials(StrictNumbers):
    """One process's credentials file: its user, its password, and who may write each key
    (for the receiver's check of envelope names)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    user: str
    password: str = Field(min_length=16, repr=False)
    writers: dict[str, tuple[str, ...]]

    def __repr__(self) -> str:  # never print the password
        return f"Credentials(user={self.user!r})"


class Writers:
    """The receiver's check that a message's envelope names a publisher the hub lets put on
    its key. Control keys carry their writer in the key (`node/<name>/...`,
    `@clock/ack/<name>`); grants come from the clock's user; data keys from `writers`."""

    MAX_CACHED = 4096
    """The most (key, publisher) verdicts kept: a run has a few dozen; a flood of made-up
    names only ever costs the check itself."""

    def __init__(self, writers: Mapping[str, Iterable[str]]) -> None:
        self._writers = {key: frozenset(users) for key, users in writers.items()}
        self._grant = self._writers.get(keys.CLOCK_GRANT, frozenset())
        self._verdicts: dict[tuple[str, str], bool] = {}

    def allows(self, suffix: str, publisher: str) -> bool:
        """Whether the hub lets `publisher` put on the key `suffix` (asked per sample, so
        each verdict is kept)."""
        verdict = self._verdicts.get((suffix, publisher))
        if verdict is None:
            verdict = self._allows(suffix, publisher)
            if len(self._verdicts) < self.MAX_CACHED:
                self._verdicts[(suffix, publisher)] = verdict
        return verdict

    def _allows(self, suffix: str, publisher: str) -> bool:
        chunks = suffix.split("/")
        if chunks[0] == "node":
            return len(chunks) >= 2 and chunks[1] == publisher
        if suffix.startswith(keys.CLOCK_GRANT):
            return publisher in self._grant
        if chunks[0] == keys.CLOCK_ROOT:
            return len(chunks) == 3 and chunks[1] == "ack" and chunks[2] == publisher
        return publisher in self._writers.get(suffix, ())


def _own_control(user: str) -> tuple[list[str], list[str]]:
    """What every node publishes and subscribes to of the runtime's control keys."""
    publishes = [keys.node_status(user), keys.clock_ack(user)]
    subscribes = [keys.CLOCK_GRANT, keys.clock_grant(user)]
    return publishes, subscribes


def acl_config(policy: AccessPolicy) -> dict[str, Any]:
    """Zenoh's `access_control` section for `policy`: default deny; per user, ingress (what
    its session sends) and egress (what the hub sends it) rules on the run's keys only.

    Egress `declare_subscriber` on what a user publishes lets its publishers learn that
    someone listens (without it a client's put never leaves it); egress `put` on what it
    subscribes to is what it may receive."""
    prefix = f"rlrws/{policy.run_id}"

    def full(suffixes: Iterable[str]) -> list[str]:
        return sorted({keys.full_key(prefix, s) for s in suffixes})

    rules: list[dict[str, Any]] = []
    subjects: list[dict[str, Any]] = []
    policies: list[dict[str, Any]] = []
    for user, access in sorted(policy.users.items()):
        own_pubs, own_subs = _own_control(user)
        if user == policy.clock:
            own_pubs += [keys.CLOCK_GRANT, f"{keys.CLOCK_GRANT}/*"]
        pubs = full([*access.publishes, *own_pubs])
        subs = full([*access.subscribes, *own_subs])
        alive = full([keys.node_alive(user)])
        watched = full(access.watches)
        # the python-can plugin's opening handshake on every CAN channel the user has
        handshake = full(
            f"{key}/@ready"
            for key in {*access.publishes, *access.subscribes}
            if key.startswith("can/") and key.count("/") == 1
        )
        wanted = [
            (["put"], "ingress", pubs),
            (["declare_subscriber"], "egress", pubs),
            (["declare_subscriber"], "ingress", subs),
            (["put"], "egress", subs),
            (["liveliness_token"], "ingress", alive),
            (["declare_liveliness_subscriber", "liveliness_query"], "ingress", watched),
            (["liveliness_token", "reply"], "egress", watched),
            (["declare_queryable", "query", "reply"], "ingress", handshake),
            (["declare_queryable", "query", "reply"], "egress", handshake),
        ]
        ids = []
        for i, (messages, flow, key_exprs) in enumerate(wanted):
            if not key_exprs:
                continue
            rule_id = f"{user}-{i}"
            ids.append(rule_id)
            rules.append(
                {
                    "id": rule_id,
                    "messages": messages,
                    "flows": [flow],
                    "permission": "allow",
                    "key_exprs": key_exprs,
                }
            )
        subjects.append({"id": user, "usernames": [user]})
        policies.append({"id": user, "rules": ids, "subjects": [user]})
    return {
        "enabled": True,
        "default_permission": "deny",
        "rules": rules,
        "subjects": subjects,
        "policies": policies,
    }


class HubAccess(StrictNumbers):
    """The hub's access file: the policy, and the dictionary of the users' passwords."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    policy: AccessPolicy
    dictionary_file: Path


def write_run_credentials(policy: AccessPolicy, directory: Path) -> dict[str, Path]:
    """Create `directory` (mode 0700; it must not exist) with a fresh random password per user:
    the hub's `access.json` and `dictionary.txt`, and `<user>.json` per user, all mode 0600.
    Returns the files by user, and the hub's access file under `HUB`."""
    directory = Path(directory)
    directory.mkdir(mode=0o700, parents=False)
    os.chmod(directory, 0o700)  # whatever the umask
    passwords = {user: secrets.token_urlsafe(24) for user in sorted(policy.users)}
    writers = policy.writers()
    dictionary = directory / DICTIONARY_FILE
    _write_private(dictionary, "".join(f"{u}:{p}\n" for u, p in passwords.items()))
    files: dict[str, Path] = {}
    for user, password in passwords.items():
        creds = Credentials(user=user, password=password, writers=writers)
        files[user] = _write_private(directory / f"{user}.json", creds.model_dump_json(indent=1))
    hub = HubAccess(policy=policy, dictionary_file=dictionary)
    files[HUB] = _write_private(directory / ACCESS_FILE, hub.model_dump_json(indent=1))
    return files


def _write_private(path: Path, text: str) -> Path:
    """Create `path` with mode 0600 from the start (O_EXCL: never an existing file)."""
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    with os.fdopen(fd, "w", encoding="utf-8") as file:
        file.write(text)
    return path


def _read_private(path: Path, what: str) -> Any:
    try:
        mode = path.stat().st_mode
        text = path.read_text(encoding="utf-8")
    except OSError as err:
        raise CredentialsError(f"cannot read {what} {path}: {err.strerror}") from None
    if mode & 0o077:
        raise CredentialsError(
            f"{what} {path} is readable by others (mode {mode & 0o777:o}): make it 0600"
        )
    try:
        return json.loads(text)
    except json.JSONDecodeError as err:
        raise CredentialsError(f"{what} {path} is not valid JSON: {err}") from None


def load_credentials(path: Path) -> Credentials:
    """A process's credentials file; CredentialsError naming the file and what is wrong
    (missing, readable by others, malformed)."""
    try:
        return Credentials.model_validate(_read_private(Path(path), "credentials file"))
    except ValidationError as err:
        raise CredentialsError(f"credentials file {path}: {err}") from None


def load_hub_access(path: Path) -> HubAccess:
    """The hub's access file (CredentialsError as for `load_credentials`); the dictionary it
    names must be private too."""
    path = Path(path)
    try:
        hub = HubAccess.model_validate(_read_private(path, "access file"))
    except ValidationError as err:
        raise CredentialsError(f"access file {path}: {err}") from None
    dictionary = hub.dictionary_file
    if not dictionary.is_absolute():
        dictionary = path.parent / dictionary
        hub = hub.model_copy(update={"dictionary_file": dictionary})
    try:
        mode = dictionary.stat().st_mode
    except OSError as err:
        raise CredentialsError(f"cannot read dictionary {dictionary}: {err.strerror}") from None
    if mode & 0o077:
        raise CredentialsError(f"dictionary {dictionary} is readable by others: make it 0600")
    return hub
