"""Readers of the layered deck's ``fix ave/time`` files (scalar windows and per-row vector blocks)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["read_windows", "read_vector", "replica_mean"]


def read_windows(path: Path) -> np.ndarray:
    """``fix ave/time`` scalar output: rows of (step, values...)."""
    if not path.exists():
        return np.zeros((0, 1))
    return np.loadtxt(path, comments="#", ndmin=2)


def replica_mean(blocks: list[np.ndarray], skip: int, n: int) -> np.ndarray:
    """Mean profile over replicas of ``fix ave/time`` vector blocks, each without its first 1/*skip* windows."""
    prof = [b[len(b) // skip:].mean(axis=0)[:n] for b in blocks if len(b)]
    return np.mean(prof, axis=0) if prof else np.full(n, np.nan)


def read_vector(path: Path) -> np.ndarray:
    """``fix ave/time ... mode vector`` output: (windows, rows) of the first value column."""
    if not path.exists():
        return np.zeros((0, 0))
    lines = [ln for ln in path.read_text().splitlines() if ln.strip() and not ln.startswith("#")]
    out, i = [], 0
    while i < len(lines):
        head = lines[i].split()
        n = int(head[1])
        block = lines[i + 1:i + 1 + n]
        if len(block) < n:
            break
        out.append([float(b.split()[1]) for b in block])
        i += 1 + n
    return np.array(out)
