"""The few HTML pieces both reports are made of: one self-contained page (inline style,
images as data URIs, no script, nothing fetched), sections, tables and figures."""
from __future__ import annotations

from collections.abc import Iterable, Sequence
from html import escape
from pathlib import Path
from typing import Any

STYLE = """
body { font-family: system-ui, sans-serif; margin: 1.5em auto; max-width: 1150px;
       color: #111; line-height: 1.4; padding: 0 1em; }
h1 { font-size: 1.5em; } h2 { font-size: 1.2em; border-bottom: 1px solid #ccc;
       padding-bottom: .2em; margin-top: 2em; } h3 { font-size: 1em; margin: 1.2em 0 .3em; }
table { border-collapse: collapse; margin: .5em 0 1em; font-size: .85em; }
th, td { border: 1px solid #ccc; padding: .2em .5em; text-align: right; vertical-align: top; }
th { background: #f2f2f2; } td.text, th.text { text-align: left; }
figure { margin: .5em 0 1em; display: inline-block; vertical-align: top; }
figcaption { font-size: .8em; color: #444; max-width: 560px; }
img { max-width: 100%; } .thumbs img { width: 150px; image-rendering: pixelated;
       border: 1px solid #ccc; margin-right: 4px; }
.note { color: #444; font-size: .85em; } .ours { font-weight: 600; }
nav a { margin-right: .8em; font-size: .9em; }
"""


def page(title: str, sections: Sequence[tuple[str, str, str]]) -> str:
    """A whole page: ``sections`` are (id, heading, inner HTML), listed in a contents bar."""
    nav = " ".join(f'<a href="#{sid}">{escape(head)}</a>' for sid, head, _ in sections)
    body = "\n".join(f'<section id="{sid}"><h2>{escape(head)}</h2>\n{inner}\n</section>'
                     for sid, head, inner in sections)
    return (f"<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<title>{escape(title)}</title><style>{STYLE}</style></head><body>"
            f"<h1>{escape(title)}</h1><nav>{nav}</nav>\n{body}\n</body></html>\n")


def write_page(html: str, folder: Path, out: Any = None) -> Path:
    """``html`` written to ``out``, or to ``folder``/report.html; the path written."""
    path = Path(out) if out is not None else Path(folder) / "report.html"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(html)
    return path


def table(head: Sequence[str] | None, rows: Iterable[Sequence[object]],
          text_columns: Iterable[int] = (0,)) -> str:
    """Cells are escaped; columns in ``text_columns`` are left-aligned; no header row
    without ``head`` (a two-column list of facts)."""
    left = set(text_columns)

    def cell(tag: str, i: int, value: object) -> str:
        cls = ' class="text"' if i in left else ""
        return f"<{tag}{cls}>{escape(str(value))}</{tag}>"

    out = ["<table>" + ("<tr>" + "".join(cell("th", i, h) for i, h in enumerate(head)) + "</tr>"
                        if head is not None else "")]
    for row in rows:
        out.append("<tr>" + "".join(cell("td", i, v) for i, v in enumerate(row)) + "</tr>")
    return "\n".join(out) + "</table>"


def figure(uri: str, caption: str, alt: str | None = None) -> str:
    return (f'<figure><img src="{uri}" alt="{escape(alt or caption)}">'
            f"<figcaption>{escape(caption)}</figcaption></figure>")


def paragraph(text: str, cls: str = "") -> str:
    return f'<p class="{cls}">{escape(text)}</p>' if cls else f"<p>{escape(text)}</p>"
