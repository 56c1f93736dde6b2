"""The display's web app (Starlette): the two pages, their static files and the WebSocket.

`/` is the driver's view, `/rig` the rig's; `/static/` serves the package's own JavaScript
and CSS and `/static/cue.js` the project's cue painter (`rlrws.common.display.CUE_JS`), so
nothing is built and nothing comes from elsewhere. `/ws` sends the source's frames
(`hil.display.fanout`) and takes the pages' controls (a replay's play, pause, speed, seek).
"""

from __future__ import annotations

import asyncio
import contextlib
import json
from collections.abc import AsyncIterator
from pathlib import Path
from typing import Any, Protocol

from starlette.applications import Starlette
from starlette.requests import Request
from starlette.responses import FileResponse, Response
from starlette.routing import Mount, Route, WebSocketRoute
from starlette.staticfiles import StaticFiles
from starlette.templating import Jinja2Templates
from starlette.websockets import WebSocket, WebSocketDisconnect

from hil.display.fanout import Fanout
from hil.display.frames import Frame
from rlrws.common.display import CUE_JS, cue_js_config

HERE = Path(__file__).parent
TEMPLATES = Jinja2Templates(directory=HERE / "templates")


class Source(Protocol):
    """Where the frames come from: a live run (`hil.display.live`) or a recording
    (`hil.display.replay`)."""

    kind: str

    def hello(self) -> Frame: ...

    def control(self, message: dict[str, Any]) -> None: ...

    async def run(self, fanout: Fanout) -> None: ...

    def stop(self) -> None: ...


def make_app(source: Source) -> Starlette:
    """The app serving `source` (started with the app, stopped with it)."""
    fanout = Fanout({**source.hello(), "cue_config": cue_js_config()})

    @contextlib.asynccontextmanager
    async def lifespan(_app: Starlette) -> AsyncIterator[None]:
        task = asyncio.create_task(source.run(fanout))
        try:
            yield
        finally:
            source.stop()
            task.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await task

    def page(name: str) -> Any:
        async def endpoint(request: Request) -> Response:
            return TEMPLATES.TemplateResponse(request, name, {"source": source.kind})

        return endpoint

    async def cue_js(_request: Request) -> Response:
        return FileResponse(CUE_JS, media_type="text/javascript")

    async def socket(websocket: WebSocket) -> None:
        await websocket.accept()
        queue = fanout.attach()
        sender = asyncio.create_task(_send(websocket, queue))
        try:
            while True:
                text = await websocket.receive_text()
                error = _control(source, text)
                if error is not None:
                    await websocket.send_text(
                        json.dumps({"frames": [{"type": "error", "text": error}]})
                    )
        except WebSocketDisconnect:
            pass
        finally:
            fanout.detach(queue)
            sender.cancel()
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await sender

    return Starlette(
        routes=[
            Route("/", page("driver.html")),
            Route("/rig", page("rig.html")),
            Route("/static/cue.js", cue_js),
            Mount("/static", StaticFiles(directory=HERE / "static"), name="static"),
            WebSocketRoute("/ws", socket),
        ],
        lifespan=lifespan,
    )


async def _send(websocket: WebSocket, queue: asyncio.Queue[list[Frame] | None]) -> None:
    while (frames := await queue.get()) is not None:
        await websocket.send_text(json.dumps({"frames": frames}, allow_nan=False))
    await websocket.close(code=1013)  # too far behind: the page reconnects


def _control(source: Source, text: str) -> str | None:
    """Hand a page's control message to the source; the error to tell the page, or None."""
    try:
        message = json.loads(text)
        if not isinstance(message, dict):
            raise ValueError("a control message is a JSON object")
        source.control(message)
    except ValueError as err:  # bad JSON, ControlError, a live run's refusal
        return str(err)
    return None
