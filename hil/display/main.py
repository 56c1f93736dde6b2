"""`rlrws-display`: the driver's display and the rig's view in a browser, on 127.0.0.1 only.

    rlrws-display --endpoint tcp/127.0.0.1:PORT --run-id RUN --credentials FILE [--port P]
    rlrws-display --replay RECORDING.mcap [--speed X] [--port P]
    rlrws-display --config display.toml      # DisplaySettings (what `rlrws-hil run --display`
                                             # writes)

It prints the pages' URLs (`/` the driver's view, `/rig` the rig's) and serves until
SIGINT/SIGTERM. A bad argument, a recording that cannot be read or a port that cannot be
bound is one line on stderr and exit code 2.
"""

from __future__ import annotations

import argparse
import contextlib
import signal
import socket
import sys
import threading
from collections.abc import Iterator
from pathlib import Path
from typing import NoReturn

import uvicorn
from pydantic import ValidationError

from hil.display.app import Source, make_app
from hil.display.live import LiveSource
from hil.display.recording import RecordingError, load_recording
from hil.display.replay import ReplaySource
from hil.run.display_process import DISPLAY, LOOPBACK, DisplaySettings
from rlrws.bus.access import CredentialsError, load_credentials
from rlrws.bus.config import SettingsFileError, load_settings_file
from rlrws.bus.process_exit import exit_after
from rlrws.common.input_errors import OneLineParser, validation_message

PROG = "rlrws-display"
EXIT_USAGE = 2


class DisplayError(ValueError):
    """What keeps the display from starting, said in one line."""


def _parser() -> OneLineParser:
    parser = OneLineParser(
        prog=PROG,
        description="The driver's display and the rig's live view in a browser (127.0.0.1).",
    )
    source = parser.add_mutually_exclusive_group(required=True)
    source.add_argument("--endpoint", help="the run's hub, tcp/127.0.0.1:PORT (a live run)")
    source.add_argument("--replay", type=Path, metavar="RECORDING.mcap", help="a recording")
    source.add_argument("--config", type=Path, metavar="FILE", help="DisplaySettings (.toml)")
    parser.add_argument("--run-id", help="the live run's id (with --endpoint)")
    parser.add_argument("--credentials", type=Path, help="the display's credentials file")
    parser.add_argument("--port", type=int, default=0, help="port to serve on (0: a free one)")
    parser.add_argument("--host", default=LOOPBACK, help="127.0.0.1, the only one served on")
    parser.add_argument("--speed", type=float, default=1.0, help="a replay's speed, 1-20")
    return parser


def settings_of(args: argparse.Namespace) -> DisplaySettings:
    """The settings the command line gives; DisplayError saying what is wrong."""
    try:
        if args.config is not None:
            return load_settings_file(DisplaySettings, args.config)
        common = {"host": args.host, "port": args.port, "speed": args.speed}
        if args.replay is not None:
            return DisplaySettings(**common, replay=args.replay)
        if args.run_id is None:
            raise DisplayError("--endpoint needs --run-id")
        name = DISPLAY
        if args.credentials is not None:
            name = load_credentials(args.credentials).user  # a node is its user
        bus = {"run_id": args.run_id, "endpoints": [args.endpoint]}
        if args.credentials is not None:
            bus["credentials_file"] = str(args.credentials)
        return DisplaySettings(**common, node={"name": name, "bus": bus})
    except ValidationError as err:
        raise DisplayError(validation_message(err, model=DisplaySettings)) from None
    except (SettingsFileError, CredentialsError) as err:
        raise DisplayError(str(err).splitlines()[0]) from None


def source_of(settings: DisplaySettings) -> Source:
    """The source the settings name (a recording is read whole now: RecordingError)."""
    if settings.replay is not None:
        return ReplaySource(load_recording(settings.replay), speed=settings.speed)
    assert settings.node is not None
    return LiveSource(settings.node)


def bind(host: str, port: int) -> socket.socket:
    """The listening socket on loopback (DisplayError naming the port if it is taken)."""
    sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        sock.bind((host, port))
    except OSError as err:
        sock.close()
        raise DisplayError(f"cannot serve on {host}:{port}: {err.strerror}") from None
    sock.listen()  # a page may connect once the URL is printed: it waits for the server
    return sock


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    try:
        settings = settings_of(args)
        source = source_of(settings)
        sock = bind(settings.host, settings.port)
    except (DisplayError, RecordingError) as err:
        print(f"{PROG}: {err}", file=sys.stderr)
        return EXIT_USAGE
    port = sock.getsockname()[1]
    url = f"http://{settings.host}:{port}"
    print(f"{PROG}: driver view {url}/  rig view {url}/rig", flush=True)
    config = uvicorn.Config(
        make_app(source), log_level="warning", lifespan="on", ws="websockets-sansio"
    )
    _Server(config).run(sockets=[sock])
    return 0


class _Server(uvicorn.Server):
    """uvicorn's server, stopped by SIGTERM or SIGINT with exit code 0: a display the rig
    stops at the end of its run has ended well (uvicorn's own raises the signal again once
    it has shut down, which the rig would take for a crash)."""

    @contextlib.contextmanager
    def capture_signals(self) -> Iterator[None]:
        if threading.current_thread() is not threading.main_thread():
            yield
            return
        previous = {sig: signal.signal(sig, self._stop) for sig in (signal.SIGTERM, signal.SIGINT)}
        try:
            yield
        finally:
            for sig, handler in previous.items():
                signal.signal(sig, handler)

    def _stop(self, _sig: int, _frame: object) -> None:
        self.should_exit = True


def cli() -> NoReturn:
    exit_after(main)  # a display the rig started goes with it (`die_with_parent`)


if __name__ == "__main__":
    cli()
