"""Progress reporting without printing: the library calls a :class:`Progress`; the command line
passes one that draws a bar on stderr (tqdm), tests and library users get the silent default.

A task with a ``total`` is a bar with rate and ETA; its rate clock starts at the first
:meth:`ProgressTask.advance`, so set-up before the first step (a numba compile, opening a file)
never turns into an absurd ETA. A task without a total (one long call that cannot report
steps) is a spinner with the elapsed time, refreshed by a background thread. A task may learn
its total late (:meth:`ProgressTask.set_total`).
"""

from __future__ import annotations

import threading
from contextlib import contextmanager
from typing import Iterator

#: seconds between two redraws of a bar, and between two frames of a spinner
REFRESH_S = 0.5
SPINNER_FRAMES = "|/-\\"


class ProgressTask:
    def advance(self, n: float = 1) -> None:  # noqa: D401 - null object
        """Report ``n`` more units done."""

    def set_postfix(self, text: str) -> None:
        """Show a short status next to the bar."""

    def set_total(self, total: float) -> None:
        """The total became known (or grew): the spinner becomes a bar."""


class Progress:
    """Null progress (the default): every call does nothing."""

    @contextmanager
    def task(self, description: str, total: float | None = None, unit: str = "it") -> Iterator[ProgressTask]:
        yield ProgressTask()


class _TqdmTask(ProgressTask):
    def __init__(self, bar):
        self._bar = bar
        self._started = False
        self._lock = threading.Lock()
        self.frame = 0

    def advance(self, n: float = 1) -> None:
        with self._lock:
            if not self._started:
                # the rate clock starts now: the wait before the first step is not work
                self._bar.unpause()
                self._started = True
            self._bar.update(n)

    def set_postfix(self, text: str) -> None:
        self._bar.set_postfix_str(text, refresh=False)

    def set_total(self, total: float) -> None:
        with self._lock:
            self._bar.total = total
            self._bar.bar_format = None
            self._bar.refresh()

    def spin(self) -> None:
        """One frame of the spinner (while there is no total)."""
        with self._lock:
            if self._bar.total is None:
                self.frame += 1
                self._bar.bar_format = _spinner_format(self.frame)
                self._bar.refresh()


def _spinner_format(frame: int) -> str:
    return "{desc}: " + SPINNER_FRAMES[frame % len(SPINNER_FRAMES)] + " [{elapsed}]"


def _spin_until(task: _TqdmTask, stop: threading.Event) -> None:
    while not stop.wait(REFRESH_S):
        task.spin()


class TqdmProgress(Progress):
    """A bar with rate and ETA on stderr per task (a spinner where there is no total)."""

    def __init__(self, *, disable: bool = False, file=None):
        self.disable = disable
        self.file = file

    @contextmanager
    def task(self, description: str, total: float | None = None, unit: str = "it"):
        if self.disable:  # nothing to draw: no tqdm import (~0.05 s of a run's start-up)
            yield ProgressTask()
            return
        from tqdm import tqdm
        bar = tqdm(total=total, desc=description, unit=unit, disable=self.disable, file=self.file,
                   dynamic_ncols=True, leave=False, mininterval=REFRESH_S, unit_scale=True,
                   bar_format=None if total is not None else _spinner_format(0))
        task = _TqdmTask(bar)
        stop = threading.Event()
        spinner = None
        if total is None and not self.disable:
            spinner = threading.Thread(target=_spin_until, args=(task, stop), daemon=True)
            spinner.start()
        try:
            yield task
        finally:
            stop.set()
            if spinner is not None:
                spinner.join()
            bar.close()


NULL_PROGRESS = Progress()
