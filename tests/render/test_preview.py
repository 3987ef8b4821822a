"""The preview's edge readout: the contrast of the glass edge hardest to see, on a real recorded frame."""

import re
from pathlib import Path

from t4t_ar.record import RecordingReader
from t4t_ar.render.overlay import OverlayRenderer
from t4t_ar.render.palette import load_palette
from t4t_ar.render.preview import preview_sheet, weakest_glass_edge

SAMPLE = Path(__file__).resolve().parents[2] / "recordings" / "corridor-glass-door.mcap"


def edge_contrast(palette_name: str, frame) -> float:
    renderer = OverlayRenderer(load_palette(palette_name), "video")
    shown = renderer.render(frame.rgb, frame.labels, frame.depth)
    readout = weakest_glass_edge(shown, shown, renderer.regions(frame.labels), renderer)
    assert readout.startswith("weakest glass edge: glass door"), readout
    return float(re.search(r"([0-9.]+):1$", readout).group(1))


def test_the_default_palettes_glass_door_edge_beats_the_authors():
    with RecordingReader(SAMPLE) as reader:
        frame = reader.frame(5)
    ours, theirs = edge_contrast("high-contrast", frame), edge_contrast("trans4trans-official", frame)
    assert ours >= 4.5 and ours > 2 * theirs


def test_the_sheet_has_five_panels_with_readouts():
    with RecordingReader(SAMPLE) as reader:
        frame = reader.frame(5)
    sheet = preview_sheet(frame.rgb, frame.labels, load_palette("see-through"), frame.depth)
    assert sheet.shape[1] == 5 * 480 and sheet.dtype.name == "uint8"
