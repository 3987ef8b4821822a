"""Shared pieces of the hostile-file tests: forged image headers, and a command's one line and peak memory."""

from __future__ import annotations

import re
import struct

import cv2
import numpy as np

PEAK_MB = 1500
"""No hostile file may make a command's resident memory peak above this."""


def assert_within_memory(peak_mb: float) -> None:
    """The command's peak (from `t4t_ar_peak`) is under PEAK_MB."""
    assert peak_mb < PEAK_MB, f"peak {peak_mb:.0f} MB, more than {PEAK_MB} MB"


def stderr_lines(stderr: str) -> list[str]:
    """The lines of stderr, less the progress bars (tqdm's "12%|" redraws) and blank ones."""
    pieces = (piece.strip() for piece in stderr.replace("\r", "\n").split("\n"))
    return [piece for piece in pieces if piece and not re.search(r"\d+%\|", piece)]


def assert_one_line(result, status: int, *fragments: str) -> str:
    """Exit `status` and one line on stderr (beside any progress bar) holding every fragment, no traceback."""
    assert result.returncode == status, result.stderr
    assert "Traceback" not in result.stderr
    found = stderr_lines(result.stderr)
    assert len(found) == 1, result.stderr
    for fragment in fragments:
        assert fragment in found[0], found[0]
    return found[0]


def forged_jpeg(width: int, height: int) -> bytes:
    """A real 8x8 JPEG whose frame header (SOF0) claims `width` x `height`."""
    _, encoded = cv2.imencode(".jpg", np.full((8, 8, 3), 128, np.uint8))
    data = bytearray(encoded.tobytes())
    sof = data.index(b"\xff\xc0")
    struct.pack_into(">HH", data, sof + 5, height, width)
    return bytes(data)


def forged_png(image: np.ndarray, width: int, height: int) -> bytes:
    """A real PNG of `image` whose IHDR claims `width` x `height` (its CRC left as it was: decoders check it late)."""
    _, encoded = cv2.imencode(".png", image)
    data = bytearray(encoded.tobytes())
    struct.pack_into(">II", data, 16, width, height)
    return bytes(data)
