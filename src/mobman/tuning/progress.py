"""The progress of a tuning study on stderr: one updating line on a terminal, a few plain
lines otherwise.

stdout keeps the command's one summary line (a script reads it); Optuna's own progress
bar is not used (it writes ``\\r`` frames, and routes Optuna's log lines to stdout).
On a terminal the line is redrawn in place (``\\r``); on a pipe or a file a plain line is
written at about every tenth of the trials and at the last one, so a log holds no
control characters and stays short.
"""

from __future__ import annotations

import sys
import threading
import time
from typing import TextIO


class LineProgress:
    """Counts done out of a total and writes the line (see the module docstring).

    Parameters
    ----------
    label : str
        Start of the line (``"tune"``).
    total : int
        What is counted to (>= 1).
    stream : file object, optional
        Where the line goes (default ``sys.stderr``, looked up when created).
    lines : int
        Plain lines (not a terminal) written over the whole run, at most about this many.
    """

    def __init__(
        self, label: str, total: int, stream: TextIO | None = None, lines: int = 10
    ) -> None:
        self.label = label
        self.total = max(int(total), 1)
        self.stream = stream if stream is not None else sys.stderr
        isatty = getattr(self.stream, "isatty", None)
        self.tty = bool(isatty and isatty())
        self._every = max(1, -(-self.total // max(lines, 1)))  # ceil(total / lines)
        self._last = -1
        self._width = 0
        self._t0 = time.perf_counter()
        self._lock = threading.Lock()  # trials of parallel jobs report from threads

    def update(self, done: int, detail: str = "") -> None:
        """Report ``done`` of the total.

        Parameters
        ----------
        done : int
            Count so far.
        detail : str
            Appended to the line (``"best objective 0.12"``).
        """
        with self._lock:
            el = time.perf_counter() - self._t0
            text = f"{self.label}: {done}/{self.total}" + (f", {detail}" if detail else "")
            text += f" ({el:.0f} s)"
            if self.tty:
                pad = " " * max(self._width - len(text), 0)
                self._width = len(text)
                self.stream.write("\r" + text + pad)
            elif done >= self.total or done // self._every > self._last // self._every:
                self.stream.write(text + "\n")
            else:
                return
            self._last = done
            self.stream.flush()

    def close(self) -> None:
        """End the terminal line (a newline after the last redraw)."""
        with self._lock:
            if self.tty and self._width:
                self.stream.write("\n")
                self.stream.flush()
                self._width = 0
