"""Wall time without the pauses of a stopped process: a study paused with SIGSTOP so that a
benchmark can run on a quiet machine, then continued with SIGCONT, should not read as slow.

A stopped process cannot see itself being stopped, but it is told when it continues (SIGCONT).
A daemon thread notes the time every `tick` seconds and keeps the gaps between its notes; all
threads stop together, so the stop shows as one long gap. The Python handler of SIGCONT runs
when the main thread next executes Python (after the torch call it is in), by which time the
note-taking thread may already have closed the gap: the pause is the longest gap that ended in
the last `window` seconds (or the open gap, if none has closed yet). CPU time
(time.process_time) needs no correction: a stopped process uses none.
"""
from __future__ import annotations

import signal
import threading
import time


class PauseClock:
    """`paused_s`: the seconds this process spent stopped since `start()` (to within `tick` per
    pause); `None` where no SIGCONT handler could be installed (not the main thread, or no
    SIGCONT on this platform)."""

    def __init__(self, tick: float = 0.2, window: float = 5.0):
        self.tick, self.window = float(tick), float(window)
        self.paused_s = None
        self._last = time.perf_counter()
        self._gaps = []               # (end, seconds) of the notes' gaps beyond one tick
        self._stop = threading.Event()
        self._previous = None

    def start(self) -> "PauseClock":
        if not hasattr(signal, "SIGCONT") or threading.current_thread() is not threading.main_thread():
            return self
        try:
            self._previous = signal.signal(signal.SIGCONT, self._continued)
        except (ValueError, OSError):
            return self
        self.paused_s = 0.0
        self._last = time.perf_counter()
        threading.Thread(target=self._beat, name="pause-clock", daemon=True).start()
        return self

    def _beat(self):
        while not self._stop.wait(self.tick):
            now = time.perf_counter()
            gap = now - self._last - self.tick
            if gap > self.tick:
                self._gaps = [g for g in self._gaps if now - g[0] < self.window] + [(now, gap)]
            self._last = now

    def _continued(self, signum, frame):
        now = time.perf_counter()
        recent = [g for end, g in list(self._gaps) if now - end < self.window]
        gap = max(recent + [now - self._last - self.tick])
        self._gaps = []
        if gap > 0 and self.paused_s is not None:
            self.paused_s += gap
        self._last = now
        if callable(self._previous):
            self._previous(signum, frame)

    def stop(self):
        """Stop the thread and give SIGCONT its previous handler."""
        self._stop.set()
        if self.paused_s is not None and hasattr(signal, "SIGCONT"):
            try:
                signal.signal(signal.SIGCONT, self._previous if self._previous is not None else signal.SIG_DFL)
            except (ValueError, OSError, TypeError):
                pass
