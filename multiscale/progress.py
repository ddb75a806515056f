"""When a command draws progress bars: one rule for every command line.

A bar is drawn on stderr when stderr is a terminal and neither ``--quiet``
nor ``--json`` was given; piped or redirected output (a batch job, a log
file, a test) gets no bar, only the result.
"""

from __future__ import annotations

import sys

__all__ = ["show_progress"]


def show_progress(args) -> bool:
    """Progress bars: on on a terminal, off with ``--quiet``/``--json`` or when stderr is not a terminal."""
    return not getattr(args, "quiet", False) and not getattr(args, "json", False) and sys.stderr.isatty()
