"""Recordings: RGB-D frames and pipeline output in MCAP files with Foxglove schemas (see `schema` for the topics)."""

from t4t_ar.record.errors import RecordingError
from t4t_ar.record.info import RecordingInfo
from t4t_ar.record.reader import RecordingReader, read_info
from t4t_ar.record.writer import RecordingWriter

__all__ = ["RecordingError", "RecordingInfo", "RecordingReader", "RecordingWriter", "read_info"]
