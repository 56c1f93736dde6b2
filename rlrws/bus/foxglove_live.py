"""A run live in Foxglove: the recording's views served over the Foxglove WebSocket protocol.

The recorder, asked to (`RecorderSettings.foxglove`, `rlrws-record --foxglove`, `rlrws-hil run
--foxglove`), hands every message it writes to `LiveViews`, which makes of it what
`rlrws.bus.recording_views` makes of it after the run, through the same `ViewDecoder`: the raw
channel `/raw/<publisher>/<key>`, the decoded one `/<publisher>/<key>` and, from a BSM, the
`foxglove.LocationFix` on `/fix/<vehicle>`, with the same topics, metadata, schemas, messages
(byte for byte) and log times. A WebSocket server of the Foxglove SDK (`foxglove-sdk`) sends
them to whoever connects (Foxglove: open connection, Foxglove WebSocket, `ws://127.0.0.1:PORT`),
so `docs/foxglove-layout.json` fits the live connection as it fits the file.

Every channel's schema is known before its first message (the key's, `rlrws.bus.view_schemas`;
the fixes' the SDK's own), so a channel is advertised once, at its first message, with the
schema its recording gets.

The server binds a loopback address only (the run's data stays on this machine). Decoding
live costs the recorder about what `rlrws-record --decode-from` costs after the run, which is
why it is off unless asked for.
"""

from __future__ import annotations

import logging

import foxglove

from rlrws.bus.foxglove_settings import FoxgloveSettings, LiveViewError
from rlrws.bus.mcap_format import ChannelMessage
from rlrws.bus.recording_views import ViewChannel, ViewDecoder

log = logging.getLogger(__name__)

BACKLOG_MESSAGES = 16_384
"""Messages the server buffers per client (the SDK's default is 1,024). A lockstep run sends
its 7,000-odd messages of single-red in about 3 s, faster than a client on a busy machine
reads them: with the SDK's buffer such a client lost whole channels' worth. Past this many
unread, the SDK drops the oldest data for that client (the recording keeps everything); a few
hundred bytes each, a full buffer is a few MB."""


class LiveViews:
    """The views of a run's messages, as they are recorded, on a Foxglove WebSocket server."""

    def __init__(self, settings: FoxgloveSettings, epoch_ns: int, run_id: str) -> None:
        self._context = foxglove.Context()
        try:
            self._server = foxglove.start_server(
                name=f"rlrws {run_id}",
                host=settings.host,
                port=settings.port,
                context=self._context,
                session_id=run_id,
                message_backlog_size=BACKLOG_MESSAGES,
            )
        except RuntimeError as err:  # FoxgloveError: the bind failed
            reason = str(err).removeprefix("FoxgloveError: ")
            raise LiveViewError(
                f"cannot serve Foxglove on {settings.host}:{settings.port}: {reason}"
            ) from None
        self.host = settings.host
        self._decoder = ViewDecoder(epoch_ns)
        self._advertised: dict[str, foxglove.Channel] = {}

    @property
    def url(self) -> str:
        """What to open in Foxglove (open connection, Foxglove WebSocket)."""
        return f"ws://{self.host}:{self._server.port}"

    def log(self, publisher: str, key: str, message: ChannelMessage) -> None:
        """The views of one message as the recorder wrote it, sent to the subscribed clients at
        its log time."""
        for view, data in self._decoder.add(publisher, key, message):
            self._channel(view).log(data.data, log_time=data.log_ns)

    def _channel(self, view: ViewChannel) -> foxglove.Channel:
        """The server's channel of a view, advertised at its first message with the schema
        it has from the start."""
        channel = self._advertised.get(view.topic)
        if channel is None:
            schema = view.schema
            channel = self._advertised[view.topic] = foxglove.Channel(
                view.topic,
                schema=foxglove.Schema(
                    name=schema.name, encoding=schema.encoding, data=schema.data
                ),
                message_encoding=view.message_encoding,
                context=self._context,
                metadata=view.metadata,
            )
        return channel

    def close(self) -> None:
        """Stop the server (idempotent): its clients see the connection end."""
        self._server.stop()
