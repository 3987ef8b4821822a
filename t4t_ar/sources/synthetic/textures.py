"""Procedural, tileable texture images and their lookup from world hit positions."""

from __future__ import annotations

import numpy as np

SIZE = 256
"""Side of every texture image, pixels; textures tile with this period."""


def fractal_noise(rng: np.random.Generator, beta: float = 2.0, stretch: tuple[float, float] = (1.0, 1.0)) -> np.ndarray:
    """Tileable 1/f^beta noise in [0, 1], SIZE x SIZE; `stretch` elongates features along (rows, columns)."""
    white = rng.standard_normal((SIZE, SIZE))
    fy = np.fft.fftfreq(SIZE)[:, None] * stretch[0]
    fx = np.fft.fftfreq(SIZE)[None, :] * stretch[1]
    radius = np.hypot(fy, fx)
    radius[0, 0] = 1.0
    # A spectrum filter keeps the noise periodic, so textures repeat without seams.
    noise = np.fft.ifft2(np.fft.fft2(white) / radius ** (beta / 2)).real
    noise -= noise.min()
    return noise / max(noise.max(), 1e-9)


def _ramp(values: np.ndarray, low: np.ndarray, high: np.ndarray) -> np.ndarray:
    return low + values[..., None] * (high - low)


def _grid_coords() -> tuple[np.ndarray, np.ndarray]:
    axis = np.arange(SIZE) / SIZE
    return np.meshgrid(axis, axis, indexing="ij")


def painted(rng: np.random.Generator, colour: np.ndarray) -> np.ndarray:
    """A painted wall or plaster ceiling: faint low-frequency mottling and a fine grain."""
    mottle = fractal_noise(rng, 2.6) - 0.5
    grain = fractal_noise(rng, 0.6) - 0.5
    return colour * (1.0 + 0.08 * mottle + 0.05 * grain)[..., None]


def wood(rng: np.random.Generator, colour: np.ndarray) -> np.ndarray:
    """Wood grain: warped rings along the columns, with planks."""
    rows, cols = _grid_coords()
    warp = fractal_noise(rng, 2.4, stretch=(0.25, 1.0))
    rings = 0.5 + 0.5 * np.sin(2 * np.pi * (cols * 24 + warp * 6))
    planks = (np.floor(rows * 4) % 2) * 0.08
    fine = fractal_noise(rng, 1.0, stretch=(0.1, 1.0))
    shade = 0.72 + 0.22 * rings ** 3 + 0.12 * fine - planks
    return colour * shade[..., None]


def tiles(rng: np.random.Generator, colour: np.ndarray, count: int = 4) -> np.ndarray:
    """Square tiles with grout lines and a per-tile tone."""
    rows, cols = _grid_coords()
    ti, tj = np.floor(rows * count).astype(int), np.floor(cols * count).astype(int)
    tone = rng.uniform(0.88, 1.08, (count, count))[ti, tj]
    speckle = fractal_noise(rng, 0.8)
    fu, fv = (rows * count) % 1.0, (cols * count) % 1.0
    grout = (np.minimum(fu, 1 - fu) < 0.025) | (np.minimum(fv, 1 - fv) < 0.025)
    image = colour * (tone * (0.9 + 0.2 * speckle))[..., None]
    image[grout] = colour * 0.55
    return image


def carpet(rng: np.random.Generator, colour: np.ndarray) -> np.ndarray:
    """Carpet: strong fine noise over soft blotches."""
    fine = fractal_noise(rng, 0.3)
    blotch = fractal_noise(rng, 2.5)
    return colour * (0.7 + 0.35 * fine + 0.15 * blotch)[..., None]


def concrete(rng: np.random.Generator, colour: np.ndarray) -> np.ndarray:
    """Concrete or stone: mid-frequency noise with pits."""
    base = fractal_noise(rng, 1.8)
    pits = fractal_noise(rng, 0.2) > 0.8
    return colour * (0.8 + 0.3 * base - 0.15 * pits)[..., None]


def fabric(rng: np.random.Generator, colour: np.ndarray) -> np.ndarray:
    """Woven fabric: a fine criss-cross weave."""
    rows, cols = _grid_coords()
    weave = 0.5 + 0.25 * (np.sin(2 * np.pi * rows * 96) + np.sin(2 * np.pi * cols * 96))
    folds = fractal_noise(rng, 2.8)
    return colour * (0.75 + 0.2 * weave + 0.2 * folds)[..., None]


def metal(rng: np.random.Generator, colour: np.ndarray) -> np.ndarray:
    """Brushed metal: streaks along the columns."""
    streaks = fractal_noise(rng, 1.2, stretch=(1.0, 0.02))
    return colour * (0.85 + 0.25 * streaks)[..., None]


def books(rng: np.random.Generator, colour: np.ndarray) -> np.ndarray:
    """Rows of book spines in assorted colours, with dark shelf gaps."""
    rows, _ = _grid_coords()
    image = np.empty((SIZE, SIZE, 3))
    for shelf in range(4):
        edges = np.cumsum(rng.integers(5, 16, 40))
        spine = np.searchsorted(edges, np.arange(SIZE))
        palette = rng.uniform(0.15, 0.85, (len(edges) + 1, 3))
        top = rng.uniform(0.0, 0.35, len(edges) + 1)[spine]
        band = slice(shelf * SIZE // 4, (shelf + 1) * SIZE // 4)
        local = (rows[band] * 4) % 1.0
        image[band] = palette[spine][None, :, :] * (0.9 + 0.1 * np.sin(local * 40))[..., None]
        image[band][local < top[None, :]] = colour * 0.35
    return image


def facade(rng: np.random.Generator, colour: np.ndarray) -> np.ndarray:
    """A building facade: a grid of dark, faintly reflective windows."""
    rows, cols = _grid_coords()
    fu, fv = (rows * 8) % 1.0, (cols * 8) % 1.0
    window = (fu > 0.25) & (fu < 0.8) & (fv > 0.2) & (fv < 0.8)
    image = colour * (0.9 + 0.2 * fractal_noise(rng, 1.5))[..., None]
    image[window] = np.array([0.25, 0.32, 0.4]) * (0.8 + 0.4 * fractal_noise(rng, 2.0)[window])[:, None]
    return image


def foliage(rng: np.random.Generator, colour: np.ndarray) -> np.ndarray:
    """Grass or leaves: clumpy green noise."""
    clumps = fractal_noise(rng, 1.0)
    return colour * (0.55 + 0.7 * clumps)[..., None]


def plain(rng: np.random.Generator, colour: np.ndarray) -> np.ndarray:
    """A nearly uniform surface (whiteboards, light panels, glass)."""
    return colour * (0.97 + 0.03 * fractal_noise(rng, 2.0))[..., None]


GENERATORS = {
    "painted": painted, "wood": wood, "tiles": tiles, "carpet": carpet, "concrete": concrete,
    "fabric": fabric, "metal": metal, "books": books, "facade": facade, "foliage": foliage, "plain": plain,
}


def make_texture(kind: str, rng: np.random.Generator, colour: np.ndarray) -> np.ndarray:
    """A SIZE x SIZE x 3 uint8 texture of the given kind around a base colour."""
    image = GENERATORS[kind](rng, np.asarray(colour, dtype=np.float64))
    return np.clip(image * 255.0, 0, 255).astype(np.uint8)


def planar_coords(points: np.ndarray, normals: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Texture (column, row) coordinates in metres of hits (3, N): the position seen along the normal's main axis."""
    ax, ay, az = np.abs(normals)
    facing_x = (ax >= ay) & (ax >= az)
    facing_z = (az > ax) & (az >= ay)
    horizontal = np.where(facing_x, points[1], points[0])
    # Vertical faces map world z to rows (downwards), so stripes and planks stand upright.
    vertical = np.where(facing_z, points[1], -points[2])
    return horizontal, vertical


def texel_table(textures: list[np.ndarray]) -> np.ndarray:
    """Textures (each SIZE x SIZE x 3 uint8) as one float32 table (3, count * SIZE * SIZE) for `sample`."""
    # Channel-planar float texels make the per-pixel lookup a single fast gather.
    return np.ascontiguousarray(np.stack(textures).reshape(-1, 3).T, dtype=np.float32) * np.float32(1 / 255)


def sample(texels: np.ndarray, texture_index: np.ndarray, points: np.ndarray, normals: np.ndarray,
           metres_per_tile: np.ndarray) -> np.ndarray:
    """Colours (3, N) in [0, 1] of hits (3, N) with the given texture indices, from a `texel_table`."""
    horizontal, vertical = planar_coords(points, normals)
    scale = np.float32(SIZE) / metres_per_tile
    col = (horizontal * scale).astype(np.int32) & (SIZE - 1)
    row = (vertical * scale).astype(np.int32) & (SIZE - 1)
    return np.take(texels, (texture_index * SIZE + row) * SIZE + col, axis=1)
