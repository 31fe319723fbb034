"""Feed a localizer from the stream: the one loop of live runs and replays.

Every message of the stream, and every output (estimates, the localizer's notes), goes to
each subscriber in order: the scorer, the trace recorder, a progress line. The stack sees
only its inputs, through the `Localizer` interface; ground truth and events never reach it.
"""

from __future__ import annotations

import time as wallclock
from typing import Protocol
from collections.abc import Iterable

from harness.stream import (EVENT, ESTIMATE, IMAGE, INITIAL_POSE, LOCALIZER_NOTE, ODOM, SCAN, TF_STATIC, Delivery,
                            Estimate, Event)
from harness.timing import InterleavedReference
from stack.msgs import Quaternion



class Subscriber(Protocol):
    def on_message(self, d: Delivery) -> None: ...


def pump(stream: Iterable[Delivery], localizer, subscribers: Iterable[Subscriber],
         reference: InterleavedReference | None = None, scan_topic: str = SCAN, image_topic: str = IMAGE) -> None:
    """Deliver `stream` to `localizer` in order. The localizer is initialised by the first
    INITIAL_POSE (None: a global start), or globally by the first sensor message before one.
    It localizes on the scans of `scan_topic` and reads the images of `image_topic`; a robot's
    other lidars' scans and other cameras' images go to the subscribers only. `reference`:
    timed after every scan update, its figure goes with the update's time."""
    feed = Feed(localizer, subscribers, reference, scan_topic, image_topic)
    for d in stream:
        feed(d)


class Feed:
    """One localizer and its subscribers, fed one message at a time (`feed(d)`): what `pump`
    does with each message of its stream. Several feeds may take the same stream in lockstep
    (harness/scenario/runner.py run_shared), each with its own localizer and subscribers."""

    def __init__(self, localizer, subscribers: Iterable[Subscriber], reference: InterleavedReference | None = None,
                 scan_topic: str = SCAN, image_topic: str = IMAGE) -> None:
        self.localizer, self.subscribers, self.reference = localizer, list(subscribers), reference
        self.scan_topic, self.image_topic = scan_topic, image_topic
        self.started = False

    def _publish(self, d: Delivery) -> None:
        for s in self.subscribers:
            s.on_message(d)

    def __call__(self, d: Delivery) -> None:
        self._publish(d)
        localizer, topic, msg = self.localizer, d.topic, d.msg
        if topic == ODOM or topic == self.scan_topic or topic == self.image_topic:
            if not self.started:
                localizer.initialize(None)
                self.started = True
            if topic == ODOM:
                localizer.on_odometry(msg)
            elif topic == self.image_topic:
                localizer.on_image(*msg)
            else:
                t0 = wallclock.process_time()  # CPU time, as the reference's (harness/timing.py)
                estimate = localizer.on_scan(msg)
                spent = wallclock.process_time() - t0
                at = self.reference.tick(spent) if self.reference is not None else float("nan")
                if estimate is not None:
                    self._publish(Delivery(d.time, ESTIMATE, Estimate(estimate, spent, at)))
        elif topic == TF_STATIC:
            for m in msg:
                localizer.on_static_transform(m.parent, m.child, m.xyz[0], m.xyz[1], Quaternion(*m.quaternion).yaw())
        elif topic == INITIAL_POSE:
            if not self.started:
                localizer.initialize(msg)
                self.started = True
        else:
            return  # the localizer never sees the others (ground truth, the map, events): no notes to take
        for _, note in localizer.take_notes():
            self._publish(Delivery(d.time, EVENT, Event(LOCALIZER_NOTE, note)))
