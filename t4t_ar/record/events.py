"""Guidance events and their audio as recording messages, and back.

Each event is two messages at the same log time: a foxglove Log on /guidance (the sentence, which Rerun shows as
a TextLog) and a google.protobuf.Struct on /guidance/events with the structured fields. The event's time is the
log time: a Struct holds numbers as doubles, which cannot hold nanoseconds since 1970 exactly.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from foxglove_schemas_protobuf.Log_pb2 import Log
from foxglove_schemas_protobuf.RawAudio_pb2 import RawAudio
from google.protobuf.message import Message
from google.protobuf.struct_pb2 import Struct

from t4t_ar.perception.guidance import FeedbackEvent, Priority
from t4t_ar.perception.speech import AudioClip
from t4t_ar.record.codec import timestamp
from t4t_ar.record.errors import RecordingError
from t4t_ar.record.schema import AUDIO_TOPIC, GUIDANCE_EVENTS_TOPIC, GUIDANCE_TOPIC

LOG_NAME_PREFIX = "t4t_ar.guidance."
AUDIO_FORMAT = "pcm-s16"

_LEVELS: dict[int, Log.Level.ValueType] = {Priority.OBSTACLE: Log.Level.ERROR, Priority.GLASS_AHEAD: Log.Level.WARNING}
_STRING_FIELDS = ("kind", "text", "subject")
_NUMBER_FIELDS = ("bearing_deg", "distance_m", "priority")


def encode_event(event: FeedbackEvent) -> list[tuple[str, Message]]:
    """The event's two messages: (GUIDANCE_TOPIC, Log) and (GUIDANCE_EVENTS_TOPIC, Struct); write both at its time."""
    log = Log(timestamp=timestamp(event.timestamp_ns), level=_LEVELS.get(event.priority, Log.Level.INFO),
              message=event.text, name=LOG_NAME_PREFIX + event.kind)
    fields = Struct()
    fields.update({name: getattr(event, name) for name in (*_STRING_FIELDS, *_NUMBER_FIELDS)})
    return [(GUIDANCE_TOPIC, log), (GUIDANCE_EVENTS_TOPIC, fields)]


def decode_event(struct_message: Struct, log_time_ns: int) -> FeedbackEvent:
    """The event of a /guidance/events Struct; its time is the message's log time."""
    values: dict[str, Any] = dict(struct_message.items())  # JSON values, of any type
    missing = [name for name in (*_STRING_FIELDS, *_NUMBER_FIELDS) if name not in values]
    if missing:
        raise RecordingError(f"{GUIDANCE_EVENTS_TOPIC} at {log_time_ns} ns lacks {', '.join(missing)}")
    try:
        return FeedbackEvent(
            kind=values["kind"], text=values["text"], bearing_deg=_optional_float(values["bearing_deg"]),
            distance_m=_optional_float(values["distance_m"]), priority=int(values["priority"]),
            timestamp_ns=int(log_time_ns), subject=values["subject"],
        )
    except (TypeError, ValueError) as error:
        raise RecordingError(f"{GUIDANCE_EVENTS_TOPIC} at {log_time_ns} ns is malformed: {error}") from error


def _optional_float(value: Any) -> float | None:
    return None if value is None else float(value)


def encode_audio(clip: AudioClip, timestamp_ns: int) -> RawAudio:
    """A clip as a RawAudio for AUDIO_TOPIC: pcm-s16, little-endian, channels interleaved."""
    data = np.ascontiguousarray(clip.samples, dtype="<i2").tobytes()
    return RawAudio(timestamp=timestamp(timestamp_ns), data=data, format=AUDIO_FORMAT,
                    sample_rate=clip.sample_rate, number_of_channels=clip.channels)


def decode_audio(message: RawAudio) -> AudioClip:
    """The clip of a RawAudio; only pcm-s16 is read."""
    if message.format != AUDIO_FORMAT:
        raise RecordingError(f"{AUDIO_TOPIC}: audio format {message.format!r} is not supported, only {AUDIO_FORMAT!r}")
    channels = message.number_of_channels
    if channels < 1 or message.sample_rate < 1 or len(message.data) % (2 * channels):
        raise RecordingError(f"{AUDIO_TOPIC}: {len(message.data)} bytes do not make {channels}-channel pcm-s16 "
                             f"at {message.sample_rate} Hz")
    samples = np.frombuffer(message.data, dtype="<i2").astype(np.int16).reshape(-1, channels)
    return AudioClip(samples, message.sample_rate)
