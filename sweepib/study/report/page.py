"""The report's page: an ordered list of blocks (headings, paragraphs, tables,
figures) rendered twice, as one self-contained HTML document (PNGs embedded
as base64) and as Markdown linking the PNGs written beside it."""
from __future__ import annotations

import base64
import html
import re
from dataclasses import dataclass, field
from pathlib import Path

__all__ = ["Page", "render_html", "render_markdown"]


@dataclass
class Page:
    """An ordered list of blocks: ``(kind, *content)``."""

    blocks: list = field(default_factory=list)

    def h(self, level: int, text: str):
        self.blocks.append(("h", level, text))

    def p(self, text: str):
        self.blocks.append(("p", text))

    def table(self, header: list, rows: list, caption: str = ""):
        filled = [[_cell(c) for c in row] for row in rows]
        self.blocks.append(("table", [_cell(c) for c in header], filled, caption))

    def figure(self, png: Path, caption: str):
        self.blocks.append(("figure", Path(png), caption))


def _cell(value) -> str:
    text = str(value).strip()
    return text if text else "–"


def _inline_html(text: str) -> str:
    """Escape, then `code` spans."""
    return re.sub(r"`([^`]+)`", r"<code>\1</code>", html.escape(text, quote=False))


_CSS = """
body { font-family: system-ui, sans-serif; max-width: 72rem; margin: 2rem auto; padding: 0 1rem;
       color: #222; line-height: 1.45; }
h1 { font-size: 1.6rem; } h2 { font-size: 1.25rem; margin-top: 2.2rem; border-bottom: 1px solid #ccc; }
table { border-collapse: collapse; margin: 0.8rem 0; font-size: 0.9rem; }
th, td { border: 1px solid #bbb; padding: 0.3rem 0.55rem; vertical-align: top; text-align: left; }
th { background: #f0f0f0; }
caption { caption-side: bottom; font-size: 0.85rem; color: #555; text-align: left; padding-top: 0.3rem; }
figure { margin: 1rem 0; } figure img { max-width: 100%; height: auto; border: 1px solid #ddd; }
figcaption { font-size: 0.85rem; color: #555; }
code { background: #f4f4f4; padding: 0 0.2rem; }
"""


def render_html(page: Page, title: str, embed: bool = True) -> str:
    """The page as one HTML document (PNGs as base64 data URLs if ``embed``)."""
    out = ["<!DOCTYPE html>", '<html lang="en"><head><meta charset="utf-8">',
           f"<title>{html.escape(title)}</title>", f"<style>{_CSS}</style></head><body>"]
    for kind, *rest in page.blocks:
        if kind == "h":
            level, text = rest
            out.append(f"<h{level}>{_inline_html(text)}</h{level}>")
        elif kind == "p":
            out.append(f"<p>{_inline_html(rest[0])}</p>")
        elif kind == "table":
            header, rows, caption = rest
            out.append("<table>")
            if caption:
                out.append(f"<caption>{_inline_html(caption)}</caption>")
            out.append("<thead><tr>" + "".join(f"<th>{_inline_html(c)}</th>" for c in header) + "</tr></thead>")
            out.append("<tbody>")
            for row in rows:
                out.append("<tr>" + "".join(f"<td>{_inline_html(c)}</td>" for c in row) + "</tr>")
            out.append("</tbody></table>")
        elif kind == "figure":
            png, caption = rest
            src = ("data:image/png;base64," + base64.b64encode(png.read_bytes()).decode("ascii")
                   if embed else html.escape(png.name))
            out.append(f'<figure><img src="{src}" alt="{html.escape(caption)}">'
                       f"<figcaption>{_inline_html(caption)}</figcaption></figure>")
    out.append("</body></html>")
    return "\n".join(out) + "\n"


def _md_cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def render_markdown(page: Page) -> str:
    """The page as Markdown (figures link the PNGs next to it)."""
    out = []
    for kind, *rest in page.blocks:
        if kind == "h":
            level, text = rest
            out += ["#" * level + " " + text, ""]
        elif kind == "p":
            out += [rest[0], ""]
        elif kind == "table":
            header, rows, caption = rest
            out.append("| " + " | ".join(_md_cell(c) for c in header) + " |")
            out.append("|" + "---|" * len(header))
            out += ["| " + " | ".join(_md_cell(c) for c in row) + " |" for row in rows]
            out += ([""] + [f"*{caption}*"] if caption else []) + [""]
        elif kind == "figure":
            png, caption = rest
            out += [f"![{caption}]({png.name})", "", f"*{caption}*", ""]
    return "\n".join(out).rstrip() + "\n"

