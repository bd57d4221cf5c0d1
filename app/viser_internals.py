"""THE ONE MODULE THAT USES viser's PRIVATE INTERNALS (viser 1.1.x).  Nothing else in app/ may.

Shortcuts, each with a fallback to viser's public API when this viser is laid out
differently, and a start-up self-test (:func:`self_test`, run by ``app.server.start``) that logs
clearly whether the fast path is on:

* :func:`set_node_pose` - a scene node's pose without viser's per-setter cast and ``np.allclose``
  (~30 us each, the bulk of a follower's update): writes ``handle._impl.wxyz/position`` and queues
  ``SetOrientationMessage`` / ``SetPositionMessage`` through ``_impl.api._queue_scene_message``.
* :func:`show_gui_value` - a GUI input shows a value the server chose (a follower's joint slider
  at the presenter's pose) without running the input's own update callbacks, which viser runs
  for every assignment (the app's slider callback, guarded, only to return at once: ~15 % of the
  presenter's broadcaster with 200 followers): writes ``handle._impl.value`` and queues
  ``GuiUpdateMessage`` as viser's setter does.
* :func:`add_shared_meshes` - a tab's meshes use the arrays made once for every tab (viser copies
  them twice per node: ~1.4 MB per UR5 tab): each is made with a one-triangle stand-in, then its
  ``_impl.props`` and its still-queued ``MeshMessage`` get the shared arrays.
* :func:`gui_uuid` - the wire id of a GUI element (``handle._impl.uuid``), which the browser puts
  in ``<label for=...>``: the classroom view masks the presenter token's field by it.
* :func:`cache_prop_hints` - viser evaluates the type hints of a handle's props class once per
  handle (``typing.get_type_hints``, a few hundred handles per UR5 tab: half the server's CPU to
  connect a tab); this caches them once per class (``AssignablePropsBase._prop_hints``).
* :func:`fast_pose_setters` - viser's scene-node pose setters compare the new pose with the old
  one by ``np.allclose`` (~20 us each, twice per node made: a fifth of the server's CPU to build a
  tab); this compares the 3 or 4 numbers in Python, with ``np.allclose``'s tolerances
  (``_scene_handles._set_pose_vector``).
* :func:`fast_prop_casts` - viser casts every assigned GUI/scene property by its type hint, and
  builds four ``npt.NDArray[...]`` aliases to compare the hint with on each call (~10 % of the
  server's CPU to build a tab); this builds them once and returns a plain-class hint's value at once
  (``AssignablePropsBase._cast_value_recursive``, same answers: checked by the self-test).
* :func:`fast_serialization` - viser prepares every field of every message it sends through
  nine type tests (``_messages._prepare_for_serialization``, ~14 % of the server's CPU while a class
  connects); this answers a str / None / bool / int / float field by one lookup of its type hint,
  and ``Message.as_serializable_dict`` walks a plan made once per message class, a props object's
  plain fields answered at once too (:func:`serializes_as_viser` checks it against viser's own).
* :func:`fast_gui_ids` - viser's GUI ids are ``str(uuid.uuid4())`` (a system call each); this counts
  them after one random uuid4 prefix per process.
* :func:`shared_compressors` - viser makes a zstd compressor for every tab's connection, whose
  workspace grows to fit the largest window it ever compressed (a tab's build: ~0.3-1 MB each,
  kept while the tab is open: most of a tab's memory outside Python's heap); this gives every
  connection served by one thread the same compressor (``_infra.zstandard.ZstdCompressor``).
* :func:`fragmented_sends` - viser joins each window of messages into one bytes object and websockets
  copies it again into its frame (two fresh ~2 MB blocks per UR5 tab, a quarter of the server's CPU
  while a class connects); a window with large arrays goes out as websocket fragments instead
  (``_infra._message_producer``, repeated with that one change; the browser reassembles them).
* :func:`one_wake` - groups the messages queued for many tabs (the presenter's broadcaster
  drawing every follower) and wakes viser's event loop once for all of them, instead of once per
  tab (each wake is a ``call_soon_threadsafe``: a write to the loop's self-pipe, ~10 % of the
  server's samples with 200 followers): holds each tab's ``AsyncMessageBuffer.atomic_counter``
  and releases them together.
* :func:`behind` - whether a tab's connection has yet to take messages queued for it
  (``AsyncMessageBuffer.generator_cursors``): the presenter's broadcaster skips such a follower
  for a round instead of queueing a pose that would only replace the one still waiting.
* :func:`scene_nodes` - a tab's scene nodes by name (``scene._handle_from_node_name``), so that
  the label layout can compose a label's world position from its ancestors' poses
  (``app.scene.label_spots``).
* :func:`server_stopped` - whether ``server.stop()`` ended viser's event-loop thread
  (``server._websock_server._server_thread``), so our own threads can end with it.
"""

from __future__ import annotations

import contextlib
import functools
import importlib
import logging
import threading
import time
from functools import lru_cache

import numpy as np

__all__ = ["FRAGMENT_BYTES", "FastPath", "add_shared_meshes", "behind", "cache_prop_hints", "fast_gui_ids",
           "fast_pose_setters", "fast_prop_casts", "fast_serialization", "fragmented_sends", "gui_uuid", "one_wake",
           "scene_nodes", "self_test", "serializes_as_viser", "server_stopped", "set_node_pose", "shared_compressors",
           "show_gui_value"]

log = logging.getLogger("app")


@lru_cache(maxsize=None)
def _messages():
    """viser's message classes (None if this viser lays them out differently)."""
    try:
        from viser import _messages  # noqa: PLC0415
    except ImportError:
        return None
    ok = hasattr(_messages, "SetOrientationMessage") and hasattr(_messages, "SetPositionMessage")
    return _messages if ok else None


def set_node_pose(handle, wxyz: tuple[float, ...], position: tuple[float, ...]) -> bool:
    """``handle.wxyz = wxyz; handle.position = position``, fast: the caller has already decided that
    the pose changed, and only a part that differs at all is sent (a revolute joint with a_i = 0
    turns its frame without moving it: one message, not two).  Returns True on the fast path,
    False when it fell back to viser's setters."""
    impl = getattr(handle, "_impl", None)
    queue = getattr(getattr(impl, "api", None), "_queue_scene_message", None)
    messages = _messages()
    if queue is None or messages is None or getattr(impl, "removed", False) \
            or getattr(getattr(impl, "wxyz", None), "shape", None) != (4,) \
            or getattr(getattr(impl, "position", None), "shape", None) != (3,):
        handle.wxyz = wxyz
        handle.position = position
        return False
    if impl.wxyz.tolist() != list(wxyz):
        impl.wxyz[:] = wxyz
        queue(messages.SetOrientationMessage(impl.name, wxyz))
    if impl.position.tolist() != list(position):
        impl.position[:] = position
        queue(messages.SetPositionMessage(impl.name, position))
    return True


def show_gui_value(handle, value) -> bool:
    """``handle.value = value`` for a value the server shows (not one the user chose): the same
    message to the page and the same state in the handle as viser's setter, but the handle's
    update callbacks are not run.  Returns True on the fast path, False when it fell back to
    viser's setter (a button, or a viser laid out differently: the callbacks then run, and the
    caller must ignore them as before)."""
    impl = getattr(handle, "_impl", None)
    interface = getattr(getattr(impl, "gui_api", None), "_websock_interface", None)
    messages = _messages()
    current = getattr(impl, "value", None)
    if interface is None or messages is None or not hasattr(messages, "GuiUpdateMessage") \
            or getattr(impl, "is_button", True) or not isinstance(current, (int, float, str)) or isinstance(current, bool) \
            or not hasattr(impl, "update_timestamp") or not isinstance(getattr(impl, "uuid", None), str):
        handle.value = value
        return False
    value = type(current)(value)
    if value == current:
        return True
    interface.queue_message(messages.GuiUpdateMessage(impl.uuid, {"value": value}))
    impl.value = value
    impl.update_timestamp = time.time()
    return True


def add_shared_meshes(scene, meshes) -> list:
    """Add meshes whose arrays are made once for every tab: ``meshes`` are (name, vertices, faces,
    keyword arguments of ``scene.add_mesh_simple``) tuples, the arrays float32 (V, 3) and uint16 or
    uint32 (F, 3), read-only (viser's setters would widen uint16 indices; the page takes either).  Returns the handles, in order.

    viser copies a mesh's arrays twice for each node it makes (~1.4 MB per UR5 tab, and a compare to
    share them again afterwards).  Here each node is made with a one-triangle stand-in inside one
    message group, then the handle and its still-queued creation message are pointed at the shared
    arrays (``_impl.props`` and the ``MeshMessage`` in the tab's message buffer).  A mesh whose
    message is not found (a viser laid out differently) gets its arrays through viser's setters."""
    interface = getattr(scene, "_websock_interface", None)
    get_buffer = getattr(interface, "get_message_buffer", None)
    if get_buffer is None or not hasattr(interface, "atomic"):
        return [scene.add_mesh_simple(name, vertices, faces, **kwargs) for name, vertices, faces, kwargs in meshes]
    stand_in_vertices = np.eye(3, dtype=np.float32)
    stand_in_faces = np.array([[0, 1, 2]], dtype=np.uint32)
    with interface.atomic():  # nothing is sent before the arrays are swapped in
        handles = [scene.add_mesh_simple(name, stand_in_vertices, stand_in_faces, **kwargs)
                   for name, _vertices, _faces, kwargs in meshes]
        queued = {}
        try:
            buffer = get_buffer()
            with buffer.buffer_lock:
                queued = {m.name: m for m in buffer.message_from_id.values() if type(m).__name__ == "MeshMessage"}
        except (AttributeError, TypeError):
            log.debug("mesh messages not found", exc_info=True)
        for h, (_name, vertices, faces, _kwargs) in zip(handles, meshes):
            impl = getattr(h, "_impl", None)
            message = queued.get(getattr(impl, "name", None))
            if message is not None and _shares(message.props) and _shares(getattr(impl, "props", None)):
                for props in (message.props, impl.props):
                    object.__setattr__(props, "vertices", vertices)
                    object.__setattr__(props, "faces", faces)
            else:
                h.vertices, h.faces = vertices, faces
    return handles


def _shares(props) -> bool:
    """``props`` holds mesh arrays that can be pointed elsewhere."""
    return isinstance(getattr(props, "vertices", None), np.ndarray) and isinstance(getattr(props, "faces", None), np.ndarray)


def gui_uuid(handle) -> str | None:
    """The wire id of a GUI element (the browser labels its input with ``<label for="<uuid>">``),
    or None on a viser laid out differently."""
    uuid = getattr(getattr(handle, "_impl", None), "uuid", None)
    return uuid if isinstance(uuid, str) else None


def scene_nodes(scene) -> dict | None:
    """A snapshot of the scene's nodes, name -> handle (viser ``SceneApi``, e.g. ``client.scene``),
    or None on a viser laid out differently (the labels then keep the anchors they were built with)."""
    nodes = getattr(scene, "_handle_from_node_name", None)
    return dict(nodes) if isinstance(nodes, dict) else None


def cache_prop_hints() -> bool:
    """Evaluate each viser props class's type hints once per process instead of once per handle.

    viser's ``AssignablePropsBase._prop_hints`` is a per-instance ``cached_property`` calling
    ``typing.get_type_hints`` (~150-500 us: every annotation string re-evaluated) the first time an
    attribute of a handle is set; a UR5 tab makes a few hundred handles, so this was about half the
    server's CPU time to connect a tab (py-spy, benchmarks/README.md).  The hints depend on the
    props class only, so one dict per class is the same answer.  Idempotent; returns True when
    installed, False on a viser laid out differently (nothing changed)."""
    try:
        from viser import _assignable_props_api as props_api  # noqa: PLC0415
    except ImportError:
        return False
    base = getattr(props_api, "AssignablePropsBase", None)
    current = getattr(base, "__dict__", {}).get("_prop_hints")
    if isinstance(current, property) and getattr(current.fget, "__name__", "") == "_class_prop_hints":
        return True
    get_type_hints = getattr(props_api, "get_type_hints", None)
    if not isinstance(current, functools.cached_property) or get_type_hints is None:
        return False
    by_class: dict[type, dict] = {}

    def _class_prop_hints(self) -> dict:
        cls = type(self._impl.props)
        hints = by_class.get(cls)
        if hints is None:
            hints = by_class[cls] = get_type_hints(cls)
        return hints

    base._prop_hints = property(_class_prop_hints)
    return True


def _viser_function(module_name: str, name: str, ours: str):
    """``(module, function)``: viser's module-level function ``name`` for an installer to replace;
    True when the one there is already ours (named ``ours``); None when this viser has no such
    module or function (the installer then changes nothing)."""
    try:
        module = importlib.import_module(module_name)
    except ImportError:
        return None
    current = getattr(module, name, None)
    if getattr(current, "__name__", "") == ours:
        return True
    return None if current is None else (module, current)


RTOL, ATOL = 1e-5, 1e-8
"""``np.allclose``'s default tolerances: |new - old| <= ATOL + RTOL |old| counts as unchanged."""


def _pose_unchanged(new, old) -> bool:
    """``np.allclose(new, old)`` for two short vectors of floats, without numpy's per-call overhead.

    >>> _pose_unchanged((1.0, 0.0, 0.0), [1.0 + 1e-9, 0.0, 0.0]), _pose_unchanged((1.0, 0.0, 0.0), [1.001, 0.0, 0.0])
    (True, False)
    """
    return len(new) == len(old) and all(a == b or abs(a - b) <= ATOL + RTOL * abs(b) for a, b in zip(new, old))


def fast_pose_setters() -> bool:
    """Make viser's ``node.wxyz = ...`` / ``node.position = ...`` compare with :func:`_pose_unchanged`
    instead of ``np.allclose`` (the same answer for finite poses: a NaN is never unchanged, as
    there).  viser sets both once per node it makes, so this is a fifth of the server's CPU to build a
    tab (py-spy: ``_set_pose_vector`` 18 % of 60 tabs connecting at once, 13 % in ``allclose``).
    Idempotent; returns True when installed, False on a viser laid out differently (nothing changed)."""
    found = _viser_function("viser._scene_handles", "_set_pose_vector", "_fast_set_pose_vector")
    if found is None or found is True:
        return found is True
    _scene_handles, current = found
    cast_vector = getattr(importlib.import_module("viser._scene_api"), "cast_vector", None)
    if cast_vector is None:
        return False
    import inspect  # noqa: PLC0415

    if list(inspect.signature(current).parameters) != ["current", "value", "length", "queue", "make_message"]:
        return False

    def _fast_set_pose_vector(current, value, length, queue, make_message) -> None:
        value_cast = cast_vector(value, length)
        if _pose_unchanged(value_cast, current.tolist()):
            return
        current[:] = value_cast
        queue(make_message(value_cast))

    _fast_set_pose_vector.viser_original = current  # the tests compare the two
    _scene_handles._set_pose_vector = _fast_set_pose_vector
    return True


def fast_prop_casts() -> bool:
    """Install a faster ``AssignablePropsBase._cast_value_recursive`` (the one viser 1.1 has, with its
    ``npt.NDArray[...]`` hints built once, and a hint that is a plain class - str, float, bool, a
    dataclass - answered at once: no branch of viser's would change such a value).  Idempotent;
    returns True when installed and it gives viser's answers on a sample of hints, False otherwise
    (viser's own is kept)."""
    try:
        import numpy.typing as npt  # noqa: PLC0415
        from viser import _assignable_props_api as props_api  # noqa: PLC0415
    except ImportError:
        return False
    base = getattr(props_api, "AssignablePropsBase", None)
    colors_to_uint8 = getattr(props_api, "colors_to_uint8", None)
    original = getattr(base, "_cast_value_recursive", None)
    if getattr(original, "__name__", "") == "_fast_cast_value_recursive":
        return True
    if original is None or colors_to_uint8 is None:
        return False
    f16, f32, f64, u8 = (npt.NDArray[t] for t in (np.float16, np.float32, np.float64, np.uint8))

    def _fast_cast_value_recursive(self, hint, value, prop_name: str):
        if isinstance(hint, type):
            return value
        if hint == f16:
            return np.asarray(value).astype(np.float16)
        if hint == f32:
            return np.asarray(value).astype(np.float32)
        if hint == f64:
            return np.asarray(value).astype(np.float64)
        if hint == u8 and "color" in prop_name:
            return colors_to_uint8(value)
        if isinstance(value, np.ndarray):
            return value
        args = getattr(hint, "__args__", None)
        if isinstance(value, tuple) and getattr(hint, "__origin__", None) is tuple and args is not None \
                and len(args) == 2 and args[1] is ...:
            return tuple(_fast_cast_value_recursive(self, args[0], item, prop_name) for item in value)
        return value

    import typing  # noqa: PLC0415

    samples = [(str, "a", "label"), (float, 1, "x"), (f32, [1, 2], "points"), (f64, (1.0, 2.0), "p"),
               (u8, np.array([10, 20, 30]), "color"), (typing.Tuple[str, ...], ("a", "b"), "tab_labels"),
               (tuple[f32, ...], ([1.0], [2.0]), "points"), (typing.Optional[str], None, "hint"),
               (typing.Literal["a", "b"], "a", "anchor"), (tuple[int, int], (1, 2), "size")]
    probe = type("_CastProbe", (), {"_cast_value_recursive": original})()  # viser's, recursing into itself
    for hint, value, name in samples:
        try:
            mine, theirs = _fast_cast_value_recursive(None, hint, value, name), original(probe, hint, value, name)
        except Exception:  # noqa: BLE001 - a viser laid out differently: keep its own
            log.debug("fast prop casts: sample %r failed", hint, exc_info=True)
            return False
        same = type(mine) is type(theirs) and (np.array_equal(mine, theirs) if isinstance(mine, np.ndarray)
                                               else all(np.array_equal(a, b) for a, b in zip(mine, theirs))
                                               if isinstance(mine, tuple) else mine == theirs)
        if not same:
            log.debug("fast prop casts: %r differs for %r", value, hint)
            return False
    _fast_cast_value_recursive.viser_original = original  # the tests compare the two
    base._cast_value_recursive = _fast_cast_value_recursive
    return True


_PLAIN_VALUE_TYPES = (str, type(None), bool, int, float)
"""Python's own scalar types (exactly these, not numpy's subclasses): what most message fields hold."""


def fast_serialization() -> bool:
    """Install a faster ``viser.infra._messages._prepare_for_serialization``: a str, None, bool, int
    or float field (exactly those types) is answered with one dict lookup of its type hint, as
    viser's own branches would answer it; everything else goes to viser's function.  viser calls it
    for every field of every message it sends (~330 per UR5 tab), through ``dataclasses.is_dataclass``
    and eight other tests each time: ~14 % of the server's CPU while a class connects (py-spy).
    Idempotent; returns True when installed and it gives viser's answers on a sample of fields,
    False otherwise (viser's own is kept)."""
    found = _viser_function("viser.infra._messages", "_prepare_for_serialization", "_fast_prepare_for_serialization")
    if found is None or found is True:
        return found is True
    wire, original = found
    import dataclasses  # noqa: PLC0415
    import typing  # noqa: PLC0415

    casts = {float: float, int: int, bool: bool}
    kinds: dict = {}
    """type hint -> float / int / bool (viser casts a plain value to it), None (viser keeps the value:
    Any, str, Optional[...], Literal[...]), False (ask viser: a dataclass hint)."""

    def kind_of(annotation):
        try:
            return kinds[annotation]
        except KeyError:
            pass
        except TypeError:  # an unhashable hint
            return False
        kind = casts.get(annotation, False if dataclasses.is_dataclass(annotation) else None)
        kinds[annotation] = kind
        return kind

    def _fast_prepare_for_serialization(value, annotation, binary_buffers=None):
        if type(value) in _PLAIN_VALUE_TYPES:
            kind = kind_of(annotation)
            if kind is None:
                return value
            if kind is not False:
                return kind(value)
        return original(value, annotation, binary_buffers)

    samples = [("a", str), (None, typing.Optional[str]), (1, float), (2.5, int), (True, float), (3, bool),
               (1.5, typing.Any), ("x", typing.Any), (None, typing.Any), (7, typing.Literal[7, 8]),
               (np.float32(2.5), float), (np.int64(3), typing.Any), ((1, 2.0, "b"), typing.Tuple[int, float, str]),
               ({"a": 1, "b": [1.0, None]}, typing.Dict[str, typing.Any]), (np.arange(3.0), typing.Any),
               ((1.0, 2.0), typing.Tuple[float, ...])]
    wire._prepare_for_serialization = _fast_prepare_for_serialization  # viser's own recursion uses it too
    try:
        for value, hint in samples:
            mine = _fast_prepare_for_serialization(value, hint, [])
            wire._prepare_for_serialization = original
            theirs = original(value, hint, [])
            wire._prepare_for_serialization = _fast_prepare_for_serialization
            if repr(mine) != repr(theirs) or type(mine) is not type(theirs):
                log.debug("fast serialization: %r differs for %r", value, hint)
                wire._prepare_for_serialization = original
                return False
    except Exception:  # noqa: BLE001 - a viser laid out differently: keep its own
        log.debug("fast serialization: a sample failed", exc_info=True)
        wire._prepare_for_serialization = original
        return False
    _fast_prepare_for_serialization.viser_original = original  # the tests compare the two
    _install_message_serializer(wire, kind_of)
    return True


def _install_message_serializer(wire, kind_of) -> None:
    """Replace ``Message.as_serializable_dict`` (viser: every field of every message through
    ``_prepare_for_serialization``, a props dataclass field by field again: ~20 % of the server's
    CPU while a class connects, py-spy) by one that walks a plan made once per message class and
    answers the plain fields itself, inside a props object too; anything else still goes through
    ``_prepare_for_serialization``.  :func:`self_test` compares it with viser's on real messages."""
    message_class = getattr(wire, "Message", None)
    original = getattr(message_class, "as_serializable_dict", None)
    if original is None or getattr(original, "__name__", "") == "_fast_as_serializable_dict":
        return
    if not all(hasattr(wire, name) for name in ("get_type_hints_cached", "wire_field_names")):
        return
    import typing  # noqa: PLC0415

    plans: dict = {}
    plain = _PLAIN_VALUE_TYPES

    def plan_of(cls) -> tuple:
        hints = wire.get_type_hints_cached(cls)
        return tuple((name, hints[name], kind_of(hints[name])) for name in wire.wire_field_names(cls))

    def any_value(value, binary_buffers):
        kind = type(value)
        if kind in plain:
            return value
        if kind is tuple and all(type(v) in plain for v in value):
            return value
        return wire._prepare_for_serialization(value, typing.Any, binary_buffers)

    def _fast_as_serializable_dict(self, binary_buffers=None):
        cls = type(self)
        plan = plans.get(cls)
        if plan is None:
            plan = plans[cls] = plan_of(cls)
        out = {}
        for name, hint, kind in plan:
            value = getattr(self, name)
            if type(value) in plain:
                if kind is None:
                    out[name] = value
                    continue
                if kind is not False:
                    out[name] = kind(value)
                    continue
            elif kind is False and hasattr(value, "__dict__"):  # a props dataclass: viser serializes vars()
                out[name] = {k: any_value(v, binary_buffers) for k, v in vars(value).items()}
                continue
            out[name] = wire._prepare_for_serialization(value, hint, binary_buffers)
        out["type"] = cls.__name__
        return out

    _fast_as_serializable_dict.viser_original = original
    message_class.as_serializable_dict = _fast_as_serializable_dict


def serializes_as_viser(messages) -> bool:
    """Whether the installed ``as_serializable_dict`` gives viser's own answer (same dict, same binary
    buffers) for each of ``messages``; if not, viser's own is put back.  True when none is installed."""
    from viser.infra import _messages as wire  # noqa: PLC0415

    ours = wire.Message.as_serializable_dict
    original = getattr(ours, "viser_original", None)
    if original is None:
        return True
    try:
        for message in messages:
            mine, theirs = [], []
            a, b = ours(message, mine), original(message, theirs)
            if repr(a) != repr(b) or [bytes(x) for x in mine] != [bytes(x) for x in theirs]:
                log.debug("fast message serialization differs for %r", type(message).__name__)
                break
        else:
            return True
    except Exception:  # noqa: BLE001 - a viser laid out differently: keep its own
        log.debug("fast message serialization: a sample failed", exc_info=True)
    wire.Message.as_serializable_dict = original
    return False


def fast_gui_ids() -> bool:
    """Make viser's GUI element ids (``_gui_handles._make_uuid``: ``str(uuid.uuid4())``, a system call
    for 16 random bytes each, ~130 per tab: 3 % of the server's CPU while a class connects) one
    random uuid4 per process with a counter in its last 12 hex digits: the same shape, unique in the
    process.  Idempotent; returns True when installed, False on a viser laid out differently."""
    found = _viser_function("viser._gui_handles", "_make_uuid", "_counted_uuid")
    if found is None or found is True:
        return found is True
    _gui_handles, current = found
    _gui_api = importlib.import_module("viser._gui_api")
    if getattr(_gui_api, "_make_uuid", None) is not current:
        return False
    import itertools  # noqa: PLC0415
    import uuid  # noqa: PLC0415

    prefix = str(uuid.uuid4())[:24]  # "xxxxxxxx-xxxx-4xxx-yxxx-": version and variant digits kept
    counter = itertools.count(1)

    def _counted_uuid() -> str:
        return f"{prefix}{next(counter):012x}"

    _gui_handles._make_uuid = _gui_api._make_uuid = _counted_uuid
    return True


class _SharedZstandard:
    """Stands in for the ``zstandard`` module inside ``viser.infra._infra``: ``ZstdCompressor(level=n)``
    returns the calling thread's one compressor at level ``n``; any other call or name is zstandard's.

    A ``ZstdCompressor`` is not safe to use from two threads at once, but viser's connections all
    compress in its one event-loop thread, between two awaits (``compress`` is a whole frame each
    time, with nothing carried from one frame to the next), so one per thread is enough."""

    def __init__(self, module) -> None:
        self.module = module
        self._local = threading.local()

    def __getattr__(self, name: str):
        return getattr(self.module, name)

    def ZstdCompressor(self, *args, **kwargs):  # noqa: N802 - zstandard's name
        if args or set(kwargs) - {"level"}:
            return self.module.ZstdCompressor(*args, **kwargs)
        level = kwargs.get("level", 3)
        by_level = self._local.__dict__.setdefault("by_level", {})
        compressor = by_level.get(level)
        if compressor is None:
            compressor = by_level[level] = self.module.ZstdCompressor(level=level)
        return compressor


def shared_compressors() -> bool:
    """Make every viser connection served by one thread share one zstd compressor.

    viser 1.1 makes ``zstandard.ZstdCompressor(level=1)`` for each connection
    (``_infra._message_producer``).  A compressor keeps the workspace of the largest input it has
    compressed: a UR5 tab's build (lessons, controls) leaves ~0.3-1 MB per open tab, measured with
    ``ZstdCompressor.memory_size()``, and bare viser's small windows far less.  Idempotent; returns
    True when installed, False on a viser laid out differently (nothing changed)."""
    try:
        from viser.infra import _infra  # noqa: PLC0415
    except ImportError:
        return False
    current = getattr(_infra, "zstandard", None)
    if isinstance(current, _SharedZstandard):
        return True
    if not callable(getattr(current, "ZstdCompressor", None)):
        return False
    _infra.zstandard = _SharedZstandard(current)
    return True


FRAGMENT_BYTES = 4 * 1024
"""A part of a websocket message at least this long is sent as a fragment of its own, not copied.
Small, so that nearly all of a tab's mesh bytes go uncopied: at 64 KB, the UR5's smaller parts were
joined into a fresh block of some hundred KB per tab, mapped and faulted in page by page (~7 % of
the server's samples while 120 tabs connected, py-spy); each fragment costs a websocket frame header."""


def _fragments(parts: list) -> list:
    """The parts of one of viser's messages (header, compressed msgpack, padding, numpy buffers) as
    websocket fragments: each part of at least :data:`FRAGMENT_BYTES` on its own (as flat bytes, no
    copy), the runs of smaller parts between them joined.

    >>> import numpy as np
    >>> big = np.zeros((FRAGMENT_BYTES // 4, 2), np.float32)
    >>> [len(f) for f in _fragments([b"ab", b"c", big.data, b"d"])]
    [3, 8192, 1]
    """
    out: list = []
    small: list = []
    for part in parts:
        view = memoryview(part)
        if view.nbytes >= FRAGMENT_BYTES:
            if small:
                out.append(b"".join(small))
                small = []
            out.append(view.cast("B") if view.ndim != 1 or view.format != "B" else view)
        else:
            small.append(part)
    if small:
        out.append(b"".join(small))
    return out


def fragmented_sends() -> bool:
    """Send a window that carries large arrays (a tab's meshes: ~1.4 MB for the UR5) as websocket
    fragments instead of joining it into one bytes object first.

    viser 1.1's ``_infra._message_producer`` joins the whole window (``b"".join(parts)``) and
    websockets then copies it again into its frame: two fresh ~2 MB blocks per tab, each mapped,
    zeroed and faulted in page by page, a quarter of the server's CPU while a class connects
    (py-spy, 120 UR5 tabs).  Fragments are reassembled by the browser into the very same message.
    Small windows (every pose update) are sent as before, in one frame.  Idempotent; True when
    installed, False on a viser laid out differently (nothing changed)."""
    found = _viser_function("viser.infra._infra", "_message_producer", "_fragmenting_message_producer")
    if found is True:
        return True
    if found is None:
        return False
    _infra, _original = found
    if not all(hasattr(_infra, name) for name in ("msgspec", "zstandard", "_append_aligned_buffers", "time")):
        return False
    try:
        import inspect  # noqa: PLC0415

        source = inspect.getsource(_original)
    except (OSError, TypeError):
        return False
    if not all(step in source for step in ("window_generator(", "as_serializable_dict(binary_buffers)",
                                           '"binaryBufferLengths"', "_append_aligned_buffers(parts",
                                           'await websocket.send(b"".join(parts))', "window_generator.aclose()")):
        return False  # not the producer this one repeats

    async def _fragmenting_message_producer(websocket, buffer, client_id, backlog_done_message=None) -> None:
        # viser 1.1.1's _message_producer, but for the last line of the loop (see the docstring)
        window_generator = buffer.window_generator(client_id, backlog_done_message=backlog_done_message)
        zstd = _infra.zstandard.ZstdCompressor(level=1)
        try:
            while not buffer.done:
                try:
                    outgoing = await window_generator.__anext__()
                except StopAsyncIteration:
                    break
                binary_buffers: list[memoryview] = []
                serialized_messages = tuple(message.as_serializable_dict(binary_buffers) for message in outgoing)
                inner = _infra.msgspec.msgpack.encode({
                    "messages": serialized_messages,
                    "timestampSec": _infra.time.perf_counter(),
                    "binaryBufferLengths": tuple(b.nbytes for b in binary_buffers),
                })
                compressed = zstd.compress(inner)
                parts: list = [len(inner).to_bytes(8, "little"), len(compressed).to_bytes(8, "little"), compressed]
                _infra._append_aligned_buffers(parts, binary_buffers, 16 + len(compressed))
                if any(b.nbytes >= FRAGMENT_BYTES for b in binary_buffers):
                    await websocket.send(_fragments(parts))
                else:
                    await websocket.send(b"".join(parts))
        finally:
            await window_generator.aclose()

    _fragmenting_message_producer.original = _original
    _infra._message_producer = _fragmenting_message_producer
    return True


def _message_buffer(client):
    """The per-tab outgoing ``AsyncMessageBuffer`` of a viser ``ClientHandle`` (None if laid out
    differently).  Called for every follower on every round of the presenter's broadcaster, so the
    buffer's layout is checked once per class."""
    get = getattr(getattr(client, "_websock_connection", None), "get_message_buffer", None)
    buffer = get() if get is not None else None
    return buffer if buffer is not None and _WAKE_FIELDS <= _field_names(type(buffer)) else None


_WAKE_FIELDS = frozenset({"atomic_counter", "buffer_lock", "event_loop", "message_event"})
"""The fields of viser's per-tab message buffer that :func:`one_wake` holds and releases."""


@lru_cache(maxsize=None)
def _field_names(cls) -> frozenset:
    """The dataclass fields ``cls`` declares (empty if it is not a dataclass)."""
    import dataclasses  # noqa: PLC0415

    return frozenset(f.name for f in dataclasses.fields(cls)) if dataclasses.is_dataclass(cls) else frozenset()


def behind(client) -> bool:
    """True while viser has not yet taken for sending every message queued for ``client`` (a viser
    ``ClientHandle``): its connection's window generator is behind the tab's newest message
    (``AsyncMessageBuffer.generator_cursors``), because viser's event loop has not come to it yet
    or the socket is still busy with an earlier window.  False when it has caught up, when the
    connection has no generator (connecting, or gone), and on a viser laid out differently."""
    buffer = _message_buffer(client)
    cursors = getattr(buffer, "generator_cursors", None)
    counter = getattr(buffer, "message_counter", None)
    client_id = getattr(client, "client_id", None)
    if not isinstance(cursors, dict) or not isinstance(counter, int):
        return False
    last_taken = cursors.get(client_id)
    return isinstance(last_taken, int) and last_taken < counter - 1


def _buffer_layout_ok() -> bool:
    """viser's per-tab message buffer has the fields :func:`one_wake` holds and releases and the ones
    :func:`behind` reads."""
    try:
        from viser import _viser  # noqa: PLC0415
        from viser.infra._async_message_buffer import AsyncMessageBuffer  # noqa: PLC0415
    except ImportError:
        return False
    return _WAKE_FIELDS | {"generator_cursors", "message_counter"} <= _field_names(AsyncMessageBuffer) \
        and hasattr(_viser.ClientHandle, "atomic")


@contextlib.contextmanager
def one_wake(clients):
    """``with one_wake(clients):`` every message queued inside for any of ``clients`` (viser
    ``ClientHandle``s) waits, as in ``client.atomic()``, and at the end viser's event loop is woken
    once for all of them.  Nested ``client.atomic()`` blocks inside are fine.  Falls back to one
    ``client.atomic()`` per client on a viser laid out differently (same messages, one wake each)."""
    buffers = [_message_buffer(c) for c in clients]
    if any(b is None for b in buffers) or len({id(b.event_loop) for b in buffers}) > 1:
        with contextlib.ExitStack() as stack:
            for c in clients:
                stack.enter_context(c.atomic())
            yield
        return
    for b in buffers:
        with b.buffer_lock:
            b.atomic_counter += 1
    try:
        yield
    finally:
        ready = []
        for b in buffers:
            with b.buffer_lock:
                b.atomic_counter -= 1
                if b.atomic_counter == 0:
                    ready.append(b)
        if ready:
            def wake_all() -> None:
                for b in ready:
                    b.message_event.set()
            try:
                ready[0].event_loop.call_soon_threadsafe(wake_all)
            except RuntimeError:  # the event loop is closed (the server stopped): nothing to wake
                pass


def server_stopped(server) -> bool:
    """True once ``server.stop()`` ended viser's event-loop thread."""
    thread = getattr(getattr(server, "_websock_server", None), "_server_thread", None)
    return thread is not None and not thread.is_alive()


class FastPath:
    """The result of :func:`self_test`: which shortcuts work on this viser."""

    def __init__(self, poses: bool, meshes: bool, stop_check: bool, hints: bool = False, wakes: bool = False,
                 nodes: bool = False, pose_setters: bool = False, casts: bool = False, serialization: bool = False,
                 gui_ids: bool = False, compressors: bool = False, fragments: bool = False) -> None:
        self.poses, self.meshes, self.stop_check, self.hints, self.wakes = poses, meshes, stop_check, hints, wakes
        self.nodes, self.pose_setters, self.casts = nodes, pose_setters, casts
        self.serialization, self.gui_ids, self.compressors, self.fragments = serialization, gui_ids, compressors, fragments

    @property
    def on(self) -> bool:
        return self.poses and self.meshes and self.stop_check and self.hints and self.wakes and self.nodes \
            and self.pose_setters and self.casts and self.serialization and self.gui_ids and self.compressors \
            and self.fragments

    def __repr__(self) -> str:
        return (f"FastPath(poses={self.poses}, meshes={self.meshes}, stop_check={self.stop_check}, "
                f"hints={self.hints}, wakes={self.wakes}, nodes={self.nodes}, pose_setters={self.pose_setters}, "
                f"casts={self.casts}, serialization={self.serialization}, gui_ids={self.gui_ids}, "
                f"compressors={self.compressors}, fragments={self.fragments})")


def self_test(server) -> FastPath:
    """Try each shortcut on a throw-away node of ``server``'s scene and log the outcome: INFO when
    the fast path is on, WARNING naming what is off (the app still works, only slower)."""
    import viser  # noqa: PLC0415

    poses = meshes = hints = nodes = pose_setters = False
    casts = fast_prop_casts()
    serialization = fast_serialization()
    gui_ids = fast_gui_ids()
    compressors = shared_compressors()
    fragments = fragmented_sends()
    try:
        if cache_prop_hints():
            import typing  # noqa: PLC0415

            probe = server.scene.add_frame("/_app_self_test_hints", show_axes=False, visible=False)
            hints = probe._prop_hints == typing.get_type_hints(type(probe._impl.props)) \
                and probe._prop_hints is server.scene.add_frame("/_app_self_test_hints/b", visible=False)._prop_hints
            probe.remove()
        node = server.scene.add_frame("/_app_self_test", show_axes=False, visible=False)
        nodes = (scene_nodes(server.scene) or {}).get("/_app_self_test") is node
        if fast_pose_setters():
            node.position = (0.5, 0.25, 0.125)
            node.wxyz = (0.0, 1.0, 0.0, 0.0)
            pose_setters = node.position.tolist() == [0.5, 0.25, 0.125] and node.wxyz.tolist() == [0.0, 1.0, 0.0, 0.0]
        poses = set_node_pose(node, (1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0)) \
            and bool(np.allclose(node.position, 0.0))
        node.remove()
        v = np.zeros((3, 3), dtype=np.float32)
        v[1, 0] = v[2, 1] = 1.0
        f = np.array([[0, 1, 2]], dtype=np.uint32)
        v.flags.writeable = f.flags.writeable = False
        buffer = server.scene._websock_interface.get_message_buffer()
        with server.atomic():
            mesh, = add_shared_meshes(server.scene, [("/_app_self_test_mesh", v, f, {"visible": False})])
            with buffer.buffer_lock:
                sent = [m for m in buffer.message_from_id.values() if getattr(m, "name", None) == "/_app_self_test_mesh"
                        and type(m).__name__ == "MeshMessage"]
        meshes = mesh._impl.props.vertices is v and mesh._impl.props.faces is f and len(sent) == 1 \
            and sent[0].props.vertices is v and sent[0].props.faces is f
        if serialization:  # every kind of message made so far: scene nodes, poses, a mesh, the theme...
            with buffer.buffer_lock:
                queued = list(buffer.message_from_id.values())
            serialization = bool(queued) and serializes_as_viser(queued)
        mesh.remove()
    except Exception:  # noqa: BLE001 - a self-test must never stop the app
        log.debug("viser self-test failed", exc_info=True)
    stop_check = getattr(getattr(server, "_websock_server", None), "_server_thread", None) is not None
    wakes = _buffer_layout_ok()
    result = FastPath(poses, meshes, stop_check, hints, wakes, nodes, pose_setters, casts, serialization, gui_ids,
                      compressors, fragments)
    if result.on:
        log.info("viser %s: fast path on (node poses, shared meshes, stop check, type hints per class, one wake "
                 "per broadcast, followers behind skipped, scene nodes by name, pose setters without np.allclose, "
                 "property casts, plain fields serialized at once, GUI ids without a system call, one zstd "
                 "compressor per thread, large arrays sent as fragments)",
                 viser.__version__)
    else:
        off = [name for name, ok in (("node poses via _queue_scene_message", poses),
                                     ("shared mesh arrays", meshes), ("server stop check", stop_check),
                                     ("type hints cached per props class", hints),
                                     ("one event-loop wake per broadcast, a follower still sending skipped", wakes),
                                     ("scene nodes by name (the labels keep their first anchors)", nodes),
                                     ("pose setters without np.allclose", pose_setters),
                                     ("property casts with the array hints built once", casts),
                                     ("plain message fields serialized at once", serialization),
                                     ("GUI ids counted, not drawn from os.urandom", gui_ids),
                                     ("one zstd compressor per thread, not per tab", compressors),
                                     ("large arrays sent as websocket fragments, not joined", fragments)) if not ok]
        log.warning("viser %s: fast path OFF for %s - app/viser_internals.py falls back to the public API "
                    "(slower per update, more memory per tab)", viser.__version__, ", ".join(off))
    return result
