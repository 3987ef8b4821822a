"""A client that sends what no page would (a vision that does not exist, an opacity of 1e9, a 2 MB message) gets
its values put back on every page, and the viewer goes on drawing for everyone."""

from __future__ import annotations

import dataclasses
import time

import msgspec
import numpy as np
import pytest
import viser
from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect

from t4t_ar.render.palette import MAX_DESCRIPTION_CHARS, load_palette
from t4t_ar.viewer.palette_panel import MAX_SAVES_PER_RUN

SUBPROTOCOL = f"viser-v{viser.__version__}"


def _client(server: viser.ViserServer, port: int, image_size: tuple[int, int] = (1280, 800)):
    """A page's WebSocket, registered as a page is: by its first camera message."""
    known = set(server.get_clients())
    client = connect(f"ws://127.0.0.1:{port}/", origin=f"http://127.0.0.1:{port}", subprotocols=[SUBPROTOCOL],
                     open_timeout=10)
    camera = {"type": "ViewerCameraMessage", "wxyz": (1.0, 0.0, 0.0, 0.0), "position": (0.0, 0.0, -3.0), "fov": 1.0,
              "near": 0.05, "far": 100.0, "image_height": image_size[1], "image_width": image_size[0],
              "look_at": (0.0, 0.0, 0.0), "up_direction": (0.0, -1.0, 0.0)}
    client.send(msgspec.msgpack.encode(camera))
    assert _eventually(lambda: set(server.get_clients()) - known)
    return client


def _send(client, control, value) -> None:
    """What a page sends when one of its inputs changes (a Checked control or a plain handle, such as a button)."""
    handle = getattr(control, "handle", control)
    update = {"type": "GuiUpdateMessage", "uuid": handle._impl.uuid, "updates": {"value": value}}
    client.send(msgspec.msgpack.encode(update))


def _eventually(check, seconds: float = 10.0) -> bool:
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        if check():
            return True
        time.sleep(0.05)
    return check()


def test_values_no_page_could_send_are_put_back_and_drawing_goes_on(raw_recording, opened, free_port):
    view = opened(raw_recording)
    viewer, panel = view.viewer, view.viewer.panel
    view.draw(index=0)
    door = panel._controls["glass door"]
    hostile = [
        (panel.vision, "bogus"), (viewer.display, "bogus"), (viewer.speed, "bogus"), (viewer.frustum_shows, 7),
        (door["opacity"], 1e9), (door["opacity"], float("nan")), (door["colour"], (999, -1, 5)),
        (door["style"], "<script>"), (door["outline_px"], 10_000), (viewer.slider, -5), (viewer.slider, 1e9),
        (panel.save_description, "x" * (MAX_DESCRIPTION_CHARS + 1)),
    ]
    before = {id(control): control.value for control, _ in hostile}
    with _client(view.server, free_port) as client:
        for control, value in hostile:
            _send(client, control, value)
        assert _eventually(lambda: all(control.handle.value == before[id(control)] for control, _ in hostile))
    assert all(control.value == before[id(control)] for control, _ in hostile)

    drawn = view.draw(lambda: viewer.seek(3), index=3)
    assert drawn.index == 3 and viewer._failures == set()

    # A page that says its window is a pixel wide and a billion tall gets a picture of a sane shape.
    with _client(view.server, free_port, image_size=(1, 10**9)) as client:
        view.draw(lambda: setattr(viewer.wearer, "value", True))
        drawn = view.draw(lambda: viewer.seek(4), index=4)
    assert drawn.index == 4 and viewer._failures == set()

    with _client(view.server, free_port) as client:  # a message too large for any page closes only that connection
        client.send(b"\x00" * (2 * 1024 * 1024))
        with pytest.raises(ConnectionClosed) as closed:
            deadline = time.monotonic() + 10
            while time.monotonic() < deadline:  # the scene may still be arriving before the close
                client.recv(timeout=10)
        assert closed.value.rcvd.code == 1009  # "message too big"
    assert view.draw(lambda: viewer.seek(5), index=5).index == 5


def test_a_frame_that_fails_to_draw_is_reported_once_and_the_next_is_drawn(raw_recording, opened, caplog):
    view = opened(raw_recording)
    viewer = view.viewer
    view.draw(index=0)
    broken = dataclasses.replace(viewer.feed.scene(2), world_from_camera=np.eye(3))  # a pose that is no pose
    for _ in range(2):
        viewer.request(broken)
        assert _eventually(lambda: "A frame was not drawn" in viewer.status.content)
        view.draw(lambda: viewer.seek(0), index=0)
    assert len(viewer._failures) == 1 and "IndexError" in next(iter(viewer._failures))
    assert sum("a frame was not drawn" in record.message for record in caplog.records) == 1
    assert view.draw(lambda: viewer.seek(4), index=4).index == 4


def test_one_viewer_run_saves_a_bounded_number_of_palettes(raw_recording, opened, free_port, tmp_path):
    view = opened(raw_recording)
    panel = view.viewer.panel
    with _client(view.server, free_port) as client:
        for number in range(MAX_SAVES_PER_RUN + 5):
            _send(client, panel.save_name, f"clicked-{number}")
            assert _eventually(lambda number=number: panel.save_name.value == f"clicked-{number}")
            _send(client, panel.save_button, True)  # a click
        assert _eventually(lambda: "its limit" in panel.save_status.content, 30)
    assert len(list(tmp_path.glob("clicked-*.toml"))) == MAX_SAVES_PER_RUN


def test_a_viewer_served_beyond_this_machine_offers_no_saving(raw_recording, free_port, tmp_path):
    from t4t_ar.record import RecordingReader
    from t4t_ar.viewer.serving import open_recording, start_server

    server = start_server("127.0.0.1", free_port, token=None)
    try:
        with RecordingReader(raw_recording) as reader:
            viewer, loader = open_recording(server, reader, load_palette("high-contrast"), tmp_path, [],
                                            can_save=False)
            assert not hasattr(viewer.panel, "save_button")
            loader.stop()
            viewer.close()
    finally:
        server.stop()
