"""Progress of a sweep on stderr: a bar with rate and ETA on a terminal, plain periodic
lines otherwise (logs, CI), nothing when quiet.

    [##########--------------]  84/200 samples  12.3/s  ETA 0:00:09
"""

from __future__ import annotations

import sys
import time
from typing import TextIO

BAR_WIDTH = 24
#: Without a terminal, one line at most this often (s), plus one at the end.
LINE_INTERVAL = 10.0


def _clock(seconds: float) -> str:
    seconds = max(0, int(round(seconds)))
    return f"{seconds // 3600}:{seconds // 60 % 60:02d}:{seconds % 60:02d}"


class Progress:
    """Counts finished samples out of `total`; `already` were done before this run."""

    def __init__(
        self,
        total: int,
        already: int = 0,
        quiet: bool = False,
        stream: TextIO | None = None,
        label: str = "samples",
    ) -> None:
        self.total, self.done, self.already = total, already, already
        self.quiet, self.label = quiet, label
        self.stream = stream if stream is not None else sys.stderr
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.start = time.monotonic()
        self.last_line = self.start
        if already and not quiet:
            self._write(f"resuming: {already} of {total} {label} already in the table\n")

    def rate(self) -> float:
        """Samples per second computed by this run."""
        elapsed = time.monotonic() - self.start
        return (self.done - self.already) / elapsed if elapsed > 0 else 0.0

    def text(self) -> str:
        """The status line (without a bar)."""
        rate = self.rate()
        left = self.total - self.done
        eta = _clock(left / rate) if rate > 0 else "?"
        return f"{self.done}/{self.total} {self.label}  {rate:.3g}/s  ETA {eta}"

    def update(self, count: int) -> None:
        """`count` more samples finished."""
        self.done += count
        if self.quiet:
            return
        now = time.monotonic()
        if self.tty:
            filled = BAR_WIDTH * self.done // max(1, self.total)
            bar = "#" * filled + "-" * (BAR_WIDTH - filled)
            self._write(f"\r[{bar}]  {self.text()}\x1b[K")
        elif now - self.last_line >= LINE_INTERVAL or self.done >= self.total:
            self.last_line = now
            self._write(f"sweep: {self.text()}\n")

    def close(self) -> None:
        """End the bar's line and print the elapsed time."""
        if self.quiet:
            return
        elapsed = time.monotonic() - self.start
        prefix = "\n" if self.tty else ""
        self._write(
            f"{prefix}sweep: {self.done - self.already} {self.label} in {_clock(elapsed)}\n"
        )

    def _write(self, text: str) -> None:
        self.stream.write(text)
        self.stream.flush()
