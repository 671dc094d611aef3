"""What the medium reads and changes of the core's EDCA queues between its runs: the frames queued at a node,
and a newer frame put in place of a queued one with the same replace key."""

from __future__ import annotations

from radios.ieee80211p.frames import Frame, Reason
from radios.ieee80211p.runner import CoreRunner


def queued_ids(core: CoreRunner, station: int) -> list[int]:
    """The frames queued at a node, by access category and in queue order."""
    queues, counters = core.queues[station], core.counters[station]
    size = queues.shape[1]
    return [int(queues[ac, (counters[ac]["head"] + i) % size]["frame_id"])
            for ac in range(queues.shape[0]) for i in range(int(counters[ac]["queued"]))]


def same_key_slot(core: CoreRunner, frames: dict[int, Frame], station: int, frame: Frame) -> int | None:
    """Where the frame's queue holds a frame with its replace key (None: nowhere, or no key)."""
    counter, queue = core.counters[station, frame.ac], core.queues[station, frame.ac]
    if frame.replace_key is not None:
        for i in range(int(counter["queued"])):
            slot = (int(counter["head"]) + i) % queue.size
            if frames[int(queue[slot]["frame_id"])].replace_key == frame.replace_key:
                return slot
    return None


def replace_or_refuse(core: CoreRunner, frames: dict[int, Frame], station: int, frame: Frame,
                      airtime_ns: int) -> tuple[Frame, Reason] | None:
    """Put the frame in place of a queued one with the same replace key (returning that one), or refuse it if
    its queue is full; None: it is to be queued. `frames` holds the frames queued or on air, by id."""
    queue = core.queues[station, frame.ac]
    slot = same_key_slot(core, frames, station, frame)
    if slot is not None:
        old = frames.pop(int(queue[slot]["frame_id"]))
        queue[slot] = (frame.frame_id, airtime_ns)
        frames[frame.frame_id] = frame
        return old, Reason.REPLACED
    if core.counters[station, frame.ac]["queued"] >= queue.size:
        return frame, Reason.QUEUE_FULL
    return None
