"""Small RGB-D folders written to disk: the TUM RGB-D layout and the plain layout."""

from __future__ import annotations

import json

import cv2
import numpy as np

WIDTH, HEIGHT = 64, 48


def colour_image(seed: int) -> np.ndarray:
    """A smooth image (JPEG keeps it close) that differs with the seed."""
    y, x = np.mgrid[0:HEIGHT, 0:WIDTH]
    channels = [(x * 3 + seed * 40) % 256, (y * 4 + seed * 20) % 256, np.full_like(x, 60 + seed * 50)]
    return np.stack(channels, axis=-1).astype(np.uint8)


def depth_units(seed: int) -> np.ndarray:
    """16-bit depth units with a few pixels of no measurement."""
    units = np.random.default_rng(seed).integers(500, 20000, (HEIGHT, WIDTH)).astype(np.uint16)
    units[0, :5] = 0  # no measurement
    return units


def write_tum(folder, colour_times, depth_times, poses=None) -> None:
    """A TUM RGB-D folder: rgb.txt, depth.txt, the images, and groundtruth.txt when poses are given."""
    folder.mkdir(parents=True)
    (folder / "rgb").mkdir()
    (folder / "depth").mkdir()
    rgb_lines = ["# color images", "# timestamp filename"]
    for k, t in enumerate(colour_times):
        cv2.imwrite(str(folder / f"rgb/{t}.png"), colour_image(k)[:, :, ::-1])
        rgb_lines.append(f"{t} rgb/{t}.png")
    depth_lines = ["# depth maps"]
    for k, t in enumerate(depth_times):
        cv2.imwrite(str(folder / f"depth/{t}.png"), depth_units(k))
        depth_lines.append(f"{t} depth/{t}.png")
    (folder / "rgb.txt").write_text("\n".join(rgb_lines) + "\n")
    (folder / "depth.txt").write_text("\n".join(depth_lines) + "\n")
    if poses:
        (folder / "groundtruth.txt").write_text("# timestamp tx ty tz qx qy qz qw\n" + "\n".join(poses) + "\n")


def write_plain(folder, count=3, intrinsics=None, labels=False) -> None:
    """A plain folder: color/, depth/, intrinsics.json and optionally labels/transparent/."""
    (folder / "color").mkdir(parents=True)
    (folder / "depth").mkdir()
    for k in range(count):
        cv2.imwrite(str(folder / f"color/{k:05d}.jpg"), colour_image(k)[:, :, ::-1], [cv2.IMWRITE_JPEG_QUALITY, 100])
        cv2.imwrite(str(folder / f"depth/{k:05d}.png"), depth_units(k))
        if labels:
            (folder / "labels/transparent").mkdir(parents=True, exist_ok=True)
            cv2.imwrite(str(folder / f"labels/transparent/{k:05d}.png"), np.full((HEIGHT, WIDTH), k, np.uint8))
    values = intrinsics or {"fx": 50.0, "fy": 51.0, "cx": 31.5, "cy": 23.5, "width": WIDTH, "height": HEIGHT}
    (folder / "intrinsics.json").write_text(json.dumps(values))
