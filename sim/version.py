"""The project's version: pyproject.toml's, as the installed metadata records it."""

from __future__ import annotations

from importlib.metadata import PackageNotFoundError, version

try:
    VERSION = version("lyapunov-arm")
except PackageNotFoundError:  # the sources on the path without `pip install -e .`
    VERSION = "unknown (not installed)"
