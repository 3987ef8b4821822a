"""Guidance events and audio written by RecordingWriter, read back exactly, and accepted by Rerun."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from foxglove_schemas_protobuf.Log_pb2 import Log
from foxglove_schemas_protobuf.RawAudio_pb2 import RawAudio
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

from recording_fixtures import make_frame
from t4t_ar.perception.guidance import FeedbackEvent, Priority
from t4t_ar.perception.speech import AudioClip, earcon, pan
from t4t_ar.record import RecordingError, RecordingReader, RecordingWriter
from t4t_ar.record.events import (
    GUIDANCE_EVENTS_TOPIC,
    decode_audio,
    decode_event,
    encode_audio,
    encode_event,
)
from t4t_ar.record.schema import AUDIO_TOPIC, GUIDANCE_TOPIC

RERUN = Path(sys.executable).with_name("rerun")
if not RERUN.exists():
    RERUN = Path(shutil.which("rerun") or RERUN)
needs_rerun = pytest.mark.skipif(not RERUN.exists(), reason="the rerun command line (rerun-sdk) is not installed")


def frame_events(t0: int, first: bool) -> list[FeedbackEvent]:
    """The events the assistive loop might give for a frame at t0; all of them for the first frame, else one."""
    events = [
        FeedbackEvent("vibration", "obstacle, 0.8 metres", 0.0, 0.8, int(Priority.OBSTACLE), t0 + 1, "obstacle"),
        FeedbackEvent("speech", "glass door ahead, 1.5 metres", -12.5, 1.6, int(Priority.GLASS_AHEAD), t0 + 2,
                      "glass door"),
        FeedbackEvent("speech", "path left", None, None, int(Priority.ANNOUNCEMENT), t0 + 20_000_000, "left"),
    ]
    return events if first else events[:1]


def clips() -> list[AudioClip]:
    rng = np.random.default_rng(0)
    stereo = AudioClip(rng.integers(-32768, 32768, (500, 2)).astype(np.int16), 22050)
    return [pan(earcon("vibration"), 0.0), stereo, AudioClip(np.array([[-32768], [0], [32767]], np.int16), 16000)]


@pytest.fixture(scope="module")
def written(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, list[FeedbackEvent], list[AudioClip]]:
    """Two frames, each followed by guidance events and their audio, as the assistive loop writes them."""
    path = tmp_path_factory.mktemp("events") / "guided.mcap"
    frames = [make_frame(i) for i in range(2)]
    audio = clips()
    events: list[FeedbackEvent] = []
    with RecordingWriter(path) as writer:
        for frame in frames:
            writer.write_frame(frame)
            for event in frame_events(frame.timestamp_ns, first=not events):
                for topic, message in encode_event(event):
                    writer.write_message(topic, message, event.timestamp_ns)
                if len(events) < len(audio):
                    writer.write_message(AUDIO_TOPIC, encode_audio(audio[len(events)], event.timestamp_ns),
                                         event.timestamp_ns)
                events.append(event)
    return path, events, audio


def read(path: Path) -> dict[str, list[tuple[int, object]]]:
    found: dict[str, list[tuple[int, object]]] = {}
    with open(path, "rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        for _, channel, message, proto in reader.iter_decoded_messages(log_time_order=True):
            found.setdefault(channel.topic, []).append((message.log_time, proto))
    return found


def rerun(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([str(RERUN), *args], capture_output=True, text=True, timeout=60)


def test_events_come_back_exactly(written: tuple[Path, list[FeedbackEvent], list[AudioClip]]) -> None:
    path, events, _ = written
    structs = read(path)[GUIDANCE_EVENTS_TOPIC]
    assert [decode_event(struct, log_time) for log_time, struct in structs] == events


def test_the_log_carries_the_sentence_the_urgency_and_the_kind(
        written: tuple[Path, list[FeedbackEvent], list[AudioClip]]) -> None:
    path, events, _ = written
    logs = read(path)[GUIDANCE_TOPIC]
    assert [(log.message, log.level, log.name) for _, log in logs] == [
        ("obstacle, 0.8 metres", Log.Level.ERROR, "t4t_ar.guidance.vibration"),
        ("glass door ahead, 1.5 metres", Log.Level.WARNING, "t4t_ar.guidance.speech"),
        ("path left", Log.Level.INFO, "t4t_ar.guidance.speech"),
        ("obstacle, 0.8 metres", Log.Level.ERROR, "t4t_ar.guidance.vibration"),
    ]
    assert [log.timestamp.ToNanoseconds() for _, log in logs] == [log_time for log_time, _ in logs] == [
        event.timestamp_ns for event in events]


def test_audio_comes_back_exactly(written: tuple[Path, list[FeedbackEvent], list[AudioClip]]) -> None:
    path, events, audio = written
    messages = read(path)[AUDIO_TOPIC]
    assert [message.format for _, message in messages] == ["pcm-s16"] * 3
    assert [message.timestamp.ToNanoseconds() for _, message in messages] == [e.timestamp_ns for e in events[:3]]
    for (_, message), clip in zip(messages, audio):
        back = decode_audio(message)
        assert (back.sample_rate, back.channels, back.samples.dtype) == (clip.sample_rate, clip.channels, np.int16)
        np.testing.assert_array_equal(back.samples, clip.samples)


def test_the_recording_reader_sees_frames_events_and_audio(
        written: tuple[Path, list[FeedbackEvent], list[AudioClip]]) -> None:
    path, events, audio = written
    with RecordingReader(path) as reader:
        assert len(reader) == 2
        info = reader.info()
        back = [decode_event(message, t) for _, t, message in reader.messages([GUIDANCE_EVENTS_TOPIC])]
        sounds = [decode_audio(message) for _, _, message in reader.messages([AUDIO_TOPIC])]
    assert info.has_guidance and info.has_audio
    assert back == events
    assert [clip.samples.shape for clip in sounds] == [clip.samples.shape for clip in audio]


def test_audio_is_little_endian_and_interleaved() -> None:
    clip = AudioClip(np.array([[1, -2], [256, 3]], np.int16), 8000)
    message = encode_audio(clip, 5)
    assert message.data == bytes([1, 0, 0xFE, 0xFF, 0, 1, 3, 0])
    assert (message.sample_rate, message.number_of_channels, message.timestamp.ToNanoseconds()) == (8000, 2, 5)


def test_other_audio_formats_are_refused() -> None:
    with pytest.raises(RecordingError, match="'opus' is not supported"):
        decode_audio(RawAudio(format="opus", data=b"\0\0", sample_rate=48000, number_of_channels=1))
    with pytest.raises(RecordingError, match="3 bytes"):
        decode_audio(RawAudio(format="pcm-s16", data=b"\0\0\0", sample_rate=48000, number_of_channels=1))


def test_a_struct_without_the_event_fields_is_refused() -> None:
    _, struct = encode_event(frame_events(0, first=True)[1])[1]
    del struct["subject"]
    with pytest.raises(RecordingError, match="lacks subject"):
        decode_event(struct, 7)


@needs_rerun
def test_rerun_checks_and_converts_the_recording(written: tuple[Path, list[FeedbackEvent], list[AudioClip]],
                                                 tmp_path: Path) -> None:
    path, _, _ = written
    check = rerun("mcap", "check", str(path))
    assert check.returncode == 0, check.stdout + check.stderr
    rows = [line.split() for line in check.stdout.splitlines()]
    statuses = {row[3]: row[0] for row in rows if len(row) >= 4 and row[3].startswith("/")}
    assert {statuses[topic] for topic in (GUIDANCE_TOPIC, GUIDANCE_EVENTS_TOPIC, AUDIO_TOPIC)} == {"ok"}
    rrd = tmp_path / "guided.rrd"
    convert = rerun("mcap", "convert", str(path), "-o", str(rrd))
    assert convert.returncode == 0, convert.stderr
    assert rrd.stat().st_size > 0
