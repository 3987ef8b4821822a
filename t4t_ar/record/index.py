"""RecordingIndex: where every message of a recording lies, from its summary or from a scan of a damaged file."""

from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass, field

from mcap.records import Channel, Schema


@dataclass(frozen=True)
class Block:
    """A chunk (or a message outside chunks) in the data section, with its messages' log times by channel id.

    A chunk a scan found damaged has no times but `damage` (why, one sentence) and, when its own header places it
    between its neighbours, `lost_ns`: the time of the frame it held."""

    offset: int
    length: int
    is_chunk: bool
    times: dict[int, tuple[int, ...]]
    damage: str | None = None
    lost_ns: int | None = None

    @property
    def start_ns(self) -> int:
        """The earliest log time in the block."""
        return min((min(times) for times in self.times.values() if times), default=0)


@dataclass
class RecordingIndex:
    """Schemas, channels and blocks of a recording, its t4t_ar metadata, and what was lost if it was damaged."""

    schemas: dict[int, Schema]
    channels: dict[int, Channel]
    blocks: list[Block]
    metadata: dict[str, str] = field(default_factory=dict)
    recovered: bool = False
    lost: str | None = None

    def channel_ids(self, topic: str) -> set[int]:
        """The ids of the channels that carry `topic` (usually one)."""
        return {channel.id for channel in self.channels.values() if channel.topic == topic}

    def times(self, topic: str) -> list[int]:
        """The sorted log times of every message on `topic`."""
        ids = self.channel_ids(topic)
        return sorted(t for block in self.blocks for cid in ids for t in block.times.get(cid, ()))

    def topic_counts(self) -> dict[str, int]:
        """Message count of every topic with at least one message."""
        counts: dict[str, int] = defaultdict(int)
        for block in self.blocks:
            for channel_id, times in block.times.items():
                if channel_id in self.channels and times:
                    counts[self.channels[channel_id].topic] += len(times)
        return dict(counts)

    def blocks_by_time(self, topics: set[str]) -> dict[int, list[Block]]:
        """For every log time of a message on `topics`, the blocks that hold such messages at that time."""
        ids = {channel.id for channel in self.channels.values() if channel.topic in topics}
        found: dict[int, list[Block]] = defaultdict(list)
        for block in self.blocks:
            for t in {t for cid in ids for t in block.times.get(cid, ())}:
                found[t].append(block)
        return dict(found)
