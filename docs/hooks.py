"""MkDocs hook: the figures and videos of `renders/` in the site, from their one copy.

The pages link them as `../renders/NAME` (a path that works in a clone of the
repository); the build adds every image and video of `renders/` to the site under
`renders/` and rewrites those links to it, so a figure renamed or removed is a broken
link, and a strict build fails on it.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

from mkdocs.structure.files import File, Files

RENDERS = Path(__file__).resolve().parent.parent / "renders"
MEDIA = {".png", ".gif", ".mp4", ".svg"}
LINK = re.compile(r"\]\(\.\./renders/")


def on_files(files: Files, config: Any) -> Files:
    """Add each image and video of `renders/` as a site file under `renders/`."""
    for path in sorted(RENDERS.iterdir()):
        if path.suffix in MEDIA:
            files.append(File.generated(config, f"renders/{path.name}", abs_src_path=str(path)))
    return files


def on_page_markdown(markdown: str, page: Any, config: Any, files: Files) -> str:
    """`](../renders/NAME)` on a top-level page becomes the site's `](renders/NAME)`."""
    if "/" in page.file.src_uri:
        raise ValueError(f"{page.file.src_uri}: pages live at the top of docs/")
    return LINK.sub("](renders/", markdown)
