"""One progress bar for every long loop (Monte Carlo chunks, optimiser iterations).

Writes ``\\r[#####.....] text  12.3 s  eta 4.5 s`` to a stream (standard error by default) when
enabled, nothing otherwise; a finished bar ends its line.
"""

from __future__ import annotations

import math
import sys
import time
from typing import TextIO


class Progress:
    """A one-line progress bar.

    Args:
        enabled: draw it (callers pass ``sys.stderr.isatty()`` unless told otherwise).
        width: characters of the bar.
        stream: where to draw (``sys.stderr``).
    """

    def __init__(self, enabled: bool, width: int = 30, stream: TextIO | None = None):
        self.enabled, self.width = bool(enabled), int(width)
        self.stream = stream or sys.stderr
        self.t0 = time.perf_counter()
        self._open = False

    def update(self, fraction: float, text: str = "", eta: bool = True) -> None:
        """Redraw the bar at ``fraction`` (0..1) done, followed by ``text``."""
        if not self.enabled:
            return
        frac = min(max(float(fraction), 0.0), 1.0) if math.isfinite(fraction) else 0.0
        el = time.perf_counter() - self.t0
        fill = int(self.width * frac)
        line = f"\r[{'#' * fill}{'.' * (self.width - fill)}] {text}  {el:6.1f} s"
        if eta:
            line += f"  eta {el / frac - el:6.1f} s" if frac > 0 else "  eta    ? s"
        self.stream.write(line + " ")
        self.stream.flush()
        self._open = True
        if frac >= 1.0:
            self.done()

    def done(self) -> None:
        """End the bar's line (once)."""
        if self.enabled and self._open:
            self.stream.write("\n")
            self.stream.flush()
        self._open = False
