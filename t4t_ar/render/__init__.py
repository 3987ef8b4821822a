"""Rendering for low vision: contrast palettes, contrast and colour-vision science, the overlay renderer."""
