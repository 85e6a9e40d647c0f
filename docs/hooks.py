"""MkDocs hook: the figures and videos of `renders/` in the site, from their one copy,
and the browser replays.

The pages link them as `../renders/NAME` (a path that works in a clone of the
repository); the build adds every image and video of `renders/` to the site under
`renders/` and rewrites those links to it, so a figure renamed or removed is a broken
link, and a strict build fails on it.

The replays are the viewer's page and assets (`sim/outputs/web/static/`) under `replay/`,
once for every replay, and the scene documents `make demo` writes (`*-replay.json`)
under `renders/`: a page embeds one as `replay/viewer.html?data=../renders/NAME`.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

from mkdocs.structure.files import File, Files

ROOT = Path(__file__).resolve().parent.parent
RENDERS = ROOT / "renders"
STATIC = ROOT / "sim" / "outputs" / "web" / "static"
MEDIA = {".png", ".gif", ".mp4", ".svg"}
REPLAY = "-replay.json"
LINK = re.compile(r"\]\(\.\./renders/")


def on_files(files: Files, config: Any) -> Files:
    """Add each image, video and replay document of `renders/` as a site file under
    `renders/`, and the replay page's files under `replay/`."""
    for path in sorted(RENDERS.iterdir()):
        if path.suffix in MEDIA or path.name.endswith(REPLAY):
            files.append(File.generated(config, f"renders/{path.name}", abs_src_path=str(path)))
    for path in sorted(STATIC.iterdir()):
        files.append(File.generated(config, f"replay/{path.name}", abs_src_path=str(path)))
    return files


def on_page_markdown(markdown: str, page: Any, config: Any, files: Files) -> str:
    """`](../renders/NAME)` on a top-level page becomes the site's `](renders/NAME)`."""
    if "/" in page.file.src_uri:
        raise ValueError(f"{page.file.src_uri}: pages live at the top of docs/")
    return LINK.sub("](renders/", markdown)
