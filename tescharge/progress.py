"""Progress of long steps for a person: a bar on a terminal, a few plain lines in a log.

:func:`stage` says a long step has begun (emulating a season, calibrating, a closed-loop run); the command line
prints these lines on stderr from the first second (``tescharge: ...``), a library caller sees them through the
``tescharge.progress`` logger at INFO level. :func:`bar` is a :mod:`tqdm` bar that draws itself only when
stderr is a terminal, so a redirected output or a CI log gets the stage lines, not thousands of redraws.
"""
from __future__ import annotations

import logging
import sys

log = logging.getLogger("tescharge.progress")


def stage(msg: str, *args) -> None:
    """Announce a long step (a ``tescharge.progress`` INFO record)."""
    log.info(msg, *args)


def bar(total: int, desc: str, unit: str = "day", initial: int = 0):
    """A progress bar over ``total`` items, silent unless stderr is a terminal (its start is a :func:`stage`)."""
    from tqdm import tqdm

    stage("%s: %d %s(s)%s", desc, total, unit, f", {initial} done" if initial else "")
    return tqdm(total=total, initial=initial, desc=desc, unit=unit, mininterval=0.5, disable=None)


class _Stderr(logging.StreamHandler):
    """A handler that writes to whatever ``sys.stderr`` is at the time (not the one it was created with)."""

    @property
    def stream(self):
        return sys.stderr

    @stream.setter
    def stream(self, value):
        pass


def enable(on: bool = True) -> None:
    """Print the stage lines on stderr (the command line's default), or not."""
    for h in list(log.handlers):
        log.removeHandler(h)
    if on:
        h = _Stderr()
        h.setFormatter(logging.Formatter("tescharge: %(message)s"))
        log.addHandler(h)
        log.setLevel(logging.INFO)
    log.propagate = not on
