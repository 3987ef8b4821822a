"""Tiny datasets written in the real on-disk layouts of Trans10K-v2 and Stanford2D3D (docs/model.md), for the tests.

Images are WIDTH x HEIGHT (32x24); every writer takes and returns plain numpy arrays so a test can work out
the expected labels by hand. Arrays are RGB; the writers turn them into cv2's BGR order on disk.
"""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np

WIDTH, HEIGHT = 32, 24
TRANS10K_FOLDER = "Trans10K_cls12"

# Instance names in the layout of Stanford2D3D's assets/semantic_labels.json ("class_instance_room_number_area"),
# with "<UNK>_0_<UNK>_0_0" first as in the real file. Id 260 needs the G channel (260 = 1 * 256 + 4).
STANFORD_INSTANCES: dict[int, str] = {
    0: "<UNK>_0_<UNK>_0_0",
    1: "ceiling_1_hallway_1_3",
    2: "wall_4_hallway_1_3",
    3: "floor_1_hallway_1_3",
    4: "door_2_office_7_3",
    5: "<UNK>_0_<UNK>_0_0",
    260: "chair_12_office_7_3",
    261: "window_3_office_7_3",
}
STANFORD_INSTANCE_COUNT = 300
"""Length of the written label list: ids up to 299 are named (padding is "clutter_..."), 300 and up are not."""


def stanford_instance_names(count: int = STANFORD_INSTANCE_COUNT) -> list[str]:
    """The JSON list of instance names: `STANFORD_INSTANCES` where given, "clutter_N_storage_1_3" elsewhere."""
    return [STANFORD_INSTANCES.get(number, f"clutter_{number}_storage_1_3") for number in range(count)]


def solid_rgb(colour: tuple[int, int, int], width: int = WIDTH, height: int = HEIGHT) -> np.ndarray:
    """An RGB uint8 image of one colour."""
    return np.broadcast_to(np.array(colour, dtype=np.uint8), (height, width, 3)).copy()


def banded_labels(values: list[int], width: int = WIDTH, height: int = HEIGHT) -> np.ndarray:
    """A uint8 label image of vertical bands, `values[i]` in the i-th of len(values) equal-width bands."""
    columns = np.repeat(np.array(values, dtype=np.uint8), -(-width // len(values)))[:width]
    return np.broadcast_to(columns, (height, width)).copy()


def write_rgb(path: Path, rgb: np.ndarray) -> Path:
    """Write an RGB array (cv2 wants BGR); JPEG at the highest quality so solid colours survive."""
    path.parent.mkdir(parents=True, exist_ok=True)
    assert cv2.imwrite(str(path), np.ascontiguousarray(rgb[:, :, ::-1]), [cv2.IMWRITE_JPEG_QUALITY, 100])
    return path


def write_png(path: Path, image: np.ndarray) -> Path:
    """Write an array as a PNG as it is (one channel: grey; three channels: in cv2's BGR order)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    assert cv2.imwrite(str(path), image)
    return path


# Trans10K-v2: Trans10K_cls12/{train,validation,test}/images/NAME.jpg + masks_12/NAME_mask.png


def trans10k_colour(split_index: int, index: int) -> tuple[int, int, int]:
    """The solid RGB colour of image `index` of a split (distinct channels, so BGR/RGB mix-ups show)."""
    return (200 - 40 * split_index, 30 + 50 * index, 90)


def trans10k_mask(split_index: int, index: int) -> np.ndarray:
    """The mask of image `index` of a split: bands of class indices 0..11 that differ per image."""
    start = 3 * split_index + index
    return banded_labels([(start + k) % 12 for k in range(4)])


def write_trans10k_pair(base: Path, split: str, name: str, rgb: np.ndarray, mask: np.ndarray | None) -> None:
    """One image (and its mask unless None) under `base` (the Trans10K_cls12 folder)."""
    write_rgb(base / split / "images" / f"{name}.jpg", rgb)
    (base / split / "masks_12").mkdir(parents=True, exist_ok=True)
    if mask is not None:
        write_png(base / split / "masks_12" / f"{name}_mask.png", mask)


def write_trans10k(parent: Path, counts: dict[str, int] | None = None) -> Path:
    """A Trans10K-v2 root `parent/Trans10K_cls12` with `counts` images a split (default 2/1/1); returns it.

    Image i of the s-th split (train, validation, test) is `f"{split}_{i}"`, coloured `trans10k_colour(s, i)`,
    with the mask `trans10k_mask(s, i)`.
    """
    counts = {"train": 2, "validation": 1, "test": 1} if counts is None else counts
    base = parent / TRANS10K_FOLDER
    for split_index, split in enumerate(("train", "validation", "test")):
        for index in range(counts.get(split, 0)):
            write_trans10k_pair(base, split, f"{split}_{index}", solid_rgb(trans10k_colour(split_index, index)),
                                trans10k_mask(split_index, index))
    return base


# Stanford2D3D: assets/semantic_labels.json + area_N/data/{rgb,semantic}/camera_X_frame_0_domain_{rgb,semantic}.png


def semantic_bgr(instances: np.ndarray, red: np.ndarray | None = None) -> np.ndarray:
    """The BGR array of a semantic PNG: instance id as G * 256 + B, and R (0 unless `red` is given)."""
    instances = np.asarray(instances, dtype=np.int64)
    image = np.zeros((*instances.shape, 3), dtype=np.uint8)
    image[:, :, 0] = instances % 256  # B
    image[:, :, 1] = instances // 256  # G
    if red is not None:
        image[:, :, 2] = red  # R
    return image


def stanford_stem(area: str, index: int) -> str:
    """The shared part of a frame's file names, in the real naming ("camera_<hash>_<room>_frame_<n>_domain")."""
    return f"camera_{area}{index:02d}aa_office_7_frame_{index}_domain"


def write_stanford_frame(root: Path, area: str, stem: str, rgb: np.ndarray, semantic: np.ndarray | None) -> Path:
    """One frame of `area`: the RGB image and (unless None) the semantic BGR array; returns the RGB path."""
    data = root / f"area_{area}" / "data"
    if semantic is not None:
        write_png(data / "semantic" / f"{stem}_semantic.png", semantic)
    return write_png(data / "rgb" / f"{stem}_rgb.png", np.ascontiguousarray(rgb[:, :, ::-1]))


def write_stanford_labels(root: Path, names: list[str] | None = None) -> Path:
    """assets/semantic_labels.json holding `names` (default `stanford_instance_names()`)."""
    path = root / "assets" / "semantic_labels.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(stanford_instance_names() if names is None else names))
    return path


def write_stanford(root: Path, frames: dict[str, int] | None = None) -> Path:
    """A Stanford2D3D root with the label list and `frames` frames an area (default one in every area).

    Frame i of an area has the stem `stanford_stem(area, i)`, a grey RGB image and all pixels of instance 3
    (a floor).
    """
    frames = {area: 1 for area in ("1", "2", "3", "4", "5a", "5b", "6")} if frames is None else frames
    write_stanford_labels(root)
    for area, count in frames.items():
        (root / f"area_{area}" / "data" / "rgb").mkdir(parents=True, exist_ok=True)
        for index in range(count):
            write_stanford_frame(root, area, stanford_stem(area, index), solid_rgb((120, 120, 120)),
                                 semantic_bgr(np.full((HEIGHT, WIDTH), 3)))
    return root
