"""Where the shipped data live, installed or in a source checkout.

``forcefields/`` and ``data/`` sit at the top of the repository; an
installed wheel maps them to ``multiscale/forcefields`` and
``multiscale/data`` (see ``[tool.setuptools.package-dir]``).
"""

from __future__ import annotations

from pathlib import Path

_PKG = Path(__file__).resolve().parent


def _resolve(name: str) -> Path:
    installed = _PKG / name
    if installed.is_dir():
        return installed
    return _PKG.parent / name


def forcefields_dir() -> Path:
    return _resolve("forcefields")


def data_dir() -> Path:
    return _resolve("data")
