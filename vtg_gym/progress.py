"""Progress bars that suit both a terminal and a log file.

On a terminal it is tqdm's bar, redrawn in place. When the stream is not a terminal (``nohup``, a
redirected log, CI) the bar would write one ``\\r``-separated update per tenth of a second into the
log; there it writes one plain line every ``LOG_INTERVAL_S`` instead.
"""

from __future__ import annotations

import sys
from typing import IO, Any

LOG_INTERVAL_S = 60.0  #: time between two progress lines in a log [s]


class _Lines:
    """A text stream that turns tqdm's carriage returns into line breaks (one update, one line)."""

    def __init__(self, stream: IO[str]):
        self._stream = stream

    def write(self, text: str) -> int:
        lines = [part for part in text.replace("\r", "\n").split("\n") if part.strip()]
        if lines:
            self._stream.write("\n".join(lines) + "\n")
        return len(text)

    def flush(self) -> None:
        self._stream.flush()


def _log_bar_class():
    from tqdm import tqdm

    class LogBar(tqdm):
        """A bar for logs: a new postfix waits for the next line instead of forcing one; every update
        checks the clock (``miniters=1``, so tqdm's monitor thread, which refreshes only bars that
        skip updates, leaves it alone: its refresh came right before the next update's line, two lines
        a minute); a line written by ``refresh()`` restarts the interval all the same; and the last
        update leaves its line to ``close()`` (which always writes it), so a finished run ends on one
        100% line rather than two."""

        def set_postfix(self, ordered_dict=None, refresh=False, **kwargs):  # noqa: D102
            super().set_postfix(ordered_dict, refresh=False, **kwargs)

        def refresh(self, *args, **kwargs):  # noqa: D102
            written = super().refresh(*args, **kwargs)
            self.last_print_n, self.last_print_t = self.n, self._time()
            return written

        def update(self, n=1):  # noqa: D102
            if self.total is not None and self.n + n >= self.total:
                self.n += n
                return None
            return super().update(n)

    return LogBar


def progress_bar(total: int, *, initial: int = 0, desc: str = "", unit: str = "it", disable: bool = False,
                 stream: IO[str] | None = None, **options: Any):
    """A ``tqdm`` bar on ``stream`` (stderr by default) that does not flood a log (module docstring)."""
    from tqdm import tqdm

    stream = sys.stderr if stream is None else stream
    is_tty = bool(getattr(stream, "isatty", lambda: False)())
    if is_tty:
        return tqdm(total=total, initial=initial, desc=desc, unit=unit, disable=disable, file=stream,
                    dynamic_ncols=True, **options)
    return _log_bar_class()(total=total, initial=initial, desc=desc, unit=unit, disable=disable, file=_Lines(stream),
                            mininterval=LOG_INTERVAL_S, miniters=1, ncols=110, ascii=True, **options)
