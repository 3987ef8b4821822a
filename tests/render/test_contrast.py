"""Contrast science against published reference values: WCAG ratios, Machado et al. (2009), Sharma et al. (2005)."""

import numpy as np
import pytest

from t4t_ar.render.contrast import (
    OPTICAL_DISPLAY_GAIN,
    OPTICAL_TRANSMISSION,
    boundary_contrast,
    contrast_ratio,
    delta_e_2000,
    delta_e_2000_lab,
    machado_matrix,
    optical_luminance,
    relative_luminance,
    simulate_cvd,
)


@pytest.mark.parametrize("first, second, ratio", [
    ((0, 0, 0), (255, 255, 255), 21.0),
    ((118, 118, 118), (255, 255, 255), 4.54),   # #767676, the lightest grey that passes AA on white
    ((119, 119, 119), (255, 255, 255), 4.48),   # #777777 just fails
    ((255, 0, 0), (255, 255, 255), 4.00),
    ((0, 0, 255), (255, 255, 255), 8.59),
    ((255, 255, 0), (0, 0, 0), 19.56),
])
def test_wcag_contrast_of_known_pairs(first, second, ratio):
    assert contrast_ratio(first, second) == pytest.approx(ratio, abs=0.006)
    assert contrast_ratio(second, first) == pytest.approx(ratio, abs=0.006)


def test_relative_luminance_weights():
    assert relative_luminance((255, 255, 255)) == pytest.approx(1.0)
    assert relative_luminance((255, 0, 0)) == pytest.approx(0.2126)
    assert relative_luminance((0, 255, 0)) == pytest.approx(0.7152)
    assert relative_luminance((128, 128, 128)) == pytest.approx(0.2158605, abs=1e-6)


# Machado, Oliveira and Fernandes (2009), the simulation matrices at severity 1.0 (their Table 1).
MACHADO = {
    "protan": [[0.152286, 1.052583, -0.204868], [0.114503, 0.786281, 0.099216], [-0.003882, -0.048116, 1.051998]],
    "deutan": [[0.367322, 0.860646, -0.227968], [0.280085, 0.672501, 0.047413], [-0.011820, 0.042940, 0.968881]],
    "tritan": [[1.255528, -0.076749, -0.178779], [-0.078411, 0.930809, 0.147602], [0.004733, 0.691367, 0.303900]],
}


@pytest.mark.parametrize("deficiency", sorted(MACHADO))
def test_machado_matrices_at_full_severity(deficiency):
    np.testing.assert_allclose(machado_matrix(deficiency, 1.0), MACHADO[deficiency], atol=1e-6)
    np.testing.assert_allclose(machado_matrix(deficiency, 0.0), np.eye(3), atol=1e-6)


def test_simulation_merges_red_and_green_for_deutans_only():
    red, green = (220, 40, 40), (40, 160, 40)
    normal = float(delta_e_2000(red, green))
    assert float(delta_e_2000(red, green, "deutan")) < normal / 2
    assert float(delta_e_2000(red, green, "protan")) < normal / 2
    assert float(delta_e_2000(red, green, "tritan")) > normal * 0.6
    grey = np.array([[128, 128, 128]])
    np.testing.assert_allclose(simulate_cvd(grey, "deutan"), grey, atol=1.0)  # greys stay grey
    with pytest.raises(ValueError, match="unknown colour-vision deficiency"):
        simulate_cvd(grey, "achromat")


# Sharma, Wu and Dalal (2005), "The CIEDE2000 color-difference formula", Table 1 (pair number, Lab 1, Lab 2, dE00).
SHARMA = [
    (1, (50.0000, 2.6772, -79.7751), (50.0000, 0.0000, -82.7485), 2.0425),
    (2, (50.0000, 3.1571, -77.2803), (50.0000, 0.0000, -82.7485), 2.8615),
    (3, (50.0000, 2.8361, -74.0200), (50.0000, 0.0000, -82.7485), 3.4412),
    (7, (50.0000, 0.0000, 0.0000), (50.0000, -1.0000, 2.0000), 2.3669),
    (17, (50.0000, 2.5000, 0.0000), (73.0000, 25.0000, -18.0000), 27.1492),
    (18, (50.0000, 2.5000, 0.0000), (61.0000, -5.0000, 29.0000), 22.8977),
    (25, (60.2574, -34.0099, 36.2677), (60.4626, -34.1751, 39.4387), 1.2644),
    (34, (2.0776, 0.0795, -1.1350), (0.9033, -0.0636, -0.5514), 0.9082),
]


@pytest.mark.parametrize("pair, first, second, expected", SHARMA, ids=[f"pair {p[0]}" for p in SHARMA])
def test_ciede2000_against_sharma(pair, first, second, expected):
    assert float(delta_e_2000_lab(first, second)) == pytest.approx(expected, abs=1e-4)


def test_optical_display_adds_light_and_black_adds_nothing():
    wall = (240, 240, 235)
    assert optical_luminance(wall, (0, 0, 0)) == pytest.approx(optical_luminance(wall))
    seen = OPTICAL_TRANSMISSION * relative_luminance(wall)
    assert optical_luminance(wall, (255, 255, 255)) == pytest.approx(seen + OPTICAL_DISPLAY_GAIN)


def test_boundary_contrast_is_judged_where_it_is_weakest():
    surround = np.zeros((40, 60, 3), np.uint8)
    surround[:, :30] = 255  # white on the left, black on the right
    shown = surround.copy()
    mask = np.zeros((40, 60), bool)
    mask[10:30, 20:40] = True
    shown[mask] = 255  # a white overlay: invisible against the white side, 21:1 against the black
    low = boundary_contrast(shown, shown, mask, percentile=5)
    high = boundary_contrast(shown, shown, mask, percentile=95)
    assert low == pytest.approx(1.0, abs=0.01) and high == pytest.approx(21.0, abs=0.01)
