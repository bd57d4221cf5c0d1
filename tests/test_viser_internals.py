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




def test_one_wake_holds_every_tabs_messages_and_delivers_them_all_at_the_end(server):
    """Messages queued inside ``one_wake`` for several tabs wait (like ``client.atomic()``) and all
    arrive once it ends; nested ``client.atomic()`` blocks inside are fine."""
    import asyncio  # noqa: PLC0415
    import contextlib  # noqa: PLC0415
    import threading  # noqa: PLC0415
    import time  # noqa: PLC0415

    from tests.support.viser_wire import WireClient  # noqa: PLC0415

    made = []
    server.on_client_connect(lambda c: made.append((c, c.gui.add_slider("held", min=0.0, max=10.0, step=1.0,
                                                                          initial_value=0.0))))
    loop = asyncio.new_event_loop()
    thread = threading.Thread(target=loop.run_forever, daemon=True)
    thread.start()
    stack = contextlib.AsyncExitStack()
    url = f"http://127.0.0.1:{server.get_port()}"

    async def open_two():
        clients = [await stack.enter_async_context(WireClient.connect(url)) for _ in range(2)]
        for c in clients:
            await c.wait_until(lambda cl: "held" in cl.labels("GuiSliderMessage"), timeout=30)
        return clients

    try:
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
    finally:
        asyncio.run_coroutine_threadsafe(stack.aclose(), loop).result(30)
        loop.call_soon_threadsafe(loop.stop)
        thread.join(5)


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
