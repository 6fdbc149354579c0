"""What the packages' log records look like on a terminal: the CLIs' handler.

Library modules log to ``logging.getLogger(__name__)`` (children of ``orchestrator``) and print
nothing; ``orchestrate`` and ``bench-emulator`` show the records on stderr while a command runs.
Messages carry their own prefix (``fault: ...``, ``limit: ...``, ``warning: ...``), so the
format is the message alone and the terminal text is what it was when these were prints.
"""

from __future__ import annotations

import logging
import sys
from collections.abc import Iterator
from contextlib import contextmanager

__all__ = ["StderrHandler", "to_stderr"]


class StderrHandler(logging.Handler):
    """Writes to the ``sys.stderr`` of the moment, not the one it was created with (pytest's
    capsys replaces sys.stderr for every test)."""

    def emit(self, record: logging.LogRecord) -> None:
        try:
            stream = sys.stderr
            stream.write(self.format(record) + "\n")
            stream.flush()
        except Exception:
            self.handleError(record)


@contextmanager
def to_stderr(level: int = logging.INFO, name: str = "orchestrator") -> Iterator[None]:
    """Show the records of logger ``name`` at ``level`` and above on stderr inside the block.

    One handler however often this is entered (the tests call ``main()`` many times in one
    process); on leaving, the logger is as it was, so library use afterwards prints nothing.
    """
    logger = logging.getLogger(name)
    if any(isinstance(h, StderrHandler) for h in logger.handlers):
        yield
        return
    handler = StderrHandler()
    handler.setFormatter(logging.Formatter("%(message)s"))
    previous = logger.level
    logger.addHandler(handler)
    logger.setLevel(level)
    try:
        yield
    finally:
        logger.removeHandler(handler)
        logger.setLevel(previous)
