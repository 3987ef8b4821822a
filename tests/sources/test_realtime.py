"""Real-time playback: frames at the source's own clock, dropped rather than late."""

from __future__ import annotations

import itertools
import time

import pytest

from t4t_ar.sources.base import SourceError
from t4t_ar.sources.realtime import RealtimePlayback
from t4t_ar.sources.synthetic import SyntheticSource


@pytest.fixture(scope="module")
def source():
    # Its clock starts now, a Unix time in the billions of seconds, not at 0: playback paces by the times between.
    return SyntheticSource("corridor-glass-door", frames=12, width=160, height=120, sensor=False)


class _Clock:
    """A clock the test moves by hand, so that the playback's choices are exact."""

    def __init__(self) -> None:
        self.now = 100.0

    def __call__(self) -> float:
        return self.now

    def sleep(self, seconds: float) -> None:
        self.now += seconds


def test_a_consumer_slower_than_the_source_gets_the_newest_frame_and_the_rest_are_dropped(source):
    clock = _Clock()
    playback = RealtimePlayback(source, clock=clock, sleep=clock.sleep)
    delivered = []
    for frame, due in playback:
        delivered.append(source.frame_times().index(frame.timestamp_ns))
        assert due <= clock.now
        clock.now += 0.070  # 70 ms a frame against the source's 33 ms
    assert delivered == [0, 2, 4, 6, 8, 10, 11]  # the last frame was due before it was asked for
    assert playback.dropped == 5 and len(delivered) + playback.dropped == 12


def test_a_fast_consumer_waits_for_each_frame_and_drops_none(source):
    playback = RealtimePlayback(source)
    start = time.perf_counter()
    dues = [due for _frame, due in playback]
    assert playback.dropped == 0 and len(dues) == 12
    assert time.perf_counter() - start >= 11 / 30 - 0.01  # the source's own 0.37 s, not as fast as it can read
    assert all(later - earlier == pytest.approx(1 / 30, abs=1e-6) for earlier, later in itertools.pairwise(dues))


def test_a_source_without_timestamps_is_refused():
    class Live(SyntheticSource):
        def frame_times(self):
            return None

    with pytest.raises(SourceError, match="needs frames with known timestamps"):
        RealtimePlayback(Live("corridor-glass-door", frames=2, width=64, height=48))
