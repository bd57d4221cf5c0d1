"""app.viser_internals: each shortcut gives viser's own answer (checked against viser's public
behaviour on a real server), and the self-test says the fast path is on for this viser."""

from __future__ import annotations

import typing

import pytest

viser = pytest.importorskip("viser")

from app import viser_internals  # noqa: E402


@pytest.fixture(scope="module")
def server():
    s = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    yield s
    s.stop()


@pytest.fixture
def wire_loop(server):
    """An asyncio loop in a thread for wire clients of ``server``: ``(loop, stack, url)``; the
    clients entered into ``stack`` are closed and the loop stopped after the test."""
    import asyncio  # noqa: PLC0415
    import contextlib  # noqa: PLC0415
    import threading  # noqa: PLC0415

    loop = asyncio.new_event_loop()
    thread = threading.Thread(target=loop.run_forever, daemon=True)
    thread.start()
    stack = contextlib.AsyncExitStack()
    try:
        yield loop, stack, f"http://127.0.0.1:{server.get_port()}"
    finally:
        asyncio.run_coroutine_threadsafe(stack.aclose(), loop).result(30)
        loop.call_soon_threadsafe(loop.stop)
        thread.join(5)


def test_self_test_reports_fast_path_on(server):
    result = viser_internals.self_test(server)
    assert result.on, result
    assert result.hints


def test_prop_hints_are_typing_get_type_hints_evaluated_once_per_class(server):
    assert viser_internals.cache_prop_hints()
    assert viser_internals.cache_prop_hints()  # idempotent
    a = server.scene.add_frame("/hints_a", show_axes=False)
    b = server.scene.add_frame("/hints_b", show_axes=True)
    slider = server.gui.add_slider("hints", min=0.0, max=1.0, step=0.1, initial_value=0.5)
    try:
        assert a._prop_hints == typing.get_type_hints(type(a._impl.props))
        assert slider._prop_hints == typing.get_type_hints(type(slider._impl.props))
        assert a._prop_hints is b._prop_hints  # one dict per props class
        # setting attributes still casts and validates through those hints
        a.visible = False
        b.axes_length = 2
        slider.value = 0.7
        assert a.visible is False and b.axes_length == 2.0 and slider.value == pytest.approx(0.7)
    finally:
        a.remove(), b.remove(), slider.remove()




def test_one_wake_holds_every_tabs_messages_and_delivers_them_all_at_the_end(server, wire_loop):
    """Messages queued inside ``one_wake`` for several tabs wait (like ``client.atomic()``) and all
    arrive once it ends; nested ``client.atomic()`` blocks inside are fine."""
    import asyncio  # noqa: PLC0415
    import time  # noqa: PLC0415

    from tests.support.viser_wire import WireClient  # noqa: PLC0415

    made = []
    server.on_client_connect(lambda c: made.append((c, c.gui.add_slider("held", min=0.0, max=10.0, step=1.0,
                                                                          initial_value=0.0))))
    loop, stack, url = wire_loop

    async def open_two():
        clients = [await stack.enter_async_context(WireClient.connect(url)) for _ in range(2)]
        for c in clients:
            await c.wait_until(lambda cl: "held" in cl.labels("GuiSliderMessage"), timeout=30)
        return clients

    wire = asyncio.run_coroutine_threadsafe(open_two(), loop).result(60)
    tabs = [c for c, _ in made]
    sliders = [s for _, s in made]
    uuids = [w.uuid_of("held") for w in wire]

    def values():
        return [w.value_of(u) for w, u in zip(wire, uuids)]

    with viser_internals.one_wake(tabs):
        for tab, s in zip(tabs, sliders):
            with tab.atomic():
                s.value = 7.0
        time.sleep(0.3)  # viser's window is 1/60 s: anything not held would have gone out by now
        held = values()
    assert held == [0.0, 0.0], held
    for w, u in zip(wire, uuids):
        asyncio.run_coroutine_threadsafe(w.wait_until(lambda cl, u=u: cl.value_of(u) == 7.0, timeout=30),
                                         loop).result(40)
    assert values() == [7.0, 7.0]
    # the tabs' own message groups work as before afterwards
    with tabs[0].atomic():
        sliders[0].value = 3.0
    asyncio.run_coroutine_threadsafe(wire[0].wait_until(lambda cl: cl.value_of(uuids[0]) == 3.0, timeout=30),
                                     loop).result(40)


def test_one_wake_falls_back_to_each_clients_own_message_group():
    """On a viser laid out differently (no per-tab buffer to hold) every client's ``atomic()`` is
    entered for the block and left at its end, in the same way."""
    import contextlib  # noqa: PLC0415

    log = []

    class Client:
        def __init__(self, name):
            self.name = name

        @contextlib.contextmanager
        def atomic(self):
            log.append(("enter", self.name))
            yield
            log.append(("exit", self.name))

    with viser_internals.one_wake([Client("a"), Client("b")]):
        log.append("body")
    assert log[:2] == [("enter", "a"), ("enter", "b")] and log[2] == "body"
    assert sorted(log[3:]) == [("exit", "a"), ("exit", "b")]


def _queued(make_message):
    """A queue that records what it is given, and the message factory's messages."""
    sent = []
    return sent, sent.append, make_message


def test_fast_pose_setters_skip_and_send_as_np_allclose_decides():
    """Random pose vectors near and far from the current one: the fast setter sends a message (and
    writes the vector) exactly when viser's own, with ``np.allclose``, does."""
    import numpy as np  # noqa: PLC0415
    from viser import _scene_handles  # noqa: PLC0415

    assert viser_internals.fast_pose_setters()
    assert viser_internals.fast_pose_setters()  # idempotent
    fast = _scene_handles._set_pose_vector
    theirs = fast.viser_original
    rng = np.random.default_rng(7)
    decisions = []
    for _ in range(400):
        length = int(rng.choice([3, 4]))
        old = rng.normal(size=length) * rng.choice([1e-9, 1.0, 1e3])
        step = rng.choice([0.0, 1e-12, 1e-9, 1e-7, 1e-5, 1e-3, 1.0])
        new = old + step * rng.normal(size=length) * np.abs(old).max()
        if rng.random() < 0.05:
            new[0] = np.nan
        results = []
        for fn in (fast, theirs):
            current = old.copy()
            sent = []
            fn(current, tuple(float(x) for x in new), length, sent.append, lambda v: ("pose", v))
            results.append((len(sent), np.array_equal(current, old, equal_nan=True)))
        assert results[0] == results[1], (old, new, results)
        decisions.append(results[0][0])
    assert 0 < sum(decisions) < len(decisions)  # both outcomes were tried


def test_fast_prop_casts_give_viser_s_answers(server):
    """The faster ``_cast_value_recursive`` returns what viser's own returns for the hints of real
    GUI and scene props, and assigning through it still casts (float32 points, uint8 colours)."""
    import numpy as np  # noqa: PLC0415
    from viser import _assignable_props_api  # noqa: PLC0415

    assert viser_internals.fast_prop_casts()
    fast = _assignable_props_api.AssignablePropsBase._cast_value_recursive
    theirs = fast.viser_original
    frame = server.scene.add_frame("/casts_frame", show_axes=False)
    segments = server.scene.add_line_segments("/casts_lines", np.zeros((1, 2, 3)), (10, 20, 30))
    slider = server.gui.add_slider("casts", min=0.0, max=1.0, step=0.1, initial_value=0.5)
    try:
        values = {float: 2, int: 3, str: "x", bool: True}
        for handle in (frame, segments, slider):
            for name, hint in handle._prop_hints.items():
                for value in (values.get(hint, None), (1.0, 2.0), np.ones((2, 3)), "text"):
                    try:
                        expected = theirs(handle, hint, value, name)
                    except Exception:  # noqa: BLE001 - a value this hint cannot take: skip it
                        continue
                    got = fast(handle, hint, value, name)
                    assert type(got) is type(expected), (name, hint, value)
                    if isinstance(got, np.ndarray):
                        assert got.dtype == expected.dtype
                        assert np.array_equal(got, expected, equal_nan=got.dtype.kind == "f")
                    else:
                        assert np.array_equal(np.asarray(got, dtype=object), np.asarray(expected, dtype=object))
        segments.points = [[[0, 0, 0], [1, 2, 3]]]
        segments.colors = np.array([[[200, 10, 10], [200, 10, 10]]])
        assert segments.points.dtype == np.float32 and segments.points[0, 1].tolist() == [1.0, 2.0, 3.0]
        assert segments.colors.dtype == np.uint8
    finally:
        frame.remove(), segments.remove(), slider.remove()


def test_fast_serialization_gives_viser_s_bytes(server):
    """Every message of a scene and a GUI like a tab's (frames, a mesh, labels, lines, sliders,
    dropdowns, HTML, folders, tabs, and updates to them) serializes to the same bytes, and the same
    binary buffers, through the faster ``_prepare_for_serialization`` and ``as_serializable_dict``
    as through viser's own."""
    import numpy as np  # noqa: PLC0415
    from viser.infra import _messages as wire  # noqa: PLC0415

    assert viser_internals.fast_serialization()
    assert viser_internals.fast_serialization()  # idempotent
    fast = wire._prepare_for_serialization
    assert fast.__name__ == "_fast_prepare_for_serialization"
    whole = wire.Message.as_serializable_dict
    assert whole.__name__ == "_fast_as_serializable_dict"
    made = [
        server.scene.add_frame("/ser/frame", axes_length=0.2, position=(0.1, 0.2, 0.3), wxyz=(0.0, 1.0, 0.0, 0.0)),
        server.scene.add_mesh_simple("/ser/frame/mesh", np.random.default_rng(0).random((8, 3), dtype=np.float32),
                                     np.arange(12, dtype=np.uint32).reshape(4, 3) % 8, color=(200, 10, 10)),
        server.scene.add_label("/ser/frame/label", "z₁ (α = 90°)"),
        server.scene.add_line_segments("/ser/lines", np.zeros((2, 2, 3)), (10, 20, 30), thickness=3.0),
        server.gui.add_slider("q1 [deg]", min=-180.0, max=180.0, step=0.1, initial_value=-90.0),
        server.gui.add_dropdown("Robot", ("ur5", "2r"), initial_value="2r"),
        server.gui.add_html("<b>det J</b> = 0.00"),
        server.gui.add_checkbox("Frames", True),
        server.gui.add_text("Your name", ""),
    ]
    folder = server.gui.add_folder("Folder", expand_by_default=False)
    tabs = server.gui.add_tab_group()
    with tabs.add_tab("Lesson"):
        made.append(server.gui.add_button("Check", color="green"))
    made[0].visible = False
    made[4].value = 12.5
    made[6].content = "<b>det J</b> = 1.25"
    buffer = server._websock_server._broadcast_buffer
    with buffer.buffer_lock:
        messages = list(buffer.message_from_id.values())
    assert len(messages) >= 12
    try:
        kinds = _serialized_kinds_as_viser_s(messages)
    finally:
        for handle in reversed(made):
            handle.remove()
        folder.remove(), tabs.remove()
    assert {"FrameMessage", "MeshMessage", "LabelMessage", "GuiSliderMessage", "GuiHtmlMessage"} <= kinds


def _serialized_kinds_as_viser_s(messages) -> set[str]:
    """Assert that each of ``messages`` serializes through the installed fast path to the bytes and
    binary buffers of viser's own ``as_serializable_dict`` and ``_prepare_for_serialization``;
    returns the message types seen."""
    import msgspec  # noqa: PLC0415
    from viser.infra import _messages as wire  # noqa: PLC0415

    fast = wire._prepare_for_serialization
    whole = wire.Message.as_serializable_dict
    kinds = set()
    for message in messages:
        mine_buffers, their_buffers = [], []
        mine = msgspec.msgpack.encode(whole(message, mine_buffers))
        wire._prepare_for_serialization = fast.viser_original
        try:
            expected = msgspec.msgpack.encode(whole.viser_original(message, their_buffers))
        finally:
            wire._prepare_for_serialization = fast
        assert mine == expected, type(message).__name__
        assert [bytes(b) for b in mine_buffers] == [bytes(b) for b in their_buffers]
        kinds.add(type(message).__name__)
    return kinds


def test_a_ur5_tab_s_messages_serialize_as_viser_s(wire_loop, monkeypatch):
    """Every message the app sends a real UR5 tab as it connects (its whole GUI and scene)
    serializes to viser's own bytes and binary buffers through the fast ``as_serializable_dict``."""
    import asyncio  # noqa: PLC0415

    from viser.infra import _messages as wire  # noqa: PLC0415

    from app.server import start  # noqa: PLC0415
    from tests.support import wire_load  # noqa: PLC0415

    app = start("127.0.0.1", 0, "ur5")
    try:
        ours = wire.Message.as_serializable_dict
        assert ours.__name__ == "_fast_as_serializable_dict"
        sent = []

        def recording(message, binary_buffers=None):
            sent.append(message)
            return ours(message, binary_buffers)

        monkeypatch.setattr(wire.Message, "as_serializable_dict", recording)
        loop, stack, _url = wire_loop
        url = f"http://127.0.0.1:{app.server.get_port()}"

        async def connect():
            client = await stack.enter_async_context(wire_load.TimedClient.connect(url))
            await wire_load.wait_sliders(client, 6, timeout=60.0)
            await wire_load.show_tab(client, "Lesson")  # as a page that has loaded: its frame labels come
            return client

        client = asyncio.run_coroutine_threadsafe(connect(), loop).result(120)
        # The build, and the frame labels after it, wait for the app's start-up warm-up (the lessons).
        labels = client.wait_until(lambda cl: sum(m.get("type") == "LabelMessage" for m in cl.messages) >= 7, timeout=120)
        asyncio.run_coroutine_threadsafe(labels, loop).result(130)
        asyncio.run_coroutine_threadsafe(wire_load.wait_built([client]), loop).result(120)
        monkeypatch.setattr(wire.Message, "as_serializable_dict", ours)
        kinds = _serialized_kinds_as_viser_s(sent)
        assert viser_internals.serializes_as_viser(sent)
        assert {"MeshMessage", "FrameMessage", "LabelMessage", "GuiSliderMessage", "GuiDropdownMessage",
                "SetSceneNodeVisibilityMessage", "SetPositionMessage", "GuiHtmlMessage"} <= kinds, kinds
        assert sum(type(m).__name__ == "MeshMessage" and m.name.startswith("/robots/ur5/") for m in sent) == 24
    finally:
        app.shutdown()


def test_gui_ids_are_unique_and_shaped_like_uuids(server):
    """Counted GUI ids: a thousand in a row are distinct, each parses as a version-4 UUID, and a new
    widget gets one."""
    import uuid  # noqa: PLC0415

    from viser import _gui_handles  # noqa: PLC0415

    assert viser_internals.fast_gui_ids()
    assert viser_internals.fast_gui_ids()  # idempotent
    ids = [_gui_handles._make_uuid() for _ in range(1000)]
    assert len(set(ids)) == len(ids)
    assert all(uuid.UUID(i).version == 4 and str(uuid.UUID(i)) == i for i in ids)
    slider = server.gui.add_slider("ids", min=0.0, max=1.0, step=0.1, initial_value=0.5)
    try:
        wire_id = viser_internals.gui_uuid(slider)
        assert wire_id not in ids and wire_id[:24] == ids[0][:24]
    finally:
        slider.remove()


def test_shared_meshes_arrive_whole_and_every_tab_points_at_the_one_copy(server, monkeypatch, wire_loop):
    """Two tabs get a mesh through ``add_shared_meshes``: each browser receives the real vertices
    and faces (not the one-triangle stand-in the node is made with), and both tabs' handles hold the
    very arrays made once."""
    import asyncio  # noqa: PLC0415
    import functools  # noqa: PLC0415

    import numpy as np  # noqa: PLC0415

    from tests.support import viser_wire  # noqa: PLC0415

    monkeypatch.setattr(viser_wire, "decode_frame", functools.partial(viser_wire.decode_frame, resolve_buffers=True))
    rng = np.random.default_rng(7)
    vertices = rng.random((40, 3), dtype=np.float32)
    faces = rng.integers(0, 40, size=(25, 3)).astype(np.uint32)
    vertices.flags.writeable = faces.flags.writeable = False
    handles = []
    server.on_client_connect(lambda c: handles.extend(viser_internals.add_shared_meshes(
        c.scene, [("/shared/part", vertices, faces, {"color": (10, 200, 10), "position": (0.0, 0.0, 0.5)})])))
    loop, stack, url = wire_loop

    def mesh_of(client):
        found = [m for m in client.messages if m.get("type") == "MeshMessage" and m.get("name") == "/shared/part"]
        return found[-1] if found else None

    async def open_two():
        clients = [await stack.enter_async_context(viser_wire.WireClient.connect(url)) for _ in range(2)]
        for c in clients:
            await c.wait_until(lambda cl: mesh_of(cl) is not None, timeout=30)
        return clients

    wire = asyncio.run_coroutine_threadsafe(open_two(), loop).result(60)
    for c in wire:
        props = mesh_of(c)["props"]
        assert np.array_equal(np.asarray(props["vertices"]).reshape(-1, 3), vertices)
        assert np.array_equal(np.asarray(props["faces"]).reshape(-1, 3), faces)
        assert not any(m.get("name") == "/shared/part" and m.get("type") != "MeshMessage"
                       and "vertices" in m.get("updates", {}) for m in c.messages)  # no second send
    assert len(handles) == 2
    for h in handles:
        assert h._impl.props.vertices is vertices and h._impl.props.faces is faces


def test_connections_share_one_compressor_per_thread_and_every_tab_still_decodes_its_own(server, wire_loop):
    """With ``shared_compressors`` viser's connections (all in its event-loop thread) compress with
    one zstd compressor: two tabs each get a large, different HTML block whole (decoded by the
    test's own wire client), and a compressor asked for from another thread is another one."""
    import asyncio  # noqa: PLC0415
    import random  # noqa: PLC0415
    import threading  # noqa: PLC0415

    from viser.infra import _infra  # noqa: PLC0415

    from tests.support.viser_wire import WireClient  # noqa: PLC0415

    assert viser_internals.shared_compressors()
    assert viser_internals.shared_compressors()  # idempotent
    here = _infra.zstandard.ZstdCompressor(level=1)
    assert _infra.zstandard.ZstdCompressor(level=1) is here
    elsewhere = []
    t = threading.Thread(target=lambda: elsewhere.append(_infra.zstandard.ZstdCompressor(level=1)))
    t.start()
    t.join()
    assert elsewhere[0] is not here
    assert _infra.zstandard.ZstdCompressor(level=12, threads=-1) is not here  # other arguments: zstandard's own
    rng = random.Random(12)
    texts = ["".join(rng.choice("abcdefghij <>/=") for _ in range(120_000)) for _ in range(2)]
    served = []

    def build(client) -> None:
        served.append(client)
        client.gui.add_html(texts[len(served) - 1])

    server.on_client_connect(build)
    loop, stack, url = wire_loop

    def html_of(client):
        found = [m["props"]["content"] for m in client.messages if m.get("type") == "GuiHtmlMessage"]
        return found[-1] if found else None

    async def open_two():
        clients = []
        for _ in range(2):  # one after the other, so that tab k gets texts[k]
            clients.append(await stack.enter_async_context(WireClient.connect(url)))
            await clients[-1].wait_until(lambda cl: html_of(cl) is not None, timeout=30)
        return clients

    wire = asyncio.run_coroutine_threadsafe(open_two(), loop).result(60)
    assert [html_of(c) for c in wire] == texts


def test_a_window_with_large_arrays_goes_as_fragments_and_arrives_whole(server, monkeypatch, wire_loop):
    """With ``fragmented_sends`` a tab's window that carries a large mesh is sent as websocket
    fragments (the large arrays uncopied); the tab's client gets every array exactly, and the small
    windows after it (a pose) still arrive."""
    import asyncio  # noqa: PLC0415
    import functools  # noqa: PLC0415

    import numpy as np  # noqa: PLC0415

    from tests.support import viser_wire  # noqa: PLC0415

    assert viser_internals.fragmented_sends()
    assert viser_internals.fragmented_sends()  # idempotent
    sent_as = []
    fragments = viser_internals._fragments
    monkeypatch.setattr(viser_internals, "_fragments", lambda parts: sent_as.append(fragments(parts)) or sent_as[-1])
    monkeypatch.setattr(viser_wire, "decode_frame", functools.partial(viser_wire.decode_frame, resolve_buffers=True))
    rng = np.random.default_rng(11)
    big_v = rng.random((30_000, 3), dtype=np.float32)                      # 360 KB
    big_f = rng.integers(0, 30_000, size=(20_000, 3)).astype(np.uint32)    # 240 KB
    small_v = rng.random((5, 3), dtype=np.float32)
    small_f = np.array([[0, 1, 2], [2, 3, 4]], np.uint32)
    nodes = []

    def build(client) -> None:
        nodes.append(client.scene.add_mesh_simple("/frag/big", big_v, big_f))
        client.scene.add_mesh_simple("/frag/small", small_v, small_f)

    server.on_client_connect(build)
    loop, stack, url = wire_loop

    def mesh_of(client, name):
        found = [m for m in client.messages if m.get("type") == "MeshMessage" and m.get("name") == name]
        return found[-1]["props"] if found else None

    async def open_one():
        client = await stack.enter_async_context(viser_wire.WireClient.connect(url))
        await client.wait_until(lambda cl: mesh_of(cl, "/frag/big") is not None and mesh_of(cl, "/frag/small")
                                is not None, timeout=30)
        nodes[-1].position = (0.25, 0.5, 0.75)  # a small window afterwards, in one frame
        await client.wait_until(lambda cl: any(m.get("type") == "SetPositionMessage" and m.get("name") == "/frag/big"
                                               for m in cl.messages), timeout=30)
        return client

    client = asyncio.run_coroutine_threadsafe(open_one(), loop).result(60)
    for name, v, f in (("/frag/big", big_v, big_f), ("/frag/small", small_v, small_f)):
        props = mesh_of(client, name)
        assert np.array_equal(np.asarray(props["vertices"]).reshape(-1, 3), v), name
        assert np.array_equal(np.asarray(props["faces"]).reshape(-1, 3), f), name
    assert sent_as, "the window with the large mesh was joined, not fragmented"
    sizes = [len(memoryview(p).cast("B")) for p in sent_as[0]]
    assert {big_v.nbytes, big_f.nbytes} <= set(sizes), sizes  # the large arrays as fragments of their own
    assert all(any(len(memoryview(p).cast("B")) >= viser_internals.FRAGMENT_BYTES for p in parts) for parts in sent_as)


def test_set_node_pose_sends_only_the_part_of_the_pose_that_changed(server):
    """A frame turned in place (a revolute joint with a_i = 0) gets one orientation message and no
    position message; a move gets both; the handle reads the new pose either way."""
    import numpy as np  # noqa: PLC0415

    node = server.scene.add_frame("/pose_parts", show_axes=False, position=(0.1, 0.2, 0.3))
    buffer = server.scene._websock_interface.get_message_buffer()

    def sent_after(start: int) -> list[str]:
        with buffer.buffer_lock:
            return [type(m).__name__ for i, m in sorted(buffer.message_from_id.items())
                    if i >= start and getattr(m, "name", None) == "/pose_parts"]

    try:
        turn = (np.cos(0.3), 0.0, 0.0, np.sin(0.3))
        start = buffer.message_counter
        assert viser_internals.set_node_pose(node, turn, (0.1, 0.2, 0.3))
        assert sent_after(start) == ["SetOrientationMessage"]
        start = buffer.message_counter
        assert viser_internals.set_node_pose(node, turn, (0.4, 0.2, 0.3))
        assert sent_after(start) == ["SetPositionMessage"]
        start = buffer.message_counter
        assert viser_internals.set_node_pose(node, (1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
        assert sorted(sent_after(start)) == ["SetOrientationMessage", "SetPositionMessage"]
        assert node.wxyz.tolist() == [1.0, 0.0, 0.0, 0.0] and node.position.tolist() == [0.0, 0.0, 0.0]
    finally:
        node.remove()


def test_behind_says_whether_a_tab_has_yet_to_take_what_was_queued_for_it(server, wire_loop):
    """``behind(client)`` is True while a message queued for the tab waits (here: held in a message
    group), False once viser's event loop has taken everything for sending, and False for a tab
    whose connection has gone."""
    import asyncio  # noqa: PLC0415
    import time  # noqa: PLC0415
    import warnings  # noqa: PLC0415

    from tests.support.viser_wire import WireClient  # noqa: PLC0415

    made = []
    server.on_client_connect(lambda c: made.append((c, c.gui.add_slider("lag", min=0.0, max=10.0, step=1.0,
                                                                          initial_value=0.0))))
    loop, stack, url = wire_loop

    def until(condition, timeout: float = 20.0) -> bool:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline and not condition():
            time.sleep(0.02)
        return condition()

    async def open_one():
        wire = await stack.enter_async_context(WireClient.connect(url))
        await wire.wait_until(lambda cl: "lag" in cl.labels("GuiSliderMessage"), timeout=30)
        return wire

    wire = asyncio.run_coroutine_threadsafe(open_one(), loop).result(60)
    tab, slider = made[-1]
    assert until(lambda: not viser_internals.behind(tab)), "caught up after connecting"
    with tab.atomic():
        slider.value = 4.0
        assert viser_internals.behind(tab)
    assert until(lambda: not viser_internals.behind(tab))
    uuid = wire.uuid_of("lag")
    asyncio.run_coroutine_threadsafe(wire.wait_until(lambda cl: cl.value_of(uuid) == 4.0, timeout=30), loop).result(40)
    asyncio.run_coroutine_threadsafe(stack.aclose(), loop).result(30)
    assert until(lambda: tab.client_id not in server.get_clients())
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        slider.value = 5.0  # queued on a closed connection: viser warns, nothing is sent
    assert not viser_internals.behind(tab)


def test_show_gui_value_sends_the_value_like_viser_without_running_the_callbacks(server):
    """``show_gui_value`` queues the same ``GuiUpdateMessage`` as ``handle.value = v`` and leaves the
    handle reading ``v``, but the slider's own update callback does not run; an unchanged value
    sends nothing; a button falls back to viser's setter."""
    slider = server.gui.add_slider("shown", min=0.0, max=90.0, step=0.5, initial_value=10.0)
    ran = []
    slider.on_update(lambda event: ran.append(event.target.value))
    buffer = server.gui._websock_interface.get_message_buffer()

    def updates_after(start: int) -> list[dict]:
        with buffer.buffer_lock:
            return [m.updates for i, m in sorted(buffer.message_from_id.items())
                    if i >= start and type(m).__name__ == "GuiUpdateMessage" and m.uuid == slider._impl.uuid]

    try:
        start = buffer.message_counter
        slider.value = 20.0  # viser's own setter: one update, and the callback runs
        theirs = updates_after(start)
        assert ran == [20.0]
        start = buffer.message_counter
        assert viser_internals.show_gui_value(slider, 35)  # an int for a float slider: cast as viser does
        mine = updates_after(start)
        assert mine == [{"value": 35.0}] and type(mine[0]["value"]) is float and len(theirs) == 1
        assert slider.value == 35.0 and ran == [20.0]
        start = buffer.message_counter
        assert viser_internals.show_gui_value(slider, 35.0)
        assert updates_after(start) == []
        button = server.gui.add_button("pressed")
        assert not viser_internals.show_gui_value(button, True)
    finally:
        slider.remove()
