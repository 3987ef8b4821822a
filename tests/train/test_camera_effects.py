"""Camera effects augmentation: seeded, in range, and each effect does what it says."""

from __future__ import annotations

import numpy as np

from t4t_ar.train import camera_effects as ce


def picture() -> np.ndarray:
    rng = np.random.default_rng(0)
    image = np.full((60, 80, 3), 0.5, np.float32)
    image[:, ::8] = 0.95  # sharp stripes, so blur shows
    return np.clip(image + rng.normal(0, 0.01, image.shape).astype(np.float32), 0, 1)


def test_the_same_seed_gives_the_same_picture() -> None:
    first = ce.camera_effects(picture(), 1.0, np.random.default_rng(3))
    again = ce.camera_effects(picture(), 1.0, np.random.default_rng(3))
    other = ce.camera_effects(picture(), 1.0, np.random.default_rng(4))
    assert np.array_equal(first, again) and not np.array_equal(first, other)
    assert first.shape == (60, 80, 3) and first.dtype == np.float32
    assert first.min() >= 0.0 and first.max() <= 1.0


def test_no_chance_leaves_the_picture_alone() -> None:
    assert np.array_equal(ce.camera_effects(picture(), 0.0, np.random.default_rng(0)), picture())


def test_each_effect_changes_the_picture_as_a_camera_would() -> None:
    image, rng = picture(), np.random.default_rng(1)
    sharpness = np.abs(np.diff(image, axis=1)).mean()
    assert np.abs(np.diff(ce.motion_blur(image, rng), axis=1)).mean() < sharpness
    assert np.abs(np.diff(ce.defocus(image, rng), axis=1)).mean() < sharpness
    vignetted = ce.vignetting(image, rng)
    assert vignetted[:5, :5].mean() < vignetted[25:35, 35:45].mean()
    balanced = ce.white_balance(image, rng)
    assert not np.allclose(balanced[..., 0] / balanced[..., 2], 1.0, atol=0.01)
    assert np.abs(ce.exposure(image, rng).mean() - image.mean()) > 0.02
    assert np.abs(ce.noise(image, rng) - image).mean() > 0.001
    assert 0 < np.abs(ce.jpeg(image, rng) - image).mean() < 0.1
