"""`t4t-ar export --mp4`: H.264 in yuv420p that streams, read back by PyAV and played by Debian's chromium."""

from __future__ import annotations

import functools
import http.server
import threading
from pathlib import Path

import av
import numpy as np
import pytest

from cli_runner import t4t_ar
from t4t_ar.exports.pictures import wearer_views
from t4t_ar.record import RecordingReader
from t4t_ar.render.overlay import OverlayRenderer
from t4t_ar.render.palette import load_palette

FRAMES = 8
WIDTH, HEIGHT = 161, 121  # odd sides: the video pads each by a copy of its last column or row
CHROMIUM = Path("/usr/bin/chromium")
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-background-networking", "--disable-component-update",
                 "--no-first-run"]
# A frame's mean error in 0-255 steps: yuv420p keeps one colour per 2x2 pixels, which alone costs the 1-pixel
# hatching of the high-contrast palette about 12, and H.264 adds about 4; the camera's own view is off by about 50.
MEAN_ERROR = 20
SEAM = 6


@pytest.fixture(scope="module")
def exported(tmp_path_factory) -> tuple[Path, list[np.ndarray]]:
    """An MP4 exported from a raw synthetic walk with odd sides, and the wearer's views it was made from."""
    folder = tmp_path_factory.mktemp("mp4")
    recording, video = folder / "walk.mcap", folder / "walk.mp4"
    made = t4t_ar("synth", "corridor-glass-door", "--frames", str(FRAMES), "--size", f"{WIDTH}x{HEIGHT}",
                  "-o", str(recording))
    assert made.returncode == 0, made.stderr
    result = t4t_ar("export", str(recording), "--mp4", str(video))
    assert result.returncode == 0, result.stderr
    assert f"{FRAMES} frames" in result.stdout
    with RecordingReader(recording) as reader:
        views = list(wearer_views(reader, OverlayRenderer(load_palette("high-contrast"))))
        cameras = [reader.frame(index).rgb for index in range(FRAMES)]
    # the wearer's view is the overlay, not the camera's view: a test that it is shown needs them far apart
    assert all(_error(camera, view) > 2 * MEAN_ERROR for camera, view in zip(cameras, views))
    return video, views


def _error(picture: np.ndarray, view: np.ndarray) -> float:
    return float(np.abs(picture[:HEIGHT, :WIDTH].astype(int) - view.astype(int)).mean())


def test_the_mp4_is_h264_in_yuv420p_at_the_recordings_rate(exported):
    video, views = exported
    with av.open(str(video)) as container:
        stream = container.streams.video[0]
        assert (stream.codec_context.name, stream.codec_context.pix_fmt) == ("h264", "yuv420p")
        assert (stream.width, stream.height) == (WIDTH + 1, HEIGHT + 1)
        assert stream.average_rate == 30
        pictures = [frame.to_ndarray(format="rgb24") for frame in container.decode(stream)]
    assert len(pictures) == FRAMES
    for picture, view in zip(pictures, views):
        assert _error(picture, view) < MEAN_ERROR
    # the padding copies the last column and row, so no dark seam shows at the edge
    last = pictures[-1].astype(int)
    assert np.abs(last[:, -1] - last[:, -2]).mean() < SEAM and np.abs(last[-1] - last[-2]).mean() < SEAM


def test_the_mp4_streams(exported):
    data = exported[0].read_bytes()
    assert data.index(b"moov") < data.index(b"mdat")  # +faststart: the index comes before the frames


def test_chromium_plays_it(exported, tmp_path):
    assert CHROMIUM.is_file(), "chromium is not installed (apt-get install chromium)"
    from playwright.sync_api import sync_playwright

    video, views = exported
    (tmp_path / "walk.mp4").write_bytes(video.read_bytes())
    (tmp_path / "index.html").write_text('<video id="video" src="walk.mp4" muted preload="auto"></video>')
    # Served, not opened as file://: a canvas drawn from a file:// video cannot be read back.
    handler = functools.partial(_QuietHandler, directory=str(tmp_path))
    with http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler) as server:
        threading.Thread(target=server.serve_forever, daemon=True).start()
        try:
            with sync_playwright() as playwright:
                browser = playwright.chromium.launch(executable_path=str(CHROMIUM), headless=True, args=CHROMIUM_ARGS)
                try:
                    page = browser.new_page()
                    page.set_default_timeout(10000)
                    page.goto(f"http://127.0.0.1:{server.server_address[1]}/index.html")
                    page.wait_for_function("() => { const v = document.getElementById('video');"
                                           " return v.error !== null || v.readyState >= 2; }")
                    shown = page.evaluate(SEEK_AND_DRAW, (FRAMES - 3.5) / 30)  # the middle of frame 4
                finally:
                    browser.close()
        finally:
            server.shutdown()
    assert shown["error"] is None
    assert (shown["width"], shown["height"]) == (WIDTH + 1, HEIGHT + 1)
    picture = np.array(shown["pixels"], np.uint8).reshape(HEIGHT + 1, WIDTH + 1, 4)[:, :, :3]
    assert picture.mean() > 20 and _error(picture, views[FRAMES - 4]) < MEAN_ERROR


# Seeks the video to a time, draws the frame shown there on a canvas and returns its RGBA pixels.
SEEK_AND_DRAW = """async (time) => {
  const video = document.getElementById("video");
  if (video.error) return {error: video.error.message};
  const seeked = new Promise((done) => video.addEventListener("seeked", done, {once: true}));
  video.currentTime = time;
  await seeked;
  const canvas = document.createElement("canvas");
  canvas.width = video.videoWidth;
  canvas.height = video.videoHeight;
  const context = canvas.getContext("2d");
  context.drawImage(video, 0, 0);
  const pixels = context.getImageData(0, 0, canvas.width, canvas.height).data;
  return {error: null, width: video.videoWidth, height: video.videoHeight, pixels: Array.from(pixels)};
}"""


class _QuietHandler(http.server.SimpleHTTPRequestHandler):
    def log_message(self, format, *args):  # silent: the test prints nothing of its own
        pass
