"""OpenCV on one thread for the per-frame cores.

OpenCV parallelises many functions (colour conversion, back projection, connected components, filters)
over its thread pool. On the small images the perception works on (a 160 x 120 frame, a window around the
hand) waking the pool costs more than the work: on this project's 2-core benchmark machine, connected
components with statistics took 62 us per call with the pool and 20 us without it, and the hand tracker as
a whole ran 25-30% faster on one thread. :func:`single_threaded` runs a function with OpenCV's pool set to
one thread and restores the caller's setting afterwards (a few tenths of a microsecond), so code outside
the cores (OpenCV's dense flow in ``gest-drake bench``, say) keeps OpenCV's own default. Changing the pool
size is not free, though (it stops or starts threads): loops over frames use :func:`one_thread` once.
"""

from __future__ import annotations

import contextlib
import functools

import cv2


def single_threaded(function):
    """Decorator: ``function`` runs with ``cv2.setNumThreads(1)``; the previous setting is restored."""

    @functools.wraps(function)
    def wrapper(*args, **kwargs):
        previous = cv2.getNumThreads()
        if previous == 1:
            return function(*args, **kwargs)
        cv2.setNumThreads(1)
        try:
            return function(*args, **kwargs)
        finally:
            cv2.setNumThreads(previous)

    return wrapper


@contextlib.contextmanager
def one_thread():
    """Context: OpenCV on one thread throughout (restored on exit). Changing OpenCV's pool size tears its
    threads down or starts them (30 us to 3 ms a call on a loaded 2-core machine), so a loop calling many
    :func:`single_threaded` cores per frame (the perception diagram's simulation) runs inside this instead:
    the cores then find one thread already and change nothing."""
    previous = cv2.getNumThreads()
    if previous != 1:
        cv2.setNumThreads(1)
    try:
        yield
    finally:
        if previous != 1:
            cv2.setNumThreads(previous)
