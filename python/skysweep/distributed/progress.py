"""Console progress bar with rate and ETA (stderr; redraws in place on a terminal, one line
per tenth of the work otherwise)."""

import sys
import time


def format_duration(seconds):
    seconds = int(round(max(0.0, seconds)))
    if seconds < 60:
        return f"{seconds}s"
    if seconds < 3600:
        return f"{seconds // 60}m{seconds % 60:02d}s"
    return f"{seconds // 3600}h{(seconds % 3600) // 60:02d}m"


class ProgressBar:
    def __init__(self, what, total, enabled=True, stream=None, width=30):
        self.what = what
        self.total = total
        self.enabled = enabled
        self.stream = stream or sys.stderr
        self.width = width
        self.start = time.perf_counter()
        self.first = None  # units already done at the start (resumed work)
        self.done = 0
        self.tty = hasattr(self.stream, "isatty") and self.stream.isatty()
        self._last_decile = -1

    def line(self, status=""):
        frac = self.done / self.total if self.total else 1.0
        filled = int(round(frac * self.width))
        bar = "#" * filled + "." * (self.width - filled)
        elapsed = time.perf_counter() - self.start
        fresh = self.done - (self.first or 0)
        rate = fresh / elapsed if elapsed > 0 else 0.0
        eta = (self.total - self.done) / rate if rate > 0 else None
        text = f"[{bar}] {self.done}/{self.total} {self.what}  {rate:.2f}/s"
        text += f"  ETA {format_duration(eta)}" if eta is not None else "  ETA --"
        return text + (f"  {status}" if status else "")

    def update(self, done, status=""):
        if self.first is None:
            self.first = done
        self.done = done
        if not self.enabled:
            return
        if self.tty:
            self.stream.write("\r" + self.line(status) + "\x1b[K")
            self.stream.flush()
            return
        decile = int(10 * done / self.total) if self.total else 10
        if decile != self._last_decile:
            self._last_decile = decile
            self.stream.write(self.line(status) + "\n")
            self.stream.flush()

    def finish(self):
        if not self.enabled:
            return
        elapsed = time.perf_counter() - self.start
        end = "\n" if self.tty else ""
        self.stream.write(end + f"{self.what}: {self.done}/{self.total} in {format_duration(elapsed)}\n")
        self.stream.flush()
