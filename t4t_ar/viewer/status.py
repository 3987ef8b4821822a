"""The status line under the view: the frame, and what it shows that matters, in words (also read to screen
readers as the view's text alternative)."""

from __future__ import annotations

import math

from t4t_ar.perception.guidance import clock_direction
from t4t_ar.viewer.frame_scene import FrameScene


def status_html(title: str, rest: str, second_line: str = "", alternative: bool = False) -> str:
    """The status line: `title` in bold, then `rest` (both HTML already), an optional second line; `alternative`
    marks it as the text alternative of the view, which viewer.js reads to screen readers."""
    first = f'<p{" data-t4t-status" if alternative else ""}><strong>{title}</strong> {rest}</p>'
    return f'<div class="t4t-ar-status">{first}' + (f"<p>{second_line}</p>" if second_line else "") + "</div>"


def on_screen(scene: FrameScene) -> list[str]:
    """What the frame shows that matters, in words: each glass surface with its distance and clock direction."""
    if scene.analysis is None:
        return ["no labels in this frame"] if scene.labels is None else ["no glass in view"]
    parts = [f"{surface.name} {surface.distance_m:.1f} m ahead, {clock_direction(surface.bearing_deg)}"
             for surface in sorted(scene.analysis.glass, key=lambda s: s.distance_m or math.inf)
             if surface.distance_m is not None]
    return parts or ["no glass in view"]
