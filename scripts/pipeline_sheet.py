"""Draws docs/pipeline-demo.png from a `t4t-ar run` recording: overlays at the moments guidance spoke, and the
world map from above with the walk and where each sentence was said.

Usage: .venv/bin/python scripts/pipeline_sheet.py RECORDING.mcap MAP.ply [-o docs/pipeline-demo.png]
"""

from __future__ import annotations

import argparse
import textwrap
from pathlib import Path

import cv2
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from t4t_ar.perception.fusion import read_ply  # noqa: E402
from t4t_ar.record import RecordingReader  # noqa: E402
from t4t_ar.record.events import decode_event  # noqa: E402
from t4t_ar.record.schema import GUIDANCE_EVENTS_TOPIC, OVERLAY_TOPIC  # noqa: E402

PANELS = 4


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("recording")
    parser.add_argument("map")
    parser.add_argument("-o", "--output", default="docs/pipeline-demo.png")
    args = parser.parse_args()
    with RecordingReader(args.recording) as reader:
        events = [decode_event(message, stamp) for _, stamp, message in reader.messages([GUIDANCE_EVENTS_TOPIC])]
        overlays = {stamp: message for _, stamp, message in reader.messages([OVERLAY_TOPIC])}
        positions = np.array([reader.frame(k).pose.translation for k in range(len(reader))])
    spoken = [event for event in events if event.kind == "speech"]
    chosen = [spoken[int(i)] for i in np.linspace(0, len(spoken) - 1, min(PANELS, len(spoken)))]
    figure = plt.figure(figsize=(16, 7.5))
    for column, event in enumerate(chosen):
        axis = figure.add_subplot(2, PANELS, column + 1)
        picture = cv2.imdecode(np.frombuffer(overlays[event.timestamp_ns].data, np.uint8), cv2.IMREAD_COLOR)
        axis.imshow(picture[:, :, ::-1])
        axis.set_title("\n".join(textwrap.wrap(f'{event.timestamp_ns / 1e9:.1f} s: "{event.text}"', 38)), fontsize=10)
        axis.axis("off")
    world = read_ply(args.map)
    axis = figure.add_subplot(2, 1, 2)
    # The walk runs left to right: its longer floor axis is drawn across.
    across, up = (1, 0) if np.ptp(positions[:, 1]) >= np.ptp(positions[:, 0]) else (0, 1)
    keep = world.points[:, 2] < 2.0  # below the ceiling, so that the floor plan shows
    axis.scatter(world.points[keep, across], world.points[keep, up], c=world.colours[keep] / 255.0, s=1, marker="s")
    axis.plot(positions[:, across], positions[:, up], color="black", linewidth=2)
    times = sorted(overlays)
    for number, event in enumerate(spoken):
        index = min(len(positions) - 1, int(np.searchsorted(times, event.timestamp_ns)))
        x, y = positions[index][across], positions[index][up]
        axis.plot(x, y, "o", color="crimson")
        axis.annotate(event.text, (x, y), xytext=(0, 14 + 14 * (number % 4)), textcoords="offset points",
                      fontsize=8, color="crimson", rotation=20)
    axis.set_aspect("equal")
    axis.set_xlabel("xy"[across] + " (m)")
    axis.set_ylabel("xy"[up] + " (m)")
    axis.set_title("World map from above (voxels in palette colours, glass made solid), the walk, and where "
                   "each sentence was spoken", fontsize=11)
    figure.tight_layout()
    Path(args.output).parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(args.output, dpi=90)
    print(f"wrote {args.output}")


if __name__ == "__main__":
    main()
