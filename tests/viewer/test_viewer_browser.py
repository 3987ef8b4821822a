"""The viewer in a real browser (Debian's chromium, headless, WebGL on SwiftShader): the glass door's palette colour
on the page, a colour changed and saved from the palette panel, a live run watched, the client's own render."""

from __future__ import annotations

import re
import time

import cv2
import numpy as np
import pytest

from browser import (
    browser_page,
    chromium_screenshot,
    click_button,
    colour_share,
    find_chromium,
    open_folder,
    screenshot_until,
    set_checkbox,
    set_rgb,
    set_text,
    wait_until,
)
from cli_runner import t4t_ar
from t4t_ar.record import RecordingReader
from t4t_ar.render.palette import PALETTE_DIR, load_palette
from t4t_ar.viewer.frame_scene import wearer_picture
from t4t_ar.viewer.serving import open_recording, start_server
from t4t_ar.viewer.wearer_picture import caption_rows, page_aspect
from viewer_process import LIVE, VIEWING, viewer_process

pytestmark = pytest.mark.skipif(find_chromium() is None, reason="Debian's chromium is not installed "
                                "(scripts/setup installs it)")

HIGH_CONTRAST = load_palette("high-contrast")
GLASS_DOOR = HIGH_CONTRAST.classes["glass door"].colour
MAGENTA = (255, 0, 255)
SCENE = np.s_[:, :860]
"""The page left of the control panel."""


def _shows(colour, share: float, tolerance: int = 12):
    return lambda image: colour_share(image[SCENE], colour, tolerance) > share


def test_the_wearer_view_shows_the_glass_door_in_its_palette_colour(run_recording, free_port, tmp_path):
    path, _ = run_recording
    with viewer_process("view", str(path), "--wearer", "--port", str(free_port)) as viewer:
        with browser_page(viewer.url) as page:
            # The walk ends at the door: the wearer's picture is the overlay, hatched in the door's colour.
            click_button(page, "◀ frame")  # a step from frame 0 stays there; the slider is the page's own
            image = screenshot_until(page, _shows(GLASS_DOOR, 0.02), timeout_s=30)
            assert colour_share(image[SCENE], GLASS_DOOR, 12) > 0.02
            set_checkbox(page, "Wearer view", False)
            world = screenshot_until(page, lambda im: colour_share(im[SCENE], GLASS_DOOR, 40) > 0.002,
                                     timeout_s=30)
            assert colour_share(world[SCENE], (0, 0, 0), 3) < colour_share(image[SCENE], (0, 0, 0), 3) + 0.5
        shot = chromium_screenshot(viewer.url, tmp_path / "page.png")
        assert shot.stat().st_size > 10_000
        with browser_page(viewer.url, settle_canvas=False) as page:  # Ctrl-C while a page is connected
            viewer.stop()
    assert viewer.process.returncode == 0
    assert "Warning" not in viewer.stderr and "Traceback" not in viewer.stderr, viewer.stderr[-2000:]


def test_a_colour_changed_in_the_panel_is_seen_and_saved_as_a_new_palette(run_recording, free_port, tmp_path):
    path, _ = run_recording
    palettes = tmp_path / "palettes"
    palettes.mkdir()
    bundled = (PALETTE_DIR / "high-contrast.toml").read_bytes()
    with (viewer_process("view", str(path), "--wearer", "--port", str(free_port),
                         "--palettes", str(palettes)) as viewer,
          browser_page(viewer.url) as page):
        screenshot_until(page, _shows(GLASS_DOOR, 0.02), timeout_s=30)
        door = open_folder(page, "glass door")
        set_rgb(door, "Colour", "#FF00FF")
        screenshot_until(page, _shows(MAGENTA, 0.02), timeout_s=30)
        saving = open_folder(page, "Save as")
        set_text(saving, "Name", "high-contrast")
        click_button(saving, "Save palette")
        page.get_by_text("is a bundled palette, which is never overwritten", exact=False).first.wait_for()
        set_text(saving, "Name", "for-anna")
        set_text(saving, "For whom", "Anna: magenta glass doors")
        click_button(saving, "Save palette")
        saved = palettes / "for-anna.toml"
        wait_until(saved.exists, timeout_s=15, what="for-anna.toml written")
        page.get_by_text("Saved", exact=False).first.wait_for()
    tuned = load_palette(saved)
    assert tuned.name == "for-anna" and tuned.description == "Anna: magenta glass doors"
    assert tuned.classes["glass door"].colour == MAGENTA
    assert {name: style for name, style in tuned.classes.items() if name != "glass door"} == \
        {name: style for name, style in HIGH_CONTRAST.classes.items() if name != "glass door"}
    assert (PALETTE_DIR / "high-contrast.toml").read_bytes() == bundled
    assert sorted(p.name for p in palettes.iterdir()) == ["for-anna.toml"]


def test_the_clients_own_render_shows_video_and_additive_optical_see_through(run_recording, free_port, tmp_path):
    path, _ = run_recording
    server = start_server("127.0.0.1", free_port, token=None)
    reader = RecordingReader(path)
    viewer, loader = open_recording(server, reader, HIGH_CONTRAST, tmp_path, [], wearer=True, display="optical")
    try:
        with browser_page(f"http://127.0.0.1:{free_port}"):
            client = next(iter(server.get_clients().values()))

            def render(label: str, display: str) -> tuple[np.ndarray, np.ndarray]:
                """The client's render once it shows the wearer's picture for `display` (or after 30 s)."""
                drawn = viewer.frames_drawn
                viewer.display.value = label
                wait_until(lambda: viewer.frames_drawn > drawn and client.client_id in viewer._camera_set,
                           timeout_s=20, what=f"the {display} wearer view drawn")
                band = caption_rows(viewer.drawn.frame.intrinsics, page_aspect(client))  # labels kept above it
                expected = wearer_picture(viewer.drawn, viewer.panel.renderer(display), keep_clear=band)
                deadline = time.monotonic() + 30
                while True:  # the new background texture decodes a little after it arrives
                    # At the view's own shape (the panel is docked beside it), which the picture was padded for.
                    width = round(400 * page_aspect(client))
                    picture = client.get_render(400, width, transport_format="png", timeout=30)[..., :3]
                    if _difference(picture, expected)[0] <= 8 or time.monotonic() > deadline:
                        return picture, expected
                    time.sleep(0.3)

            video, expected_video = render("video see-through", "video")
            optical, expected_optical = render("optical see-through (additive)", "optical")
        # What the browser draws between its black bars is the wearer's picture as the display model makes it (but
        # for the 3D labels and outlines on top), and the two display models differ.
        for picture, expected in ((video, expected_video), (optical, expected_optical)):
            median, large = _difference(picture, expected)
            # The large differences are the glass outline's hologram along the pane's edges, which at this view's
            # shape (beside the docked panel) frame the whole picture: 5-6% of it.
            assert median <= 8 and large < 0.08
        assert _difference(video, expected_optical)[0] > 10
    finally:
        viewer.close()
        loader.stop()
        server.stop()
        reader.close()


def _unpadded(render: np.ndarray) -> np.ndarray:
    """A render without the black bars the wearer's picture is padded with."""
    lit = render.max(axis=-1) > 0
    rows, columns = np.flatnonzero(lit.any(axis=1)), np.flatnonzero(lit.any(axis=0))
    return render[rows[0]:rows[-1] + 1, columns[0]:columns[-1] + 1]


def _difference(render: np.ndarray, picture: np.ndarray) -> tuple[float, float]:
    """Median and share over 40 of the largest channel difference between a render (bars cut off) and a picture,
    both at 80x60, where stripes and resampling no longer matter."""
    shown, wanted = (cv2.resize(p, (80, 60), interpolation=cv2.INTER_AREA).astype(int)
                     for p in (_unpadded(render), picture))
    difference = np.abs(shown - wanted).max(axis=-1)
    return float(np.median(difference)), float((difference > 40).mean())


def test_a_run_is_watched_live_and_then_played_back(tmp_path, free_port):
    output = tmp_path / "live.mcap"
    with viewer_process("run", "synthetic:corridor-glass-door", "--frames", "90", "--segmenter", "oracle",
                        "-o", str(output), "--view", "--port", str(free_port), ready=LIVE) as viewer:
        with browser_page(viewer.url, ready="live: synthetic:corridor-glass-door (seed 0)") as page:
            status = page.get_by_text(re.compile(r"^Frame \d+ of \d+")).first
            first = int(status.inner_text().split()[1])
            wait_until(lambda: int(status.inner_text().split()[1]) > first + 5, timeout_s=30,
                       what="the live view following newer frames")
            screenshot_until(page, lambda im: colour_share(im[SCENE], GLASS_DOOR, 40) > 0.002, timeout_s=60)
        viewer.wait_for(VIEWING, wait_s=180)
        assert "wrote" in viewer.stdout and "90 frames" in viewer.stdout
        with browser_page(viewer.url, settle_canvas=False):  # a page open while Ctrl-C stops playback
            viewer.stop()
    assert viewer.process.returncode == 0
    assert "Warning" not in viewer.stderr and "Traceback" not in viewer.stderr, viewer.stderr[-2000:]
    info = t4t_ar("info", str(output), "--json")
    assert info.returncode == 0 and '"frames": 90' in info.stdout
