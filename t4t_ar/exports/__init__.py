"""Exports of a recording for other tools: what the wearer saw (PNG frames, an H.264 MP4), the world map (PLY)
and the whole recording for Rerun (.rrd). Above record/ (storage) and render/ (drawing), which they use."""
