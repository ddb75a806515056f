"""Readers for the files LAMMPS writes that multiscale consumes."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from multiscale.errors import FileFormatError

__all__ = ["read_ave_chunk"]


def read_ave_chunk(path: str | Path, *, allow_partial: bool = True) -> dict:
    """Read a ``fix ave/chunk ... file`` output.

    Returns
    -------
    dict
        ``steps`` (T,), ``columns`` (names after ``Chunk``), and ``data``
        (T, n_chunks, n_columns) as float arrays.  A frame cut short by an
        interrupted run is dropped when *allow_partial*.
    """
    path = Path(path)
    try:
        lines = path.read_text().splitlines()
    except OSError as exc:
        raise FileFormatError(f"{path}: cannot read chunk profile ({exc})") from None
    columns: list[str] = []
    steps, frames = [], []
    i = 0
    while i < len(lines):
        line = lines[i]
        if line.startswith("#"):
            if line.startswith("# Chunk"):
                columns = line[2:].split()[1:]
            i += 1
            continue
        head = line.split()
        if len(head) != 3:
            i += 1
            continue
        step, n = int(head[0]), int(head[1])
        block = lines[i + 1:i + 1 + n]
        if len(block) < n:
            if allow_partial:
                break
            raise FileFormatError(f"{path}: frame at step {step} is truncated")
        try:
            frames.append(np.array([[float(v) for v in row.split()[1:]] for row in block]))
        except ValueError:
            if allow_partial:
                break
            raise FileFormatError(f"{path}: unreadable frame at step {step}") from None
        steps.append(step)
        i += 1 + n
    if not frames:
        return {"steps": np.zeros(0, int), "columns": columns, "data": np.zeros((0, 0, len(columns)))}
    return {"steps": np.array(steps), "columns": columns, "data": np.stack(frames)}
