"""Progress bars for long work (tqdm on stderr, hidden when stderr is not a terminal)."""

from __future__ import annotations

import sys
from collections.abc import Iterable, Iterator
from typing import TypeVar

T = TypeVar("T")


def progress_bar(total: int, desc: str = "", enabled: bool = True):
    """A tqdm bar to ``update()`` by hand; disabled when ``enabled`` is false or not a TTY."""
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, disable=not enabled or None, file=sys.stderr)


def progress(items: Iterable[T], total: int | None = None, desc: str = "", quiet: bool = False) -> Iterator[T]:
    """Iterate over ``items`` with a progress bar (see :func:`progress_bar`)."""
    from tqdm import tqdm

    yield from tqdm(items, total=total, desc=desc, disable=quiet or None, file=sys.stderr)
