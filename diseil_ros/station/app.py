"""The station's web server: Starlette, one page and one websocket.

Starlette (with uvicorn and websockets) is a small, well-kept ASGI stack whose websocket
support is first-class and which serves a page with no build step; everything the page
needs is inline, so it works with no internet. Every request needs the station's token (a
random one printed at start); a websocket must also come from the station's own Origin,
so another site open in the same browser cannot drive the robot.
"""
from __future__ import annotations

import asyncio
import contextlib
import json
from collections.abc import AsyncIterator
import secrets
from importlib.resources import files
from typing import Any

from starlette.applications import Starlette
from starlette.requests import Request
from starlette.responses import HTMLResponse, JSONResponse, Response
from starlette.routing import Route, WebSocketRoute
from starlette.websockets import WebSocket, WebSocketDisconnect


class Hub:
    """The open websockets, and the station's handler for what a page sends."""

    def __init__(self, snapshot: Any, handle: Any) -> None:
        self.snapshot, self.handle = snapshot, handle  # () -> dict; (dict) -> dict | None
        self.sockets: set[WebSocket] = set()
        self.loop: asyncio.AbstractEventLoop | None = None

    async def broadcast(self, message: dict[str, Any]) -> None:
        text = json.dumps(message)
        for ws in list(self.sockets):
            try:
                await ws.send_text(text)
            except Exception:  # noqa: BLE001 - a closed page is simply gone
                self.sockets.discard(ws)

    def push(self, message: dict[str, Any]) -> None:
        """From any thread (the ROS side): send ``message`` to every page."""
        if self.loop is not None:
            asyncio.run_coroutine_threadsafe(self.broadcast(message), self.loop)


def make_app(hub: Hub, token: str, port: int) -> Starlette:
    origins = {f"http://127.0.0.1:{port}", f"http://localhost:{port}"}
    page = files("diseil_ros.station").joinpath("page.html").read_text()

    def authorised(params: Any) -> bool:
        return secrets.compare_digest(str(params.get("token", "")), token)

    async def index(request: Request) -> Response:
        if not authorised(request.query_params):
            return Response("this station needs its token: open the URL it printed", 403)
        return HTMLResponse(page)

    async def state(request: Request) -> Response:
        if not authorised(request.query_params):
            return Response("forbidden", 403)
        return JSONResponse(hub.snapshot())

    async def socket(ws: WebSocket) -> None:
        if not authorised(ws.query_params) or ws.headers.get("origin") not in origins:
            await ws.close(code=1008)  # policy violation: no token, or another site
            return
        await ws.accept()
        hub.loop = asyncio.get_running_loop()
        hub.sockets.add(ws)
        try:
            await ws.send_text(json.dumps({"type": "state", **hub.snapshot()}))
            while True:
                message = json.loads(await ws.receive_text())
                reply = await asyncio.to_thread(hub.handle, message)
                if reply is not None:
                    await ws.send_text(json.dumps(reply))
        except (WebSocketDisconnect, ValueError):
            pass
        finally:
            hub.sockets.discard(ws)

    @contextlib.asynccontextmanager
    async def lifespan(app: Starlette) -> AsyncIterator[None]:
        hub.loop = asyncio.get_running_loop()
        yield

    return Starlette(routes=[Route("/", index), Route("/state", state),
                             WebSocketRoute("/ws", socket)], lifespan=lifespan)
