"""t4t-ar: augmented-reality overlays of transparent objects for people with low vision."""

__version__ = "0.1.0"
