"""RowSpool: fixed-width float rows kept in an anonymous temporary file (issue 14 §5).

A side log sampled all run long (the ground truth at 30 Hz) would otherwise
grow the process by its rows: a Python tuple of six floats is about 240 bytes.
The spool holds at most ``chunk_rows`` rows in memory and appends the rest to
a temporary file as raw float64, which ``array`` reads back bit for bit. The
file has no name and is gone when the spool is collected.
"""

from __future__ import annotations

import tempfile

import numpy as np

CHUNK_ROWS = 256


class RowSpool:
    """Append rows of ``width`` floats; ``array()`` is every row so far, (N, width) float64."""

    def __init__(self, width: int, *, chunk_rows: int = CHUNK_ROWS) -> None:
        if width < 1 or chunk_rows < 1:
            raise ValueError(f"RowSpool width = {width!r}, chunk_rows = {chunk_rows!r}: "
                             "both must be >= 1")
        self.width = width
        self._chunk = chunk_rows
        self._rows: list[tuple[float, ...]] = []
        self._file = None
        self._spooled = 0

    def __len__(self) -> int:
        return self._spooled + len(self._rows)

    def append(self, row: tuple[float, ...]) -> None:
        if len(row) != self.width:
            raise ValueError(f"RowSpool: a row of {len(row)} values, expected {self.width}")
        self._rows.append(row)
        if len(self._rows) >= self._chunk:
            if self._file is None:
                self._file = tempfile.TemporaryFile()
            np.asarray(self._rows, dtype=np.float64).tofile(self._file)
            self._spooled += len(self._rows)
            self._rows = []

    def array(self) -> np.ndarray:
        """(N, width) float64: the spooled rows, then those still in memory."""
        tail = np.asarray(self._rows, dtype=np.float64).reshape(-1, self.width)
        if self._file is None:
            return tail
        self._file.flush()
        self._file.seek(0)
        head = np.fromfile(self._file, dtype=np.float64, count=self._spooled * self.width)
        self._file.seek(0, 2)
        return np.concatenate([head.reshape(-1, self.width), tail])
