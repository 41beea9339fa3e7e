"""The progress bar the long commands show on a terminal (``dray dataset build``, ``dray fleet``)."""

from __future__ import annotations


def progress_bar(unit: str, stderr: bool = False):
    """A rich bar with done/total ``unit``, elapsed time and ETA (on stderr with ``stderr``)."""
    from rich.console import Console
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    return Progress(TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(),
                    TextColumn(unit), TimeElapsedColumn(), TextColumn("ETA"),
                    TimeRemainingColumn(), console=Console(stderr=True) if stderr else None,
                    transient=False)
