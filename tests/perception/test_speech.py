"""Speech with the real espeak-ng, earcons, stereo panning and the background synthesis queue."""

from __future__ import annotations

import struct

import numpy as np
import pytest

from t4t_ar.perception.guidance import FeedbackEvent, Priority
from t4t_ar.perception.speech import (
    MISSING_ESPEAK_WARNING,
    AudioClip,
    Speaker,
    SpeechError,
    SpeechQueue,
    earcon,
    find_espeak,
    pan,
    parse_wav,
)

needs_espeak = pytest.mark.skipif(find_espeak() is None, reason="espeak-ng is not installed")
SENTENCE = "glass door, 12 o'clock, 2 metres"


def rms(samples: np.ndarray) -> float:
    return float(np.sqrt(np.mean(samples.astype(np.float64) ** 2)))


def speech(text: str, bearing: float | None = 0.0, t: int = 0) -> FeedbackEvent:
    return FeedbackEvent("speech", text, bearing, 2.0, int(Priority.ANNOUNCEMENT), t, text)


def vibration(bearing: float | None = 0.0, t: int = 0) -> FeedbackEvent:
    return FeedbackEvent("vibration", "obstacle, 0.8 metres", bearing, 0.8, int(Priority.OBSTACLE), t, "obstacle")


@pytest.fixture(scope="module")
def speaker() -> Speaker:
    return Speaker()


@needs_espeak
def test_a_sentence_is_22050_hz_mono_speech(speaker: Speaker) -> None:
    clip = speaker.say(SENTENCE)
    assert (clip.sample_rate, clip.channels, clip.samples.dtype) == (22050, 1, np.int16)
    assert 0.5 < clip.duration_s < 4.0
    assert rms(clip.samples) > 500


@needs_espeak
def test_the_same_text_comes_from_the_cache(speaker: Speaker) -> None:
    first = speaker.say("chair, 1 o'clock, 2.5 metres")
    assert speaker.say("chair, 1 o'clock, 2.5 metres") is first
    assert not first.samples.flags.writeable


@needs_espeak
def test_a_text_starting_with_a_dash_is_spoken_not_parsed(speaker: Speaker) -> None:
    dashed = speaker.say("-v nonexistent door")
    assert dashed.duration_s > 0.5 and rms(dashed.samples) > 500
    assert dashed.duration_s > speaker.say("door").duration_s


@needs_espeak
def test_a_failing_espeak_raises_a_clear_error() -> None:
    with pytest.raises(SpeechError, match="espeak-ng failed .*voice"):
        Speaker(voice="nonexistent").say("hello")


def test_a_wav_with_espeaks_bogus_sizes_is_read_to_its_end() -> None:
    pcm = np.array([0, 1000, -1000, 32767, -32768, 7], "<i2").tobytes()
    fmt = struct.pack("<4sIHHIIHH", b"fmt ", 16, 1, 1, 22050, 44100, 2, 16)
    wav = b"RIFF" + struct.pack("<I", 0x7FFFF024) + b"WAVE" + fmt + b"data" + struct.pack("<I", 0x7FFFF000) + pcm
    clip = parse_wav(wav)
    assert (clip.sample_rate, clip.channels) == (22050, 1)
    np.testing.assert_array_equal(clip.samples[:, 0], [0, 1000, -1000, 32767, -32768, 7])


def test_a_wav_that_is_not_16_bit_pcm_is_refused() -> None:
    fmt = struct.pack("<4sIHHIIHH", b"fmt ", 16, 3, 1, 22050, 88200, 4, 32)
    with pytest.raises(SpeechError, match="not 16-bit PCM"):
        parse_wav(b"RIFF\0\0\0\0WAVE" + fmt + b"data\0\0\0\0" + bytes(8))
    with pytest.raises(SpeechError, match="no WAV"):
        parse_wav(b"")


def test_the_vibration_earcon_is_two_60_ms_beeps() -> None:
    clip = earcon("vibration")
    assert (clip.sample_rate, clip.channels) == (22050, 1)
    assert clip.samples.shape[0] == 3 * 1323
    beeps = np.abs(clip.samples[:, 0]).reshape(3, 1323).max(axis=1)
    assert beeps[0] > 10000 and beeps[1] == 0 and beeps[2] > 10000
    assert earcon("vibration", sample_rate=48000).samples.shape[0] == 3 * 2880
    with pytest.raises(ValueError, match="no earcon"):
        earcon("speech")


def test_pan_is_constant_power() -> None:
    mono = AudioClip(np.full((100, 1), 10000, np.int16), 22050)
    right = pan(mono, 90.0).samples
    assert right.shape == (100, 2) and (right[:, 0] == 0).all() and (right[:, 1] == 10000).all()
    assert (pan(mono, -200.0).samples == [10000, 0]).all()
    centre = pan(mono, 0.0).samples
    assert (centre[:, 0] == centre[:, 1]).all() and (centre[:, 0] == 7071).all()
    assert (pan(mono, None).samples == centre).all()
    half = pan(mono, 45.0).samples.astype(np.float64)
    assert half[0, 1] > half[0, 0] and np.hypot(*half[0]) == pytest.approx(10000, abs=1)


@needs_espeak
def test_the_queue_returns_clips_in_submission_order(speaker: Speaker) -> None:
    with SpeechQueue(speaker) as queue:
        events = [speech("path left", bearing=-30.0, t=1), vibration(bearing=90.0, t=2), speech("path right", t=3)]
        for event in events:
            queue.submit(event)
        done = queue.drain()
        assert [event for event, _ in done] == events
        assert queue.ready() == []
        assert queue.synthesis_seconds > 0
    left_speech, right_earcon = done[0][1].samples, done[1][1].samples
    assert rms(left_speech[:, 0]) > 1.5 * rms(left_speech[:, 1])
    assert done[1][1].channels == 2 and (right_earcon[:, 0] == 0).all() and rms(right_earcon[:, 1]) > 1000


@needs_espeak
def test_ready_does_not_wait(speaker: Speaker) -> None:
    with SpeechQueue(speaker) as queue:
        collected = queue.ready()
        for i in range(3):
            queue.submit(speech(f"step {i + 1}", t=i))
        collected += queue.ready()
        collected += queue.drain()
    assert [event.text for event, _ in collected] == ["step 1", "step 2", "step 3"]


def test_without_espeak_it_warns_once_and_gives_only_earcons(capsys: pytest.CaptureFixture[str]) -> None:
    missing = Speaker(executable="/nonexistent/espeak-ng")
    assert not missing.available
    with SpeechQueue(missing) as queue:
        queue.submit(speech(SENTENCE, t=1))
        queue.submit(vibration(t=2))
        queue.submit(speech("path forward", t=3))
        done = queue.drain()
    assert [event.kind for event, _ in done] == ["vibration"]
    assert capsys.readouterr().err.splitlines() == [MISSING_ESPEAK_WARNING]
    with pytest.raises(SpeechError, match="not found"):
        missing.say(SENTENCE)


def test_a_queue_without_a_speaker_records_no_speech(capsys: pytest.CaptureFixture[str]) -> None:
    with SpeechQueue(None) as queue:
        queue.submit(speech(SENTENCE))
        assert queue.drain() == []
    assert capsys.readouterr().err.count("espeak-ng not found") == 1


def test_a_closed_queue_takes_no_more_events() -> None:
    queue = SpeechQueue(None)
    queue.close()
    with pytest.raises(RuntimeError, match="closed"):
        queue.submit(vibration())


@needs_espeak
def test_a_failed_synthesis_is_raised_to_the_caller() -> None:
    with SpeechQueue(Speaker(voice="nonexistent")) as queue:
        queue.submit(speech("hello"))
        queue.submit(vibration())
        with pytest.raises(SpeechError, match="espeak-ng failed"):
            queue.drain()
        assert [event.kind for event, _ in queue.ready()] == ["vibration"]
