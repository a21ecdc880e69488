"""A progress bar on standard error for long loops, only when standard error is a terminal."""

from __future__ import annotations


def progress(items, description: str, total: int | None = None):
    """``items`` with a progress bar on standard error (rich), only when standard error is a terminal."""
    import sys

    items = list(items) if total is None else items
    if not sys.stderr.isatty():
        return items
    from rich.console import Console
    from rich.progress import track

    return track(
        items,
        description=description,
        total=total if total is not None else len(items),
        console=Console(stderr=True),
        transient=True,
    )


__all__ = ["progress"]
