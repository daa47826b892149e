"""A progress line on a terminal: which step runs, how far it is, how long it took so far and an
estimate of what is left. The library takes any ``progress(done, total, what=None)`` callable;
only the command line makes one of these (``line``), and only for a terminal.
"""
from __future__ import annotations

import sys
import threading
import time

SHOW_AFTER = 1.0  #: seconds a step runs before its line appears: quick steps stay silent
REDRAW = 0.5  #: seconds between redraws of a step that reports nothing new (a blocking call)
SPACING = 0.1  #: fewest seconds between two draws of a step that reports often
WIDTH = 20  #: characters of the bar


def seconds_left(elapsed: float, done: float, total: float) -> float | None:
    """Seconds still to go at the pace so far (None before anything is done, or without a total)."""
    if done <= 0 or total <= 0 or done > total:
        return None
    return elapsed * (total - done) / done


def format_seconds(s: float) -> str:
    """``"42 s"`` under two minutes, else ``"3 min 05 s"``."""
    s = max(0.0, s)
    if s < 120:
        return f"{s:.0f} s"
    return f"{int(s // 60)} min {int(s % 60):02d} s"


def render(label: str, what: str, done: float, total: float, elapsed: float) -> str:
    """One progress line (no line end): label, step, bar, share done, time so far, time left."""
    head = f"{label}: {what}" if what and what != label else label
    if total > 0 and done > 0:
        share = min(1.0, done / total)
        bar = "#" * int(round(WIDTH * share))
        left = seconds_left(elapsed, done, total)
        tail = f", ~{format_seconds(left)} left" if left is not None and done < total else ""
        return f"{head} [{bar:<{WIDTH}}] {100 * share:3.0f}% ({done:g}/{total:g}) {format_seconds(elapsed)}{tail}"
    return f"{head} ... {format_seconds(elapsed)}"


class Line:
    """``progress(done, total, what=None)`` drawn on one line of ``stream``: a step (``what``, else
    the label) appears once it has run ``SHOW_AFTER`` s, is redrawn as it goes (also while a call
    blocks, from a timer thread) and ends with a newline when it finishes or the next one starts.
    A context manager; ``close`` ends the last line."""

    def __init__(self, label: str, stream=None, clock=time.monotonic):
        self.label, self.stream, self.clock = label, stream or sys.stderr, clock
        self.lock = threading.Lock()
        self.what, self.done, self.total, self.start, self.shown = None, 0.0, 0.0, 0.0, False
        self.width, self.drawn = 0, -float("inf")
        self.stop = threading.Event()
        self.timer = threading.Thread(target=self._tick, daemon=True)
        self.timer.start()

    def __enter__(self) -> "Line":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __call__(self, done, total, what=None) -> None:
        with self.lock:
            what = what or self.label
            if what != self.what:
                self._end()
                self.what, self.start = what, self.clock()
            self.done, self.total = float(done), float(total)
            self._draw(final=total > 0 and done >= total)

    def _tick(self) -> None:
        while not self.stop.wait(REDRAW):
            with self.lock:
                if self.what is not None:
                    self._draw()

    def _draw(self, final: bool = False) -> None:
        now = self.clock()
        elapsed = now - self.start
        if (not self.shown and elapsed < SHOW_AFTER) or (not final and now - self.drawn < SPACING):
            return
        self.drawn = now
        text = render(self.label, self.what, self.done, self.total, elapsed)
        pad = " " * max(0, self.width - len(text))
        self.stream.write(f"\r{text}{pad}")
        self.width = len(text)
        self.shown = True
        if final:
            self._end()
            self.what = None
        self.stream.flush()

    def _end(self) -> None:
        if self.shown:
            self.stream.write("\n")
            self.stream.flush()
        self.shown, self.width = False, 0

    def close(self) -> None:
        self.stop.set()
        with self.lock:
            self._end()
            self.what = None


def line(enabled: bool, label: str, stream=None) -> Line | None:
    """A ``Line`` on ``stream`` (default stderr) when ``enabled`` and it is a terminal, else None."""
    stream = stream or sys.stderr
    if not enabled or not stream.isatty():
        return None
    return Line(label, stream)
