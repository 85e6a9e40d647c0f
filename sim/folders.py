"""The project's folders: its root, the models and the committed outputs."""

from __future__ import annotations

from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
MODELS_DIR = ROOT / "models"
RENDERS = ROOT / "renders"
