"""A raw client for viser's websocket protocol, for load tests and latency benchmarks without a browser.

The framing follows viser's own source (``viser/infra/_infra.py``, ``_message_producer``), not a
reimplementation guessed from the browser:

* the websocket subprotocol is ``viser-v<viser.__version__>``; any other version is closed with 1002;
* every server->client frame is ``[u64 LE raw length][u64 LE zstd length][zstd(msgpack payload)]``
  followed by the binary buffers (numpy arrays), each padded to 8-byte alignment; the payload is
  ``{"messages": [...], "timestampSec": float, "binaryBufferLengths": [...]}`` and arrays inside a
  message are placeholders ``{"__binary_index": i, "dtype": "<f4"}``;
* client->server messages are plain msgpack dicts with a ``type`` key (the message class name);
* a client is registered (``on_client_connect`` runs, per-client GUI is sent) only after its first
  ``ViewerCameraMessage``.

Usage, inside an event loop::

    async with WireClient.connect(url) as client:
        await client.wait_for(lambda m: m["type"] == "GuiSliderMessage")
        uuid = client.slider_uuid("q5 (wrist 2) [deg]")
        await client.set_value(uuid, 0.0)
"""

from __future__ import annotations

import asyncio
import contextlib
import dataclasses
import time
from collections.abc import AsyncIterator, Callable
from typing import Any

import msgpack
import numpy as np
import websockets
import zstandard

__all__ = ["WireClient", "decode_frame", "encode_message", "subprotocol", "ws_url"]

Message = dict[str, Any]

_DECOMPRESSOR = zstandard.ZstdDecompressor()


def subprotocol() -> str:
    """The subprotocol viser's server accepts: ``viser-v`` + the installed viser version."""
    import viser

    return f"viser-v{viser.__version__}"


def ws_url(http_url: str) -> str:
    """``http://127.0.0.1:8080/`` -> ``ws://127.0.0.1:8080/`` (viser serves HTTP and ws on one port)."""
    if http_url.startswith("https://"):
        return "wss://" + http_url[len("https://") :]
    if http_url.startswith("http://"):
        return "ws://" + http_url[len("http://") :]
    return http_url


def _resolve_buffers(obj: Any, buffers: list[np.ndarray]) -> Any:
    """Replace ``{"__binary_index": i, "dtype": d}`` placeholders with numpy arrays (1-D views)."""
    if isinstance(obj, dict):
        if "__binary_index" in obj and "dtype" in obj:
            return buffers[obj["__binary_index"]].view(np.dtype(obj["dtype"]))
        return {k: _resolve_buffers(v, buffers) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_resolve_buffers(v, buffers) for v in obj]
    return obj


def decode_frame(frame: bytes, *, resolve_buffers: bool = False) -> tuple[list[Message], float]:
    """Decode one server->client websocket frame.

    Returns ``(messages, timestamp)`` where ``timestamp`` is the server's ``time.perf_counter()`` when
    it encoded the frame. With ``resolve_buffers`` the binary placeholders become numpy arrays
    (copies of the frame bytes); otherwise they stay placeholder dicts, which is cheaper.
    """
    raw_len = int.from_bytes(frame[0:8], "little")
    zstd_len = int.from_bytes(frame[8:16], "little")
    inner = _DECOMPRESSOR.decompress(frame[16 : 16 + zstd_len], max_output_size=raw_len)
    if len(inner) != raw_len:
        raise ValueError(f"viser frame: header says {raw_len} bytes, zstd gave {len(inner)}")
    payload = msgpack.unpackb(inner, raw=False, strict_map_key=False)
    messages = payload["messages"]
    if resolve_buffers:
        buffers = []
        offset = 16 + zstd_len
        for length in payload.get("binaryBufferLengths", ()):
            offset += (8 - offset % 8) % 8
            buffers.append(np.frombuffer(frame[offset : offset + length], dtype=np.uint8).copy())
            offset += length
        messages = _resolve_buffers(messages, buffers)
    return messages, float(payload.get("timestampSec", 0.0))


def encode_message(message: Message) -> bytes:
    """Encode a client->server message (a dict with ``type``) the way viser's browser client does."""
    if "type" not in message:
        raise ValueError("a viser message needs a 'type' key (the message class name)")
    return msgpack.packb(message, use_bin_type=True)


def camera_message() -> Message:
    """A plausible first ``ViewerCameraMessage``: registers the client with the server."""
    return {
        "type": "ViewerCameraMessage",
        "wxyz": [1.0, 0.0, 0.0, 0.0],
        "position": [1.5, -1.5, 1.2],
        "fov": 1.3,
        "near": 0.01,
        "far": 100.0,
        "image_height": 720,
        "image_width": 1280,
        "look_at": [0.0, 0.0, 0.3],
        "up_direction": [0.0, 0.0, 1.0],
    }


@dataclasses.dataclass
class WireClient:
    """One raw viser connection: collects every received message and tracks GUI elements by label."""

    connection: Any
    """The ``websockets`` client connection."""
    messages: list[Message] = dataclasses.field(default_factory=list)
    """Every message received so far, in order."""
    gui: dict[str, Message] = dataclasses.field(default_factory=dict)
    """uuid -> latest creation message of each GUI element (``Gui*Message`` with ``props``)."""
    bytes_received: int = 0
    """Total size of the frames received."""
    last_frame_at: float = 0.0
    """``time.perf_counter()`` when the last frame arrived (0.0: none yet)."""
    _new: asyncio.Condition = dataclasses.field(default_factory=asyncio.Condition)
    _reader: asyncio.Task | None = None
    _closed: BaseException | None = None

    @classmethod
    @contextlib.asynccontextmanager
    async def connect(
        cls, url: str, *, register: bool = True, open_timeout: float = 10.0
    ) -> AsyncIterator["WireClient"]:
        """Connect to a viser server (``http://`` or ``ws://`` URL) and, with ``register``, send the
        first camera message so the server runs its ``on_client_connect`` callbacks for us."""
        connection = await websockets.connect(
            ws_url(url),
            subprotocols=[subprotocol()],
            max_size=None,
            compression=None,
            open_timeout=open_timeout,
        )
        client = cls(connection)
        client._reader = asyncio.create_task(client._read_forever())
        try:
            if register:
                await client.send(camera_message())
            yield client
        finally:
            await connection.close()
            client._reader.cancel()
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await client._reader

    async def _read_forever(self) -> None:
        try:
            async for frame in self.connection:
                if not isinstance(frame, bytes):
                    continue
                messages, _ = decode_frame(frame)
                self.bytes_received += len(frame)
                self.last_frame_at = time.perf_counter()
                async with self._new:
                    for message in messages:
                        self._track(message)
                        self.messages.append(message)
                    self._new.notify_all()
        except websockets.ConnectionClosed as exc:
            self._closed = exc
        finally:
            async with self._new:
                self._closed = self._closed or ConnectionError("connection closed")
                self._new.notify_all()

    def _track(self, message: Message) -> None:
        kind = message.get("type", "")
        if kind.startswith("Gui") and "uuid" in message and "props" in message:
            self.gui[message["uuid"]] = message
        elif kind == "GuiUpdateMessage" and message.get("uuid") in self.gui:
            element = self.gui[message["uuid"]]
            for key, value in message.get("updates", {}).items():
                if key == "value" and "value" in element:
                    element["value"] = value  # inputs carry their value beside props
                else:
                    element.setdefault("props", {})[key] = value
        elif kind == "GuiRemoveMessage":
            self._remove_gui(message.get("uuid"))

    def _remove_gui(self, uuid: str | None) -> None:
        """Forget an element and, as the browser does, everything inside it (folders, tabs)."""
        removed = {uuid}
        element = self.gui.pop(uuid, None)
        if element is not None:
            removed.update(element.get("props", {}).get("_tab_container_ids", ()))
        while True:
            inside = [u for u, m in self.gui.items() if m.get("container_uuid") in removed]
            if not inside:
                return
            for u in inside:
                removed.add(u)
                removed.update(self.gui.pop(u).get("props", {}).get("_tab_container_ids", ()))

    async def send(self, message: Message) -> None:
        """Send one client->server message (plain msgpack)."""
        await self.connection.send(encode_message(message))

    async def set_value(self, uuid: str, value: Any) -> None:
        """Move a GUI input (slider, number, dropdown, text) as a browser would."""
        await self.send({"type": "GuiUpdateMessage", "uuid": uuid, "updates": {"value": value}})

    async def click(self, uuid: str) -> None:
        """Press a GUI button (viser buttons report ``value: True``)."""
        await self.set_value(uuid, True)

    def visible(self, uuid: str) -> bool:
        """Whether a GUI element is shown: neither it nor any tracked container has ``visible: False``."""
        seen = set()
        while uuid in self.gui and uuid not in seen:
            seen.add(uuid)
            element = self.gui[uuid]
            if element.get("props", {}).get("visible", True) is False:
                return False
            uuid = element.get("container_uuid")
        return True

    def elements(self, kind: str | None = None, *, hidden: bool = False) -> list[Message]:
        """Live GUI elements, optionally only those of one message type (e.g. ``"GuiSliderMessage"``);
        hidden ones (``visible: False`` on them or a container) only with ``hidden=True``."""
        return [
            m for m in self.gui.values()
            if (kind is None or m["type"] == kind) and (hidden or self.visible(m["uuid"]))
        ]

    def labels(self, kind: str | None = None, *, hidden: bool = False) -> list[str]:
        """Labels of the live GUI elements (``props.label``), in creation order."""
        return [m["props"].get("label", "") for m in self.elements(kind, hidden=hidden)]

    def uuid_of(self, label: str, kind: str | None = None) -> str:
        """The uuid of the visible element with this exact label; KeyError naming the labels seen."""
        found = [m["uuid"] for m in self.elements(kind) if m["props"].get("label") == label]
        if len(found) != 1:
            raise KeyError(f"{len(found)} visible GUI elements labelled {label!r}; labels seen: {self.labels(kind)}")
        return found[0]

    def value_of(self, uuid: str) -> Any:
        """The latest value of a GUI input as this client last heard it from the server."""
        return self.gui[uuid]["value"]

    def slider_uuid(self, label: str) -> str:
        """The uuid of the slider with this label (e.g. ``"q5 (wrist 2) [deg]"``)."""
        return self.uuid_of(label, "GuiSliderMessage")

    async def wait_for(
        self, predicate: Callable[[Message], bool], *, timeout: float = 10.0, start: int = 0
    ) -> Message:
        """The first message at index >= ``start`` satisfying ``predicate``, waiting for it to arrive."""
        index = start
        deadline = time.monotonic() + timeout
        async with self._new:
            while True:
                while index < len(self.messages):
                    message = self.messages[index]
                    index += 1
                    if predicate(message):
                        return message
                if self._closed is not None:
                    raise ConnectionError(f"viser connection closed while waiting: {self._closed}")
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    raise TimeoutError(f"no matching viser message within {timeout} s ({len(self.messages)} seen)")
                with contextlib.suppress(asyncio.TimeoutError):
                    await asyncio.wait_for(self._new.wait(), remaining)

    async def wait_until(self, condition: Callable[["WireClient"], bool], *, timeout: float = 10.0) -> None:
        """Wait until ``condition(self)`` holds (checked after every received frame)."""
        deadline = time.monotonic() + timeout
        async with self._new:
            while not condition(self):
                if self._closed is not None:
                    raise ConnectionError(f"viser connection closed while waiting: {self._closed}")
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    raise TimeoutError(f"condition not met within {timeout} s ({len(self.messages)} messages seen)")
                with contextlib.suppress(asyncio.TimeoutError):
                    await asyncio.wait_for(self._new.wait(), remaining)

    async def replay_done(self, *, timeout: float = 20.0) -> None:
        """Wait for viser's ``ReplayDoneMessage``: the persistent scene/GUI backlog has arrived."""
        await self.wait_for(lambda m: m.get("type") == "ReplayDoneMessage", timeout=timeout)
