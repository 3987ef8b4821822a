"""Hostile palette files: refused in one line, exit 2, no traceback, before they cost memory."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest
import tomli_w

from cli_runner import assert_user_error, t4t_ar, t4t_ar_peak
from t4t_ar.render.palette import (
    MAX_DESCRIPTION_CHARS,
    MAX_PALETTE_BYTES,
    PALETTE_DIR,
    PALETTE_NAME,
    PaletteError,
    load_palette,
)

PEAK_MB = 1500
DEPTH = 5000


def _image(folder: Path) -> tuple[Path, Path]:
    """A 64x48 grey image and its all-background label PNG."""
    image, labels = folder / "frame.png", folder / "frame_mask.png"
    cv2.imwrite(str(image), np.full((48, 64, 3), 128, np.uint8))
    cv2.imwrite(str(labels), np.zeros((48, 64), np.uint8))
    return image, labels


def _with_description(path: Path, description: str) -> Path:
    """The bundled high-contrast palette with another description."""
    lines = (PALETTE_DIR / "high-contrast.toml").read_text().splitlines()
    text = "\n".join(tomli_w.dumps({"description": description}).strip() if line.startswith("description")
                     else line for line in lines)
    path.write_text(text + "\n")
    return path


@pytest.mark.parametrize(("value", "what"), [("[" * DEPTH + "]" * DEPTH, "arrays"),
                                             ("{a = " * DEPTH + "1" + "}" * DEPTH, "inline tables")])
@pytest.mark.parametrize("command", ["check", "preview"])
def test_nesting_5000_deep_is_one_line_not_a_traceback(tmp_path, value, what, command):
    path = tmp_path / "deep.toml"
    path.write_text(f'name = "deep"\ndefaults = {value}\n')
    image, labels = _image(tmp_path)
    args = [str(path)] if command == "check" else [str(path), str(image), "--labels", str(labels),
                                                   "-o", str(tmp_path / "sheet.png")]
    result = t4t_ar("palette", command, *args)
    assert_user_error(result, str(path), "not valid TOML", "nested too deeply")
    assert not (tmp_path / "sheet.png").exists()


def test_a_50_mb_description_is_refused_before_it_is_read(tmp_path):
    path = _with_description(tmp_path / "wordy.toml", "x" * 50_000_000)
    assert path.stat().st_size > 50_000_000
    image, labels = _image(tmp_path)
    result, peak_mb = t4t_ar_peak("palette", "preview", str(path), str(image), "--labels", str(labels),
                                  "-o", str(tmp_path / "sheet.png"))
    assert_user_error(result, str(path), f"larger than the {MAX_PALETTE_BYTES // 1024} KiB a palette file may be")
    assert peak_mb < PEAK_MB
    assert not (tmp_path / "sheet.png").exists()


def test_a_description_over_the_cap_in_a_small_file_is_refused(tmp_path):
    path = _with_description(tmp_path / "long.toml", "y" * (MAX_DESCRIPTION_CHARS + 1))
    assert path.stat().st_size < MAX_PALETTE_BYTES
    result = t4t_ar("palette", "check", str(path))
    assert_user_error(result, str(path), "description", f"{MAX_DESCRIPTION_CHARS + 1} characters",
                      f"more than the {MAX_DESCRIPTION_CHARS} allowed")


def test_a_description_at_the_cap_and_a_file_at_the_size_cap_load(tmp_path):
    path = _with_description(tmp_path / "full.toml", "z" * MAX_DESCRIPTION_CHARS)
    assert load_palette(path).description == "z" * MAX_DESCRIPTION_CHARS
    padded = path.read_text()
    path.write_text(padded + "#" * (MAX_PALETTE_BYTES - len(padded.encode()) - 1) + "\n")
    assert path.stat().st_size == MAX_PALETTE_BYTES
    assert load_palette(path).name == "high-contrast"
    path.write_text(path.read_text() + "#")
    with pytest.raises(PaletteError, match=f"{path}: larger than the 64 KiB"):
        load_palette(path)


def test_the_caps_are_exported_for_the_viewer():
    assert (MAX_DESCRIPTION_CHARS, MAX_PALETTE_BYTES) == (500, 64 * 1024)
    assert PALETTE_NAME.fullmatch("high-contrast") and not PALETTE_NAME.fullmatch("../x")
    for path in PALETTE_DIR.glob("*.toml"):
        assert len(load_palette(path).description) <= MAX_DESCRIPTION_CHARS
        assert path.stat().st_size <= MAX_PALETTE_BYTES


def test_a_hostile_value_is_shown_shortened(tmp_path):
    path = tmp_path / "loud.toml"
    path.write_text((PALETTE_DIR / "high-contrast.toml").read_text().replace(
        'display = "video"', f'display = "{"v" * 30_000}"', 1))
    with pytest.raises(PaletteError, match="display") as caught:
        load_palette(path)
    assert len(str(caught.value)) < 300
