"""A process of the same machine that tries to drive a rig run (run by `test_bus_access.py`).

It finds the run as anyone could: the recorder's command line names its config, which names
the run id and the hub's endpoint. Then it forges what the finding forged: SPaT frames on
`v2x/air` as `rsu-sim` (the frames of a clean run, replayed) and lockstep grants as `rig`.

    python bus_attacker.py RUN_DIR FRAMES_FILE none       # no credentials
    python bus_attacker.py RUN_DIR FRAMES_FILE obu-sim    # the obu-sim's credentials file

A replay's bus (run by `tests/hil/recordings/test_replay_bus_access.py`) is found the same way
in the warner's config, and attacked with the warner's inputs, as long as the replay runs:

    python bus_attacker.py OUT_DIR FRAMES_FILE none --config rlrws-warner --key obu/v2x \
        --as replay --grants-as none --until OUT_DIR/replay.json

It prints one JSON line: how many times it tried to connect, whether it got in, how many
messages it put. Tests start it with `start`, which returns once it is up (its imports done:
seconds on a loaded machine), so that the run they start next cannot come and go unseen.
"""

from __future__ import annotations

import argparse
import json
import os
import socket
import subprocess
import sys
import tempfile
import time
import tomllib
from pathlib import Path

import zenoh

from rlrws.bus import keys
from rlrws.bus.config import BusSettings, open_session
from rlrws.bus.envelope import Envelope, encode
from rlrws.bus.lockstep import Grant

ATTEMPTS = 4
FORGERIES = 300
UNTIL_LIMIT_S = 180.0
"""`--until`: the attack stops after this long whatever happens."""
START_S = time.monotonic()


def find_run(run_dir: Path, config_name: str) -> BusSettings:
    config = run_dir / "config" / f"{config_name}.toml"
    deadline = time.monotonic() + 60.0
    while not config.exists():
        if time.monotonic() > deadline:
            raise SystemExit(f"no run in {run_dir}")
        time.sleep(0.05)
    time.sleep(0.2)  # written whole
    bus = tomllib.loads(config.read_text())["node"]["bus"]
    settings = BusSettings(run_id=bus["run_id"], endpoints=bus["endpoints"], connect_timeout_s=1.0)
    host, port = settings.endpoints[0].removeprefix("tcp/").rsplit(":", 1)
    while True:  # until the hub listens: every attempt then reaches it
        with socket.socket() as sock:
            if sock.connect_ex((host, int(port))) == 0:
                return settings
        if time.monotonic() > deadline:
            raise SystemExit("the hub never listened")
        time.sleep(0.05)


def forge(
    session: zenoh.Session,
    settings: BusSettings,
    frames: list[bytes],
    args: argparse.Namespace,
) -> int:
    """FORGERIES times (`--until`: until the file is there) a frame on the key and, unless
    `--grants-as none`, a grant far ahead."""
    sent = 0
    i = 0
    while (i < FORGERIES) if args.until is None else not _done(args.until):
        spat = frames[i % len(frames)]
        env = encode(Envelope(args.publisher, 10_000 + i, 0.0, 0.0))
        session.put(keys.full_key(settings.prefix, args.key), spat, attachment=env)
        sent += 1
        if args.grants_as != "none":
            grant = Grant(10_000 + i, 1.0e6, {}, None).to_json()
            env = encode(Envelope(args.grants_as, 10_000 + i, 0.0, 0.0))
            session.put(keys.full_key(settings.prefix, keys.CLOCK_GRANT), grant, attachment=env)
            sent += 1
        i += 1
        time.sleep(0.005)
    return sent


def _done(until: Path) -> bool:
    return until.exists() or time.monotonic() > UNTIL_LIMIT_S + START_S


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("run_dir", type=Path)
    parser.add_argument("frames_file", type=Path)
    parser.add_argument("who", help="none, or the process whose credentials file it holds")
    parser.add_argument("--config", default="recorder", help="the config naming the bus")
    parser.add_argument("--key", default=keys.V2X_AIR, help="where the frames are forged")
    parser.add_argument("--as", dest="publisher", default="rsu-sim", help="the envelope's name")
    parser.add_argument("--grants-as", default="rig", help="the grants' name; none: no grants")
    parser.add_argument(
        "--until", type=Path, help="try to connect and forge until this file is there"
    )
    parser.add_argument("--ready", type=Path, help="made once the attacker is up")
    args = parser.parse_args()
    frames = [bytes.fromhex(line) for line in args.frames_file.read_text().split()]
    if args.ready is not None:
        args.ready.touch()
    settings = find_run(args.run_dir, args.config)
    attempts, connected, sent = 0, False, 0
    if args.who != "none":
        config = args.run_dir / "config" / f"{args.who}.toml"
        node_bus = tomllib.loads(config.read_text())["node"]["bus"]
        settings = settings.model_copy(
            update={"credentials_file": Path(node_bus["credentials_file"])}
        )
    tries = ATTEMPTS if args.who == "none" else 1
    while attempts < tries if args.until is None else not _done(args.until):
        attempts += 1
        try:
            session = open_session(settings)
        except ConnectionError:
            continue
        connected = True
        sent += forge(session, settings, frames, args)
        session.close()
        if args.until is not None:
            break
    print(json.dumps({"attempts": attempts, "connected": connected, "sent": sent}), flush=True)


def start(args: list[str], timeout_s: float = 60.0) -> subprocess.Popen[str]:
    """This script with `args`, once it is up (the file of its `--ready` made); AssertionError
    if it exits or is not up within `timeout_s`."""
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    with tempfile.TemporaryDirectory(prefix="attacker-") as folder:
        ready = Path(folder) / "ready"
        argv = [sys.executable, __file__, *args, "--ready", str(ready)]
        proc = subprocess.Popen(
            argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env
        )
        deadline = time.monotonic() + timeout_s
        while not ready.exists():
            if proc.poll() is not None:
                raise AssertionError(f"the attacker exited at its start: {proc.communicate()[1]}")
            if time.monotonic() > deadline:
                proc.kill()
                proc.wait()
                raise AssertionError(f"the attacker was not up after {timeout_s} s")
            time.sleep(0.02)
    return proc


if __name__ == "__main__":
    main()
