"""Progress of a long job on the console: what it is at, how many of how many, the time it
took so far and the time it will still take, with rich. The code that does the work (the
suite's matrix, an acceptance plan, the closed loop, a replay, the benches) takes a
`StepProgress` callback and stays unaware of the console; the command hands it
`step_progress`'s. On a console that is no terminal (a CI log, a test) rich draws nothing
live and prints the bar once when it ends. Below the rooms that use it: the suite is the
lowest of them."""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator

from rich.console import Console
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    SpinnerColumn,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)

StepProgress = Callable[[float, float, str], None]
"""`(done, total, what)`: `done` of `total` steps (or seconds) finished, `what` the one under
way; `what` empty when all are done."""


def no_progress(_done: float, _total: float, _what: str) -> None:
    """Nothing to show (the work called from Python, without a console)."""


@contextlib.contextmanager
def step_progress(console: Console, noun: str) -> Iterator[StepProgress]:
    """A progress bar of `noun`s (`runs`) on `console` for the block; yields its callback."""
    columns = (
        SpinnerColumn(),
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn(noun),
        TimeElapsedColumn(),
        TextColumn("left"),
        TimeRemainingColumn(),
    )
    # a few refreshes a second: the bar's thread must not take CPU from what a bench measures
    with Progress(*columns, console=console, refresh_per_second=2) as bar:
        task = bar.add_task("starting", total=None)

        def update(done: int, total: int, what: str) -> None:
            bar.update(task, completed=done, total=total, description=what or "done")

        yield update
