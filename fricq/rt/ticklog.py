"""Writer of the tick log (``.frqlog``, layout in :mod:`fricq.io.frqlog`).

The loop only packs a record into a preallocated block (``struct.pack_into``, about
0.2 us); a full block goes to an I/O-only thread that appends it with one ``os.write``
(which releases the GIL, so the loop keeps running). The file is append-only: after a
SIGKILL it holds the header and every block written so far, and
:func:`fricq.io.frqlog.read_ticks` reads it up to the last complete record. If the
writer thread falls so far behind that no block is free, records are dropped and
counted, never waited for.
"""

from __future__ import annotations

import json
import os
import queue
import threading
from pathlib import Path
from typing import Any

from fricq.errors import DriverError
from fricq.io import frqlog as _f
from fricq.outputs import jsonable

__all__ = ["TickLogWriter"]


class TickLogWriter:
    """Append tick records to a ``.frqlog`` file.

    Parameters
    ----------
    path : str or Path
        Output file (replaced).
    header : dict
        JSON-ready run description; the format keys are added here.
    block_records : int
        Records per block (one write each). 256 records of 128 bytes at 2 kHz is one
        write every 128 ms: what a crash can lose.
    n_blocks : int
        Blocks in the ring.
    threaded : bool
        Write blocks from an I/O thread (default); False writes them in the caller.

    Attributes
    ----------
    records, dropped : int
        Records accepted and records dropped because no block was free.
    """

    def __init__(self, path: str | Path, header: dict[str, Any], *, block_records: int = 256,
                 n_blocks: int = 16, threaded: bool = True) -> None:
        self.path = Path(path)
        self._rec = _f.RECORD
        self._block_records = int(block_records)
        self._blocks = [bytearray(self._rec.size * block_records) for _ in range(n_blocks)]
        self._busy = [False] * n_blocks
        self._cur = 0
        self._fill = 0
        self.records = self.dropped = 0
        head = {"frqlog": _f.FORMAT_VERSION, "record_size": self._rec.size,
                "columns": _f.header_columns(), **header}
        line = json.dumps(jsonable(head), allow_nan=False, default=str).encode() + b"\n"
        try:
            self._fd = os.open(self.path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC | os.O_APPEND,
                               0o644)
            os.write(self._fd, line)
        except OSError as err:
            msg = f"cannot write the tick log ({err.strerror})"
            raise DriverError(msg,
                              source=str(self.path)) from err
        self._error: OSError | None = None
        self._queue: queue.SimpleQueue[int | None] = queue.SimpleQueue()
        self._thread: threading.Thread | None = None
        if threaded:
            self._thread = threading.Thread(target=self._drain, name="frqlog-writer",
                                            daemon=True)
            self._thread.start()

    def _write_block(self, k: int, n_bytes: int) -> None:
        try:
            view = memoryview(self._blocks[k])[:n_bytes]
            while view:
                view = view[os.write(self._fd, view):]
        except OSError as err:
            self._error = err
        finally:
            self._busy[k] = False

    def _drain(self) -> None:
        while True:
            k = self._queue.get()
            if k is None:
                return
            self._write_block(k, len(self._blocks[k]))

    def append(self, *values: Any) -> None:
        """Add one record (values in :data:`fricq.io.frqlog.COLUMNS` order)."""
        if self._fill == 0 and self._busy[self._cur]:
            self.dropped += 1
            return
        self._rec.pack_into(self._blocks[self._cur], self._fill * self._rec.size, *values)
        self._fill += 1
        self.records += 1
        if self._fill == self._block_records:
            k = self._cur
            self._busy[k] = True
            if self._thread is not None:
                self._queue.put(k)
            else:
                self._write_block(k, len(self._blocks[k]))
            self._cur = (k + 1) % len(self._blocks)
            self._fill = 0

    def close(self, footer: dict[str, Any]) -> None:
        """Write the partial block, the end marker and `footer`; close the file.

        Raises
        ------
        DriverError
            If a block could not be written (disk full, I/O error).
        """
        if self._thread is not None:
            self._queue.put(None)
            self._thread.join()
            self._thread = None
        if self._fill:
            self._write_block(self._cur, self._fill * self._rec.size)
            self._fill = 0
        foot = {"frqlog_footer": 1, "records": self.records, "dropped_records": self.dropped,
                **footer}
        tail = _f.END_MARKER.ljust(self._rec.size, b"\0") + json.dumps(
            jsonable(foot), allow_nan=False, default=str).encode() + b"\n"
        try:
            os.write(self._fd, tail)
        except OSError as err:
            self._error = self._error or err
        os.close(self._fd)
        if self._error is not None:
            msg = f"tick log incomplete ({self._error.strerror})"
            raise DriverError(msg,
                              source=str(self.path)) from self._error

    def abandon(self) -> None:
        """Stop the writer thread and close the file without a footer (as after a crash)."""
        if self._thread is not None:
            self._queue.put(None)
            self._thread.join()
            self._thread = None
        os.close(self._fd)
