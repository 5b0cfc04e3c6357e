"""Progress bars on stderr: tqdm's on a terminal, a few plain lines anywhere else.

Redirected to a file or a pipe, a tqdm bar writes a carriage-return update every tenth of a second
(hundreds of "lines" in a log). There, :func:`progress_bar` writes one plain line per tenth of the work
instead (at most eleven per bar) and nothing for transient bars (``leave=False``). Every bar of
gest-drake goes through it.
"""

from __future__ import annotations

import sys
import time
from typing import Iterable, TextIO


def progress_bar(iterable: Iterable | None = None, total: float | None = None, desc: str = "", unit: str = "it",
                 leave: bool = True, disable: bool = False, file: TextIO | None = None):
    """A progress bar over ``iterable`` (or updated by hand up to ``total``).

    Args:
        iterable: what to iterate over (its ``len`` is the total when it has one).
        total: the amount of work, when updated by hand.
        desc, unit: how the bar names the work and its items.
        leave: keep the finished bar on screen (False: a transient bar, silent off a terminal).
        disable: no output at all.
        file: where to write (default: stderr).

    Returns:
        An object with tqdm's ``update``, ``close``, ``set_postfix``, ``n`` and ``total`` (and iteration
        when ``iterable`` is given); a context manager.
    """
    file = sys.stderr if file is None else file
    if disable or _is_terminal(file):
        from tqdm import tqdm

        return tqdm(iterable, total=total, desc=desc, unit=unit, leave=leave, disable=disable, file=file)
    return PlainProgress(iterable, total=total, desc=desc, unit=unit, leave=leave, file=file)


def _is_terminal(file) -> bool:
    try:
        return bool(file.isatty())
    except (AttributeError, ValueError):
        return False


class PlainProgress:
    """A progress bar for logs: a line at every tenth of ``total`` and one when closed."""

    STEPS = 10

    def __init__(self, iterable: Iterable | None = None, total: float | None = None, desc: str = "",
                 unit: str = "it", leave: bool = True, file: TextIO | None = None):
        self.iterable = iterable
        if total is None and iterable is not None and hasattr(iterable, "__len__"):
            total = len(iterable)
        self.total = total
        self.desc = desc
        self.unit = unit
        self.leave = leave
        self.file = sys.stderr if file is None else file
        self.n = 0
        self.postfix = ""
        self._step = 0  # tenths reported so far
        self._started = time.perf_counter()
        self._closed = False

    def __iter__(self):
        try:
            for item in self.iterable:
                yield item
                self.update()
        finally:
            self.close()

    def __len__(self) -> int:
        return int(self.total or 0)

    def __enter__(self) -> "PlainProgress":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def set_postfix(self, refresh: bool = True, **values) -> None:
        """Values shown after the count (e.g. best=0.0123)."""
        self.postfix = ", ".join(f"{key}={value}" for key, value in values.items())

    def update(self, n: float = 1) -> None:
        """Adds ``n`` items done; writes a line when another tenth of the total is reached."""
        self.n += n
        if not self.leave or not self.total or self.total <= 0:
            return
        step = min(self.STEPS, int(self.STEPS * self.n / self.total))
        if step > self._step and step < self.STEPS:
            self._step = step
            self._write(f"{100 * step // self.STEPS}%")

    def close(self) -> None:
        """Writes the closing line (for a kept bar) once."""
        if self._closed:
            return
        self._closed = True
        if self.leave:
            done = f"{self.n:g}/{self.total:g}" if self.total else f"{self.n:g}"
            self._write("done" if self.total and self.n >= self.total else "stopped", done)

    def _write(self, state: str, count: str | None = None) -> None:
        count = count or (f"{self.n:g}/{self.total:g}" if self.total else f"{self.n:g}")
        text = f"{self.desc + ': ' if self.desc else ''}{state} ({count} {self.unit}, " \
               f"{time.perf_counter() - self._started:.0f} s{', ' + self.postfix if self.postfix else ''})"
        try:
            print(text, file=self.file, flush=True)
        except (OSError, ValueError):
            pass  # a closed or broken log must not stop the work
