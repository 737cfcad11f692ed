"""A dependency-free progress display on stderr for long runs.

``Progress`` is a ``progress(stage, done)`` callback (the signature
:func:`afford.geometry.decompose.extract_primitives` and :func:`afford.extract.run_extract` take)
that shows the current stage, its percentage and the elapsed time:

- nothing at all for runs that finish within ``delay_s`` (1 s), so quick runs stay quiet;
- on a terminal, one status line redrawn in place (``\\r``) about ten times a second;
- otherwise (a log file, a pipe, CI), one line per stage, so logs stay readable.

A background thread keeps the elapsed time moving while a stage computes without reporting.
stdout is never touched: ``afford extract --json -`` stays pure JSON.

Examples
--------
>>> import io
>>> with Progress(io.StringIO(), delay_s=0.0, tty=False) as progress:
...     progress("load", 0.0)
...     progress("load", 1.0)
"""

from __future__ import annotations

import sys
import threading
import time
from collections.abc import Callable
from typing import TextIO

ProgressCallback = Callable[[str, float], None]

__all__ = ["Progress", "ProgressCallback", "null_progress"]


def null_progress(stage: str, done: float) -> None:
    """A progress callback that shows nothing."""


def _format_elapsed(seconds: float) -> str:
    if seconds < 60.0:
        return f"{seconds:5.1f} s"
    minutes, secs = divmod(int(seconds), 60)
    return f"{minutes:d}:{secs:02d} min"


class Progress:
    """Show stage, percentage and elapsed time of a run on a stream (stderr by default).

    Parameters
    ----------
    stream : text stream, optional
        Where to draw; ``sys.stderr`` when omitted.
    enabled : bool
        False shows nothing (``--quiet``); the object still works as a callback.
    delay_s : float, >= 0
        Nothing is shown before the run has lasted this long (seconds).
    tty : bool, optional
        Redraw in place (True) or print a line per stage (False); by default
        ``stream.isatty()``.
    label : str
        Prefix of every line, ``"afford"``.
    interval_s : float, > 0
        Redraw period of the terminal line and tick of the background thread (seconds).
    """

    def __init__(
        self,
        stream: TextIO | None = None,
        *,
        enabled: bool = True,
        delay_s: float = 1.0,
        tty: bool | None = None,
        label: str = "afford",
        interval_s: float = 0.1,
    ) -> None:
        self._stream = stream if stream is not None else sys.stderr
        self._enabled = enabled
        self._delay_s = float(delay_s)
        if tty is None:
            isatty = getattr(self._stream, "isatty", None)
            tty = bool(isatty()) if callable(isatty) else False
        self._tty = tty
        self._label = label
        self._interval_s = float(interval_s)
        self._lock = threading.Lock()
        self._start = time.monotonic()
        self._stage: str | None = None
        self._done = 0.0
        self._printed_stages: set[str] = set()
        self._line_width = 0  # characters of the status line currently on screen (tty)
        self._shown = False  # anything drawn yet
        self._closed = False
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        if self._enabled:
            self._thread = threading.Thread(target=self._tick, name="afford-progress", daemon=True)
            self._thread.start()

    # -- callback ---------------------------------------------------------------------------
    def __call__(self, stage: str, done: float) -> None:
        """Record that ``stage`` is ``done`` (0..1) complete and redraw if due."""
        if not self._enabled or self._closed or stage == "done":
            return  # "done" is shown by close()
        try:
            done = min(max(float(done), 0.0), 1.0)
        except (TypeError, ValueError):
            done = 0.0
        with self._lock:
            new_stage = stage != self._stage
            self._stage, self._done = str(stage), done
            if new_stage or not self._tty:
                self._draw_locked()

    # -- lifetime ---------------------------------------------------------------------------
    def close(self, *, final: str | None = None) -> None:
        """Stop the display, leaving the terminal on a fresh line.

        ``final`` (for example ``"done"``) is printed as a last line when something was shown.
        """
        if self._closed:
            return
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=1.0)
        with self._lock:
            self._closed = True
            if not self._enabled or not self._shown:
                return
            elapsed = time.monotonic() - self._start
            if self._tty:
                self._stream.write("\r" + " " * self._line_width + "\r")
            if final is not None:
                self._stream.write(
                    f"{self._label}: {final} in {_format_elapsed(elapsed).strip()}\n"
                )
            self._stream.flush()

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, exc_type: object, exc: object, tb: object) -> None:
        self.close(final="done" if exc_type is None else None)

    @property
    def elapsed_s(self) -> float:
        """Seconds since the display was created."""
        return time.monotonic() - self._start

    # -- drawing ----------------------------------------------------------------------------
    def _tick(self) -> None:
        while not self._stop.wait(self._interval_s):
            with self._lock:
                if self._closed:
                    return
                self._draw_locked()

    def _draw_locked(self) -> None:
        if self._stage is None:
            return
        elapsed = time.monotonic() - self._start
        if elapsed < self._delay_s:
            return
        try:
            if self._tty:
                text = (
                    f"{self._label}: {self._stage:<14s} {100.0 * self._done:5.1f} %  "
                    f"{_format_elapsed(elapsed)}"
                )
                pad = max(self._line_width - len(text), 0)
                self._stream.write("\r" + text + " " * pad)
                self._line_width = len(text)
                self._stream.flush()
                self._shown = True
            elif self._stage not in self._printed_stages:
                self._printed_stages.add(self._stage)
                self._stream.write(
                    f"{self._label}: {self._stage} ({100.0 * self._done:.0f} %, "
                    f"{_format_elapsed(elapsed).strip()} elapsed)\n"
                )
                self._stream.flush()
                self._shown = True
        except (OSError, ValueError):  # closed or broken stream: never fail the run for it
            self._enabled = False
