"""How quickly does `t4t-ar view` show a long recording, follow the slider, and how much memory does it keep?

A 1000-frame `t4t-ar run` recording (made first if RECORDING does not exist: the corridor walk, oracle labels,
about 5 minutes) is opened as `t4t-ar view` opens it, and watched in Debian's headless chromium (Playwright;
WebGL on SwiftShader, so the browser renders on the CPU cores it shares with the server). Measured:
- first frame: from the page's request to the first frame's status on the page, and to its picture in the
  canvas (screenshots every few hundred milliseconds, so within their spacing);
- scrubbing: the slider moved to random frames; from the move to the page showing that frame's status, in the
  world view and in the wearer view (whose picture is a PNG), and the server's own drawing time;
- memory: the server's resident memory after opening, once the timeline has loaded, after scrubbing and after
  playing through, and its peak.
Usage:
  .venv/bin/python benchmarks/viewer_speed.py [RECORDING.mcap] [--scrubs 30] [--json]
"""

from __future__ import annotations

import argparse
import io
import json
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
from PIL import Image

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "viewer"))

from browser import CHROMIUM_ARGS, browser_page, colour_share, find_chromium
from t4t_ar.record import RecordingReader
from t4t_ar.render.palette import load_palette
from t4t_ar.viewer.serving import open_recording, start_server

FRAMES = 1000


def memory_mb() -> dict[str, float]:
    """Resident and peak resident memory of this process, MB."""
    fields = dict(line.split(":", 1) for line in Path("/proc/self/status").read_text().splitlines() if ":" in line)
    return {key: int(fields[key].split()[0]) / 1024 for key in ("VmRSS", "VmHWM")}


def make_recording(path: Path) -> None:
    """The benchmark's recording, by the real command."""
    command = [str(Path(sys.executable).with_name("t4t-ar")), "run", "synthetic:corridor-glass-door", "--frames",
               str(FRAMES), "--segmenter", "oracle", "-o", str(path)]
    subprocess.run(command, check=True)


def status_shows(page, frame: int, total: int, timeout_s: float = 30.0) -> None:
    """Waits until the page's status reads frame `frame` (0-based)."""
    page.get_by_text(f"Frame {frame + 1} of {total}", exact=True).first.wait_for(timeout=timeout_s * 1000)


def first_frame(port: int, total: int, glass: tuple[int, int, int]) -> dict[str, float]:
    """Seconds from the page's request (the browser already running) to frame 1's status on the page, and to its
    picture in the canvas (the wearer view: the glass door's colour on screen); and, for comparison, to the text
    of a bare viser page with nothing else on it (what loading viser's own client takes)."""
    from playwright.sync_api import sync_playwright

    bare = start_server("127.0.0.1", port + 1, token=None)
    bare.gui.add_markdown("bare page")
    with sync_playwright() as playwright:
        browser = playwright.chromium.launch(executable_path=find_chromium(), headless=True, args=list(CHROMIUM_ARGS))
        try:
            page = browser.new_page(viewport={"width": 1280, "height": 800})
            start = time.perf_counter()
            page.goto(f"http://127.0.0.1:{bare.get_port()}")
            page.get_by_text("bare page", exact=True).wait_for(timeout=60_000)
            bare_s = time.perf_counter() - start
            page = browser.new_page(viewport={"width": 1280, "height": 800})
            start = time.perf_counter()
            page.goto(f"http://127.0.0.1:{port}")
            page.get_by_text(f"Frame 1 of {total}", exact=True).first.wait_for(timeout=60_000)
            status_s = time.perf_counter() - start
            while time.perf_counter() - start < 60:
                image = np.asarray(Image.open(io.BytesIO(page.screenshot())).convert("RGB"))[:, :860]
                if colour_share(image, glass, 12) > 0.001:
                    break
            return {"bare_page_s": bare_s, "status_s": status_s, "picture_s": time.perf_counter() - start}
        finally:
            browser.close()
            bare.stop()


def scrub(viewer, page, total: int, count: int, seed: int) -> dict[str, float]:
    """Latency (ms) from moving the slider to the page showing that frame, and the server's drawing time."""
    rng = np.random.default_rng(seed)
    latencies, draws = [], []
    for frame in rng.choice(total, count, replace=False):
        frame = int(frame)
        start = time.perf_counter()
        viewer.seek(frame)
        status_shows(page, frame, total)
        latencies.append(1e3 * (time.perf_counter() - start))
        draws.append(1e3 * viewer.last_draw_s)
    return {"median_ms": float(np.median(latencies)), "p95_ms": float(np.percentile(latencies, 95)),
            "max_ms": float(np.max(latencies)), "draw_median_ms": float(np.median(draws)),
            "draw_max_ms": float(np.max(draws))}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("recording", nargs="?", default="benchmarks/viewer-1000.mcap")
    parser.add_argument("--scrubs", type=int, default=30)
    parser.add_argument("--port", type=int, default=8765)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    path = Path(args.recording)
    if not path.exists():
        make_recording(path)
    palette = load_palette("high-contrast")
    glass = palette.classes["glass door"].colour
    memory = {"before": memory_mb()["VmRSS"]}
    opened = time.perf_counter()
    reader = RecordingReader(path)
    server = start_server("127.0.0.1", args.port, token=None)
    viewer, loader = open_recording(server, reader, palette, Path("palettes"), [], wearer=True)
    results: dict[str, Any] = {"frames": len(reader), "open_s": time.perf_counter() - opened}
    memory["opened"] = memory_mb()["VmRSS"]
    try:
        results["first_frame"] = first_frame(server.get_port(), len(reader), glass)
        loader.done.wait(300)
        results["timeline_s"] = time.perf_counter() - opened
        memory["timeline_loaded"] = memory_mb()["VmRSS"]
        with browser_page(f"http://127.0.0.1:{server.get_port()}", ready=f"Frame 1 of {len(reader)}") as page:
            results["scrub_wearer"] = scrub(viewer, page, len(reader), args.scrubs, seed=1)
            viewer.wearer.value = False
            results["scrub_world"] = scrub(viewer, page, len(reader), args.scrubs, seed=2)
            memory["scrubbed"] = memory_mb()["VmRSS"]
            viewer.seek(0)
            viewer.speed.value = "4×"
            viewer.toggle_play()
            while viewer.play.label != "Play":
                time.sleep(0.2)
            memory["played"] = memory_mb()["VmRSS"]
        memory["peak"] = memory_mb()["VmHWM"]
        results["memory_mb"] = memory
        results["map_points"] = len(viewer.timeline.map_cloud())
    finally:
        viewer.close()
        loader.stop()
        server.stop()
        reader.close()
    if args.json:
        print(json.dumps(results, indent=2))
        return
    first = results["first_frame"]
    print(f"{results['frames']} frames: opened in {results['open_s']:.2f} s; timeline read after "
          f"{results['timeline_s']:.1f} s; map {results['map_points']} voxels")
    print(f"first frame: status {first['status_s']:.2f} s, picture {first['picture_s']:.2f} s after the request "
          f"(a bare viser page: {first['bare_page_s']:.2f} s)")
    for view in ("wearer", "world"):
        s = results[f"scrub_{view}"]
        print(f"scrub ({view}): median {s['median_ms']:.0f} ms, p95 {s['p95_ms']:.0f} ms, max {s['max_ms']:.0f} ms; "
              f"server draws median {s['draw_median_ms']:.0f} ms, max {s['draw_max_ms']:.0f} ms")
    print("memory MB: " + ", ".join(f"{key} {value:.0f}" for key, value in memory.items()))


if __name__ == "__main__":
    main()
