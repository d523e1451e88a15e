"""The memory's errors: a log file that cannot be opened, read or written.

The CLI prints any ``MemoryStoreError`` as one line, so every message names the log
file at fault and says what to do about it.
"""

from __future__ import annotations


class MemoryStoreError(Exception):
    """The memory log (its SQLite files or picture folder) cannot be used."""
