"""Progress on stderr: :class:`Progress` for a phase with a row count (a tqdm bar on a terminal, one line at the
start and one at the end in a log) and :class:`Phases` for phases of unknown length (one line only past ~2 s).

stdout carries results only; everything here goes to stderr."""

from __future__ import annotations

import sys
import time

__all__ = ["Phases", "Progress"]


class Progress:
    """Progress of one phase on stderr: a tqdm bar on a terminal; in a log (not a TTY) one line when the phase
    starts and one when it ends, never carriage-return bars. ``enabled=False`` silences it."""

    def __init__(self, total: int, desc: str, initial: int = 0, enabled: bool | None = None, unit: str = "comb"):
        from tqdm.auto import tqdm

        self.desc, self.total, self.t0 = desc, total, time.perf_counter()
        self.enabled = enabled is not False
        self.tty = self.enabled and sys.stderr.isatty()
        self.bar = None
        if self.tty:
            self.bar = tqdm(
                total=total,
                initial=initial,
                desc=desc,
                unit=unit,
                unit_scale=total >= 10_000,
                file=sys.stderr,
                dynamic_ncols=True,
                smoothing=0.1,
            )
        elif self.enabled:
            print(f"{desc}: {total:,d} {unit} ...", file=sys.stderr, flush=True)

    def update(self, k: int):
        if self.bar is not None:
            self.bar.update(k)

    def close(self):
        if self.bar is not None:
            self.bar.close()
        elif self.enabled:
            print(f"{self.desc}: done in {time.perf_counter() - self.t0:.1f} s", file=sys.stderr, flush=True)


class Phases:
    """Phases of unknown length on stderr, for the commands without a row count to show (run, fit, design,
    compare, a sweep's first chunk while it compiles): ``phases("compiling the rolling model for 1 row")`` starts
    one (ending the previous one). A phase that ends within ``after`` seconds prints nothing; a longer one prints
    ``pdm-sim: <desc> ...`` when it passes that mark and ``pdm-sim: <desc>: done in 5.2 s`` when it ends -- so a
    user knows it is not hung, and a fast answer stays quiet. ``enabled=False`` silences it. Use as a context
    manager (the last phase ends on exit)."""

    def __init__(self, enabled: bool | None = None, after: float = 2.0):
        import threading

        self.enabled, self.after = enabled is not False, after
        self._lock = threading.Lock()
        self._timer = None
        self._desc, self._t0, self._shown = None, 0.0, False

    def _say(self, text: str):
        from tqdm.auto import tqdm

        tqdm.write(f"pdm-sim: {text}", file=sys.stderr)  # above a running bar, if there is one
        sys.stderr.flush()

    def _announce(self, desc: str):
        with self._lock:
            if self._desc == desc and not self._shown:
                self._shown = True
                self._say(f"{desc} ...")

    def end(self):
        with self._lock:
            if self._timer is not None:
                self._timer.cancel()
            if self._shown:
                self._say(f"{self._desc}: done in {time.perf_counter() - self._t0:.1f} s")
            self._desc, self._timer, self._shown = None, None, False

    def __call__(self, desc: str):
        import threading

        self.end()
        if not self.enabled:
            return
        with self._lock:
            self._desc, self._t0 = desc, time.perf_counter()
            self._timer = threading.Timer(self.after, self._announce, args=(desc,))
            self._timer.daemon = True
            self._timer.start()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.end()
