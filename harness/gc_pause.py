"""The cyclic garbage collector around bulk loading (issue 14 part 9).

A replay reads a bag into some 10^5 small long-lived objects (messages, deliveries,
poses) that hold no reference cycles. While they are being made, every collection walks
the ones made so far again: about a third of a replay's CPU time on a 1500-scan bag.
`paused()` switches the collector off while they are made and, when the block ends
normally, moves everything alive into the collector's permanent generation (gc.freeze)
before switching it on again, so no later collection walks them (the pump's own garbage is
collected as usual); `released()` around the whole replay moves it all back (gc.unfreeze)
when the replay ends, however it ends. Reference counting frees objects as before
throughout; only cyclic garbage that was alive at the freeze waits for the unfreeze.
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
        gc.freeze()  # before enabling: a collection right after would walk every object made here
    finally:
        if was:
            gc.enable()


@contextlib.contextmanager
def released():
    try:
        yield
    finally:
        gc.unfreeze()
