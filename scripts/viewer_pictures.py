"""Draws the README's pictures of `t4t-ar view`: the world view and the wearer view of a recording's frame.

The page is loaded in Debian's headless chromium (as the viewer's tests do) and screenshotted.
Usage: .venv/bin/python scripts/viewer_pictures.py RECORDING.mcap [--frame K] [-o docs]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "viewer"))

from browser import browser_page
from t4t_ar.record import RecordingReader
from t4t_ar.render.palette import PALETTE_DIR, load_palette
from t4t_ar.viewer.serving import open_recording, start_server


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("recording")
    parser.add_argument("--frame", type=int, default=40)
    parser.add_argument("-o", "--output", default="docs")
    args = parser.parse_args()
    output = Path(args.output)
    with RecordingReader(args.recording) as reader:
        server = start_server("127.0.0.1", 0, token=None)
        viewer, loader = open_recording(server, reader, load_palette("high-contrast"), PALETTE_DIR, [])
        try:
            loader.done.wait(120)
            with browser_page(f"http://127.0.0.1:{server.get_port()}", width=1400, height=860) as page:
                viewer.seek(args.frame)
                page.locator(".mantine-Notification-closeButton").first.click()  # the software-WebGL notice
                time.sleep(4)  # the map, meshes and picture are drawn by software WebGL here
                page.screenshot(path=str(output / "viewer-world.png"))
                viewer.wearer.value = True
                time.sleep(4)
                page.screenshot(path=str(output / "viewer-wearer.png"))
        finally:
            viewer.close()
            loader.stop()
            server.stop()
    print(f"wrote {output / 'viewer-world.png'} and {output / 'viewer-wearer.png'}")


if __name__ == "__main__":
    main()
