"""The cyclic garbage collector around bulk loading (issue 14 part 9).

A replay reads a bag into some 10^5 small long-lived objects (messages, deliveries,
poses) that hold no reference cycles. While they are being made, every generation-2
collection walks all of them again: about a third of a replay's CPU time on a 1500-scan
bag. `paused()` switches the collector off while they are made; `frozen()` then moves
everything alive into the collector's permanent generation (gc.freeze) for the pump, so
the collections the pump's own garbage triggers do not walk the bag, and moves it back
(gc.unfreeze) when the pump ends. Reference counting frees objects as before either way;
only cyclic garbage made inside waits for the collector to be on again.
"""

from __future__ import annotations

import contextlib
import gc


@contextlib.contextmanager
def paused():
    was = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was:
            gc.enable()


@contextlib.contextmanager
def frozen():
    gc.freeze()
    try:
        yield
    finally:
        gc.unfreeze()
