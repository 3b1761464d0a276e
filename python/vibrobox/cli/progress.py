"""Progress displays: one run's simulated time and event rate, a sweep's points.

A run's progress goes to stderr. On a terminal it is a live rich bar; without one (a batch
job's log, a pipe) it is a plain line every few seconds, because a bar redrawn in place would
show up in a log only once, at the end. The time left is estimated from the simulated time per
wall second measured over the last minute, and shown only once at least
:data:`ESTIMATE_AFTER_SECONDS` of progress have been measured: before that (the first chunks,
the bed still settling) an extrapolation says nothing.
"""

from __future__ import annotations

import contextlib
import math
import time
from collections import deque
from collections.abc import Callable
from typing import Any

from rich.console import Console
from rich.progress import (
    BarColumn,
    Progress,
    ProgressColumn,
    Task,
    TextColumn,
    TimeRemainingColumn,
)
from rich.text import Text

from vibrobox.cli.common import ERR, hms

__all__ = ["ESTIMATE_AFTER_SECONDS", "CountProgress", "RateColumn", "RunProgress",
           "SimTimeColumn", "TimeLeft", "duration", "sweep_progress"]

#: Wall seconds of measured progress before a time-left estimate is shown.
ESTIMATE_AFTER_SECONDS = 5.0
#: The estimate uses the simulated time per wall second over this many recent wall seconds.
ESTIMATE_WINDOW_SECONDS = 60.0


def duration(seconds: float) -> str:
    """A wall-clock duration: ``H:MM:SS``, or ``D d HH:MM:SS`` from one day on."""
    seconds = max(0, round(seconds))
    days, rest = divmod(seconds, 86_400)
    clock = f"{rest // 3600}:{rest % 3600 // 60:02d}:{rest % 60:02d}"
    if days == 0:
        return clock
    return f"{days} d {rest // 3600:02d}:{rest % 3600 // 60:02d}:{rest % 60:02d}"


class TimeLeft:
    """The wall time left of a run, from its recent progress, or None while unknown.

    ``update(wall, t)`` records that simulated time ``t`` was reached at wall time ``wall``.
    The estimate is (end - t) divided by the simulated seconds per wall second over the last
    :data:`ESTIMATE_WINDOW_SECONDS`; it is None until :data:`ESTIMATE_AFTER_SECONDS` of wall
    time have passed since the first record and the simulated time has moved.
    """

    def __init__(self, end: float, *, after: float = ESTIMATE_AFTER_SECONDS,
                 window: float = ESTIMATE_WINDOW_SECONDS) -> None:
        self.end, self.after, self.window = end, after, window
        self._points: deque[tuple[float, float]] = deque()
        self._first: float | None = None

    def update(self, wall: float, t: float) -> None:
        if self._first is None:
            self._first = wall
        self._points.append((wall, t))
        while len(self._points) > 2 and wall - self._points[1][0] >= self.window:
            self._points.popleft()

    def seconds(self) -> float | None:
        if self._first is None or len(self._points) < 2:
            return None
        (w0, t0), (w1, t1) = self._points[0], self._points[-1]
        if w1 - self._first < self.after or not t1 > t0 or not w1 > w0:
            return None
        if t1 >= self.end:
            return 0.0
        left = (self.end - t1) * (w1 - w0) / (t1 - t0)
        return left if math.isfinite(left) else None


class _TimeLeftColumn(ProgressColumn):
    """The estimated wall time left (from :class:`TimeLeft`, not rich's early guess)."""

    def render(self, task: Task) -> Text:
        left = task.fields.get("left")
        return Text(f"{duration(left)} left" if left is not None else "-:--:-- left",
                    style="yellow")


class RateColumn(ProgressColumn):
    """Engine events per wall-clock second."""

    def render(self, task: Task) -> Text:
        rate = task.fields.get("events_per_second", 0.0)
        return Text(f"{rate / 1e6:6.2f} M events/s", style="cyan")


class SimTimeColumn(ProgressColumn):
    """Simulated time, done and total."""

    def render(self, task: Task) -> Text:
        total = task.total or 0.0
        return Text(f"t = {task.completed:.4g} / {total:.4g} s", style="green")


class RunProgress:
    """The progress of one run, as the ``progress`` callback of :meth:`Simulation.run`.

    ``live=None`` chooses by the console: a rich bar on a terminal, otherwise a plain line
    every ``every`` seconds of wall time (and one at the end), such as (on one line)::

        progress: measuring t = 12.5 / 5002 s (0.2 %), 1.35 M events/s, 0:00:10 elapsed,
        0:06:10 left

    Use it as a context manager around the run.
    """

    def __init__(self, start: float, end: float, warmup_end: float, *,
                 console: Console = ERR, live: bool | None = None, every: float = 10.0,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.end, self.warmup_end = end, warmup_end
        self.console = console
        self.live = console.is_terminal if live is None else live
        self.every = every
        self.clock = clock
        self.left = TimeLeft(end)
        self._started = clock()
        self._last_line = self._started
        self._last: tuple[float, float] | None = None
        self._pending = False
        self.left.update(self._started, start)
        self._bar: Progress | None = None
        self._task: Any = None

    def __enter__(self) -> RunProgress:
        if self.live:
            columns = (TextColumn("{task.description:<10}"), BarColumn(), SimTimeColumn(),
                       RateColumn(), _TimeLeftColumn())
            self._bar = Progress(*columns, console=self.console, transient=False)
            self._bar.__enter__()
            self._task = self._bar.add_task(self._phase(0.0), total=self.end,
                                            events_per_second=0.0, left=None)
        return self

    def __exit__(self, *exc: object) -> None:
        if self._bar is not None:
            self._bar.__exit__(None, None, None)
        elif self._pending and self._last is not None:
            self._line(*self._last)

    def _phase(self, t: float) -> str:
        return "warm-up" if t < self.warmup_end else "measuring"

    def __call__(self, t: float, end: float, rate: float) -> None:
        now = self.clock()
        self.left.update(now, t)
        self._last = (t, rate)
        self._pending = True
        if self._bar is not None:
            self._bar.update(self._task, completed=t, events_per_second=rate,
                             description=self._phase(t), left=self.left.seconds())
            return
        if now - self._last_line >= self.every:
            self._line(t, rate)

    def _line(self, t: float, rate: float) -> None:
        now = self.clock()
        left = self.left.seconds()
        fraction = t / self.end if self.end > 0 else 1.0
        text = (f"progress: {self._phase(t)} t = {t:.4g} / {self.end:.4g} s "
                f"({100 * fraction:.1f} %), {rate / 1e6:.2f} M events/s, "
                f"{duration(now - self._started)} elapsed, "
                + (f"{duration(left)} left" if left is not None else "time left: estimating"))
        self.console.print(text, markup=False, highlight=False, soft_wrap=True)
        self._last_line = now
        self._pending = False


class CountProgress:
    """Progress through a known number of items (a movie's frames), as a ``progress(done,
    total)`` callback: a rich bar on a terminal, otherwise a plain line every ``every`` seconds
    (and one at the end), such as ``movie: 120 / 400 frames (30.0 %), 0:00:10 elapsed``.

    Use it as a context manager around the work.
    """

    def __init__(self, label: str, unit: str, total: int, *, console: Console = ERR,
                 live: bool | None = None, every: float = 10.0,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.label, self.unit, self.total = label, unit, total
        self.console = console
        self.live = console.is_terminal if live is None else live
        self.every, self.clock = every, clock
        self._started = self._last_line = clock()
        self._done = 0
        self._pending = False
        self._bar: Progress | None = None
        self._task: Any = None

    def __enter__(self) -> CountProgress:
        if self.live:
            columns = (TextColumn("{task.description:<10}"), BarColumn(),
                       TextColumn("{task.completed:.0f}/{task.total:.0f} " + self.unit),
                       TimeRemainingColumn())
            self._bar = Progress(*columns, console=self.console, transient=False)
            self._bar.__enter__()
            self._task = self._bar.add_task(self.label, total=self.total)
        return self

    def __exit__(self, *exc: object) -> None:
        if self._bar is not None:
            self._bar.__exit__(None, None, None)
        elif self._pending:
            self._line()

    def __call__(self, done: int, total: int) -> None:
        self._done, self.total = done, total
        self._pending = True
        if self._bar is not None:
            self._bar.update(self._task, completed=done, total=total)
        elif self.clock() - self._last_line >= self.every or done >= total:
            self._line()

    def _line(self) -> None:
        now = self.clock()
        fraction = self._done / self.total if self.total else 1.0
        self.console.print(f"{self.label}: {self._done} / {self.total} {self.unit} "
                           f"({100 * fraction:.1f} %), {duration(now - self._started)} elapsed",
                           markup=False, highlight=False, soft_wrap=True)
        self._last_line = now
        self._pending = False


class _PointsColumn(ProgressColumn):
    """Points done, failed, running and skipped, of the total."""

    def render(self, task: Task) -> Text:
        f = task.fields
        text = Text(f"{f.get('finished', 0)}/{f.get('points', 0)} points", style="bold")
        text.append(f"  done {f.get('done', 0)}", style="green")
        text.append(f"  failed {f.get('failed', 0)}", style="red" if f.get("failed") else "")
        text.append(f"  running {f.get('running', 0)}", style="cyan")
        if f.get("skipped"):
            text.append(f"  skipped {f.get('skipped', 0)}", style="dim")
        return text


class _LeftColumn(ProgressColumn):
    """Elapsed wall time and the estimated time left."""

    def render(self, task: Task) -> Text:
        elapsed = task.fields.get("elapsed", 0.0)
        left = task.fields.get("left")
        text = f"{hms(elapsed)} elapsed"
        text += f", {hms(left)} left" if left is not None else ", time left: -"
        return Text(text, style="yellow")


@contextlib.contextmanager
def sweep_progress(quiet: bool, label: str = "sweep"):
    """A rich progress display for sweeps; yields the callback that :func:`run_points` takes."""
    if quiet:
        yield None
        return
    columns = (TextColumn("{task.description:<10}"), BarColumn(), _PointsColumn(), _LeftColumn())
    with Progress(*columns, console=ERR, transient=False, refresh_per_second=4) as bar:
        task = bar.add_task(label, total=1.0)

        def update(state: Any) -> None:
            fraction = (state.cost_done / state.cost_total) if state.cost_total else 1.0
            bar.update(task, completed=fraction if state.cost_total else 1.0,
                       points=state.total, finished=state.finished, done=state.done,
                       failed=state.failed, running=state.running, skipped=state.skipped,
                       elapsed=state.elapsed, left=state.seconds_left)

        yield update
