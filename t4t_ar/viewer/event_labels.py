"""Guidance events as labels in the world view, laid out on each page's own screen so that none overlap.

Each label points at where its event was. Every page has its own camera, so each page gets its own labels: the
anchors are projected with that page's camera, placed by `render.label_layout` (most urgent and nearest first,
stacked when there is no room), kept out of the caption's band, and put back into the world at their anchor's
depth. A page whose camera moves is laid out again, at most every LAYOUT_EVERY_S.
"""

from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass

import numpy as np
import viser
import viser.transforms as vtf

from t4t_ar.render.label_layout import Box, LabelRequest, PlacedLabel, place_labels

FONT_SCREEN_SCALE = 1.3
FONT_PX_PER_SCALE = 12.0
"""viser draws a screen-sized label's text 12 px tall per unit of font_screen_scale, whatever the window."""
CHAR_EM, LINE_EM, PAD_EM = 0.62, 1.25, 0.4
"""A generous width of the label font's characters, its line height and its background's padding (in ems)."""
CAPTION_BAND = 0.18
"""The bottom share of the view where the speech caption appears (viewer.css: 3vh from the bottom, 14vh tall)."""
LAYOUT_EVERY_S = 0.2
NEAR_M = 0.05


@dataclass(frozen=True)
class EventLabel:
    """A guidance event to label: its sentence, where it points in the world, its urgency and distance."""

    text: str
    position: np.ndarray
    priority: int
    distance_m: float


def label_size(lines: tuple[str, ...]) -> tuple[int, int]:
    """A label's (width, height) on screen in pixels, background included (an upper bound)."""
    em = FONT_PX_PER_SCALE * FONT_SCREEN_SCALE
    width = (max(len(line) for line in lines) * CHAR_EM + 2 * PAD_EM) * em
    height = (len(lines) * LINE_EM + 2 * PAD_EM) * em
    return math.ceil(width), math.ceil(height)


def caption_band(width: int, height: int) -> Box:
    """The part of a view of width x height pixels that the caption may cover."""
    return (0, int(height * (1 - CAPTION_BAND)), width, height)


def camera_view(camera: viser.CameraHandle) -> tuple[np.ndarray, np.ndarray, float, int, int]:
    """(rotation world-from-camera, position, focal length px, width, height) of a page's camera (OpenCV axes)."""
    height = int(camera.image_height) or 800
    width = int(camera.image_width) or round(height * camera.aspect)
    focal = 0.5 * height / math.tan(0.5 * camera.fov)
    return vtf.SO3(np.asarray(camera.wxyz)).as_matrix(), np.asarray(camera.position, np.float64), focal, width, height


def project(points: np.ndarray, rotation: np.ndarray, position: np.ndarray, focal: float, width: int,
            height: int) -> tuple[np.ndarray, np.ndarray]:
    """Pixel positions (Nx2) and depths (N) of world points seen by a camera."""
    camera = (np.asarray(points, np.float64) - position) @ rotation
    depth = camera[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        pixels = camera[:, :2] / depth[:, None] * focal + (width / 2, height / 2)
    return pixels, depth


def unproject(pixel: tuple[float, float], depth: float, rotation: np.ndarray, position: np.ndarray, focal: float,
              width: int, height: int) -> np.ndarray:
    """The world point at `depth` along a pixel's ray."""
    x = (pixel[0] - width / 2) / focal * depth
    y = (pixel[1] - height / 2) / focal * depth
    return rotation @ np.array([x, y, depth]) + position


def layout(labels: list[EventLabel], camera: viser.CameraHandle) -> list[tuple[PlacedLabel, np.ndarray]]:
    """The labels placed on this camera's screen, each with the world position of its box's centre."""
    if not labels:
        return []
    rotation, position, focal, width, height = camera_view(camera)
    pixels, depths = project(np.array([label.position for label in labels]), rotation, position, focal, width,
                             height)
    requests: list[LabelRequest] = []
    depth_of: dict[tuple[float, float], float] = {}
    for label, pixel, depth in zip(labels, pixels, depths):
        if depth > NEAR_M and np.all(np.isfinite(pixel)):
            request = LabelRequest(label.text, (float(pixel[0]), float(pixel[1])), label.priority, label.distance_m)
            requests.append(request)
            depth_of.setdefault(request.anchor, float(depth))
    placed = place_labels(requests, label_size, (width, height), keep_clear=[caption_band(width, height)])
    out = []
    for shown in placed:
        x0, y0, x1, y1 = shown.box
        centre = ((x0 + x1) / 2, (y0 + y1) / 2)
        out.append((shown, unproject(centre, depth_of[shown.anchor], rotation, position, focal, width, height)))
    return out


class EventLabels:
    """Each page's labels of the events on view; `show` sets the events, `refresh` lays a page out again."""

    def __init__(self, server: viser.ViserServer) -> None:
        self.server = server
        self.labels: list[EventLabel] = []
        self.hidden = False
        self.placed: dict[int, list[tuple[PlacedLabel, np.ndarray]]] = {}
        """Per page (client id): what was placed on its screen at the last layout (for tests and benchmarks)."""
        self._names: dict[int, list[str]] = {}
        self._laid_out_at: dict[int, float] = {}
        self._stale: set[int] = set()
        self._lock = threading.Lock()

    def show(self, labels: list[EventLabel], hidden: bool) -> None:
        """Labels these events on every page (none when hidden, as in the wearer view)."""
        self.labels, self.hidden = labels, hidden
        for client in list(self.server.get_clients().values()):
            self.refresh(client)

    def camera_moved(self, client: viser.ClientHandle) -> None:
        """Lays the page out again now, or soon if it was laid out a moment ago."""
        if time.monotonic() - self._laid_out_at.get(client.client_id, 0.0) >= LAYOUT_EVERY_S:
            self.refresh(client)
        else:
            self._stale.add(client.client_id)

    def refresh_stale(self) -> None:
        """Lays out again the pages whose cameras moved since their last layout."""
        clients = self.server.get_clients()
        for client_id in list(self._stale):
            self._stale.discard(client_id)
            if client_id in clients:
                self.refresh(clients[client_id])

    def forget(self, client_id: int) -> None:
        """Drops what is kept for a page that left."""
        with self._lock:
            for kept in (self.placed, self._names, self._laid_out_at):
                kept.pop(client_id, None)
            self._stale.discard(client_id)

    def refresh(self, client: viser.ClientHandle) -> None:
        """Lays out this page's labels for its camera as it is now."""
        with self._lock:
            try:
                placed = [] if self.hidden else layout(self.labels, client.camera)
            except AssertionError:  # the page has not sent its camera yet; its first camera message lays it out
                return
            self._laid_out_at[client.client_id] = time.monotonic()
            if not placed and not self._names.get(client.client_id):
                self.placed[client.client_id] = []
                return  # nothing shown and nothing to show: this page is not written to at all
            with client.atomic():
                for name in self._names.get(client.client_id, []):
                    client.scene.remove_by_name(name)
                names = []
                for number, (label, where) in enumerate(placed):
                    name = f"/event_labels/{number}"
                    client.scene.add_label(name, "\n".join(label.lines), position=tuple(where), anchor="center-center",
                                           font_screen_scale=FONT_SCREEN_SCALE)
                    names.append(name)
            self._names[client.client_id] = names
            self.placed[client.client_id] = placed
