"""The page (`static/`): its three files, served as they are by a site or the live
server, or made into one self-contained HTML file with a document inline."""

from __future__ import annotations

import html
from pathlib import Path

STATIC = Path(__file__).with_name("static")
PAGE, SCRIPT, STYLE = STATIC / "viewer.html", STATIC / "viewer.js", STATIC / "viewer.css"


def single_page(document: str) -> str:
    """`static/viewer.html` with its style, script and the document `document` (JSON) in
    it."""
    page = PAGE.read_text()
    style = f"<style>\n{STYLE.read_text()}</style>"
    script = f"<script>\n{SCRIPT.read_text()}</script>"
    # "</" inside a script element would end it; JSON allows "<\/".
    escaped = document.replace("</", "<\\/")
    data = f"<script>window.SCENE_DOCUMENT = {escaped};</script>"
    for line, content in (
        ('<link rel="stylesheet" href="viewer.css">', style),
        ("<!-- SCENE_DOCUMENT -->", data),
        ('<script src="viewer.js"></script>', script),
    ):
        if page.count(line) != 1:
            raise RuntimeError(f"{PAGE} must hold {html.escape(line)} once")
        page = page.replace(line, content)
    return page
