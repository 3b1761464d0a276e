"""Progress displays (rich): one run's simulated time and event rate, a sweep's points."""

from __future__ import annotations

import contextlib
from typing import Any

from rich.progress import BarColumn, Progress, ProgressColumn, Task, TextColumn
from rich.text import Text

from vibrobox.cli.common import ERR, hms

__all__ = ["RateColumn", "SimTimeColumn", "sweep_progress"]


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
