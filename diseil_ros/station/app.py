"""The station's web server: Starlette, one page and one websocket.

Starlette (with uvicorn and websockets) is a small, well-kept ASGI stack whose websocket
support is first-class and which serves a page with no build step; everything the page
needs is inline, so it works with no internet. Every request needs the station's token
(printed at start, derived from the station's key); a websocket must also come from the
station's own Origin, so another site open in the same browser cannot drive the robot.

One window controls at a time: the first to connect; the others view until one of them
takes control explicitly, and a viewer's answers, keys and pointer are refused. When the
controlling window goes (closed, reloaded), the longest-open other one takes over.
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


ACTS = ("answer", "key", "held", "pointer")  # what only the controlling window may send
VIEWER_REFUSED = ("this window only views: press 'Take control' to answer and drive from it "
                  "(the window that had control then views)")


class Hub:
    """The open websockets, which of them controls, and the station's handler for what a
    page sends."""

    def __init__(self, snapshot: Any, handle: Any) -> None:
        self.snapshot, self.handle = snapshot, handle  # () -> dict; (dict) -> dict | None
        self.sockets: dict[WebSocket, None] = {}  # in the order they connected
        self.controller: WebSocket | None = None
        self.loop: asyncio.AbstractEventLoop | None = None

    async def _roles(self) -> None:
        for ws in list(self.sockets):
            role = "controller" if ws is self.controller else "viewer"
            with contextlib.suppress(Exception):  # a closed page is simply gone
                await ws.send_text(json.dumps({"type": "role", "role": role}))

    async def join(self, ws: WebSocket) -> None:
        self.sockets[ws] = None
        if self.controller is None:
            self.controller = ws
        await self._roles()

    async def _hand_over(self, to: WebSocket | None) -> None:
        """Control to ``to``; the keys the last controller held are let go."""
        self.controller = to
        await asyncio.to_thread(self.handle, {"type": "held", "keys": []})
        await self._roles()

    async def leave(self, ws: WebSocket) -> None:
        self.sockets.pop(ws, None)
        if ws is self.controller:
            await self._hand_over(next(iter(self.sockets), None))

    async def take_control(self, ws: WebSocket) -> None:
        if ws is not self.controller:
            await self._hand_over(ws)

    async def receive(self, ws: WebSocket, message: dict[str, Any]) -> dict[str, Any] | None:
        """A page's message: handled, refused (a viewer acting), or a change of control."""
        if message.get("type") == "take_control":
            await self.take_control(ws)
            return None
        if message.get("type") in ACTS and ws is not self.controller:
            return {"type": "error", "ok": False, "message": VIEWER_REFUSED}
        reply: dict[str, Any] | None = await asyncio.to_thread(self.handle, message)
        return reply

    async def broadcast(self, message: dict[str, Any]) -> None:
        text = json.dumps(message)
        for ws in list(self.sockets):
            try:
                await ws.send_text(text)
            except Exception:  # noqa: BLE001 - a closed page is simply gone
                self.sockets.pop(ws, None)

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
        try:
            await ws.send_text(json.dumps({"type": "state", **hub.snapshot()}))
            await hub.join(ws)
            while True:
                message = json.loads(await ws.receive_text())
                if not isinstance(message, dict):
                    continue
                reply = await hub.receive(ws, message)
                if reply is not None:
                    await ws.send_text(json.dumps(reply))
        except (WebSocketDisconnect, ValueError):
            pass
        finally:
            await hub.leave(ws)

    @contextlib.asynccontextmanager
    async def lifespan(app: Starlette) -> AsyncIterator[None]:
        hub.loop = asyncio.get_running_loop()
        yield

    return Starlette(routes=[Route("/", index), Route("/state", state),
                             WebSocketRoute("/ws", socket)], lifespan=lifespan)
