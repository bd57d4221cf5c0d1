"""The raw websocket client speaks viser's protocol: checked against a real viser server in-process.

Reference values: the bare server's documented pose formula and home pose, viser's documented frame
layout (``viser/infra/_infra.py``) and its version check.  No browser needed (not marked ``browser``).
"""

from __future__ import annotations

import asyncio
import concurrent.futures
import math

import numpy as np
import pytest
import zstandard

from tests.support import bare_viser, viser_wire


def _run(coroutine):
    """``asyncio.run`` in a fresh thread: safe even where another library runs a loop in this one."""
    with concurrent.futures.ThreadPoolExecutor(1) as pool:
        return pool.submit(asyncio.run, coroutine).result()


@pytest.fixture
def bare():
    server = bare_viser.start()
    try:
        yield server
    finally:
        server.close()


def test_decode_frame_reads_viser_layout_with_aligned_buffers():
    import msgpack

    inner = msgpack.packb(
        {"messages": [{"type": "X", "points": {"__binary_index": 0, "dtype": "<f4"}}], "timestampSec": 1.5,
         "binaryBufferLengths": [12]}
    )
    compressed = zstandard.ZstdCompressor(level=1).compress(inner)
    points = np.array([1.0, -2.0, 3.5], dtype="<f4")
    head = len(inner).to_bytes(8, "little") + len(compressed).to_bytes(8, "little") + compressed
    frame = head + b"\0" * ((8 - len(head) % 8) % 8) + points.tobytes()
    messages, stamp = viser_wire.decode_frame(frame, resolve_buffers=True)
    assert stamp == 1.5
    np.testing.assert_array_equal(messages[0]["points"], points)


def test_client_registers_sees_sliders_and_moves_one(bare):
    async def scenario():
        async with viser_wire.WireClient.connect(bare.url) as client:
            await client.wait_until(lambda c: len(c.elements("GuiSliderMessage")) == 6)
            labels = client.labels("GuiSliderMessage")
            assert labels == [f"{label} [deg]" for label in bare_viser.JOINT_LABELS]
            uuid = client.slider_uuid("q5 (wrist 2) [deg]")
            assert client.value_of(uuid) == pytest.approx(bare_viser.HOME_DEG[4])
            # the home pose is sent after the sliders: read it first, so the move's pose is the next one
            home = await client.wait_for(lambda m: m["type"] == "SetOrientationMessage" and m["name"] == "/tool")
            home_half = math.radians(bare_viser.HOME_DEG[4]) / 2
            assert home["wxyz"] == pytest.approx([math.cos(home_half), 0.0, math.sin(home_half), 0.0])

            start = len(client.messages)
            await client.set_value(uuid, 30.0)
            pose = await client.wait_for(
                lambda m: m["type"] == "SetOrientationMessage" and m["name"] == "/tool", start=start
            )
            half = math.radians(30.0) / 2  # bare_viser turns /tool about y by q5
            assert pose["wxyz"] == pytest.approx([math.cos(half), 0.0, math.sin(half), 0.0])
            readouts = []   # the readout after the move (the home readout may still be arriving)
            await client.wait_for(lambda m: m["type"] == "GuiUpdateMessage" and "content" in m["updates"]
                                  and (readouts.append(m["updates"]["content"]) or "sin q5 = 0.50" in readouts[-1]),
                                  start=start)
            assert "sin q5 = 0.50" in readouts[-1], readouts

    _run(scenario())


def test_wrong_protocol_version_is_refused(bare):
    import websockets

    async def scenario():
        async with websockets.connect(viser_wire.ws_url(bare.url), subprotocols=["viser-v0.0.0"]) as ws:
            with pytest.raises(websockets.ConnectionClosed) as closed:
                await ws.recv()
            return closed.value.rcvd.code

    assert _run(scenario()) == 1002
