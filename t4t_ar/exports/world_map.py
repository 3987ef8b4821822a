"""The world map of a recording as PLY: the map `t4t-ar view` shows, from the recorded point clouds, or, for a
raw recording, from its frames' depth (glass made solid) and poses, in the palette's colours."""

from __future__ import annotations

from pathlib import Path

from t4t_ar.perception.fusion import MAP, PointCloud, write_ply
from t4t_ar.perception.scene import SceneAnalyser
from t4t_ar.perception.world_map import recorded_cloud
from t4t_ar.record.errors import RecordingError
from t4t_ar.record.points import decode_points
from t4t_ar.record.reader import RecordingReader
from t4t_ar.record.schema import POINTS_TOPIC
from t4t_ar.render.overlay import OverlayRenderer


def world_map(reader: RecordingReader, renderer: OverlayRenderer) -> PointCloud:
    """The majority-label voxel map of the recording's point clouds, or of its depth and poses without them."""
    world = MAP.new_map()
    for _topic, time_ns, message in reader.messages([POINTS_TOPIC]):
        try:
            world.integrate(decode_points(message))
        except RecordingError as error:  # a malformed cloud costs its frame only
            reader.mark_damaged(time_ns, str(error))
    if len(world) == 0:
        analyser = SceneAnalyser(tracking=False)  # as the viewer maps it, whose frames come in any order
        for frame in reader:
            cloud = recorded_cloud(frame, renderer, analyser)
            if cloud is not None:
                world.integrate(cloud)
    return world.cloud()


def export_ply(reader: RecordingReader, renderer: OverlayRenderer, path: Path) -> int:
    """Writes the world map as PLY; returns its voxel count (RecordingError when nothing could be mapped)."""
    cloud = world_map(reader, renderer)
    if len(cloud) == 0:
        raise RecordingError(f"{reader.path}: nothing to map (no point clouds, and no frame with a pose and depth)")
    write_ply(cloud, path)
    return len(cloud)
