"""The reproduction report: one Markdown file and one self-contained HTML file (figures
embedded as data URIs, interactive maps with Plotly's JavaScript inline, so it opens
offline and can be mailed as one file)."""

import base64
import html
from dataclasses import dataclass, field
from pathlib import Path

from iadsim.explorer.page import CSS as EXPLORER_CSS


@dataclass
class Section:
    """A titled block of prose, tables (header + rows) and figures (paths under DIR)."""

    title: str
    paragraphs: list[str] = field(default_factory=list)
    tables: list[tuple[list[str], list[list[str]]]] = field(default_factory=list)
    figures: list[tuple[str, str]] = field(default_factory=list)  # (relative path, caption)
    #: HTML only: interactive maps (:func:`iadsim.explorer.page.explorer`); the section's
    #: figures then follow as the static version, folded.
    interactive: list[str] = field(default_factory=list)


def _markdown_table(header, rows) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(cell).replace("|", "\\|") for cell in row) + " |"
              for row in rows]
    return "\n".join(lines)


def to_markdown(title: str, sections: list[Section]) -> str:
    out = [f"# {title}", ""]
    for section in sections:
        out += [f"## {section.title}", ""]
        for paragraph in section.paragraphs:
            out += [paragraph, ""]
        for header, rows in section.tables:
            out += [_markdown_table(header, rows), ""]
        for path, caption in section.figures:
            out += [f"![{caption}]({path})", "", f"*{caption}*", ""]
    return "\n".join(out)


def _data_uri(path: Path) -> str:
    return "data:image/png;base64," + base64.b64encode(path.read_bytes()).decode("ascii")


CSS = """body{font-family:Helvetica,Arial,sans-serif;max-width:1150px;margin:2em auto;
line-height:1.45;color:#222}table{border-collapse:collapse;margin:1em 0;font-size:90%}
td,th{border:1px solid #bbb;padding:4px 8px;text-align:left;vertical-align:top}
th{background:#eee}img{max-width:100%;border:1px solid #ddd}figure{margin:1.5em 0}
figcaption{font-style:italic;font-size:90%}.yes{color:#1a7a2e;font-weight:bold}
.no{color:#b02a2a;font-weight:bold}.open{color:#a86400;font-weight:bold}"""


def _cell(text: str) -> str:
    escaped = html.escape(str(text))
    if text in ("reproduced", "pass"):
        return f'<td class="yes">{escaped}</td>'
    if text in ("not reproduced", "FAIL"):
        return f'<td class="no">{escaped}</td>'
    if text == "undetermined":
        return f'<td class="open">{escaped}</td>'
    return f"<td>{escaped}</td>"


def _figure(root: Path, path: str, caption: str) -> str:
    return (f"<figure><img src='{_data_uri(root / path)}' alt='{html.escape(caption)}'>"
            f"<figcaption>{html.escape(caption)} ({html.escape(path)})</figcaption></figure>")


def to_html(title: str, sections: list[Section], root: Path, scripts: str = "") -> str:
    """The page; ``scripts`` (the explorers' payloads and code) go at the end of the body."""
    out = ["<!DOCTYPE html>", "<html><head><meta charset='utf-8'>",
           f"<title>{html.escape(title)}</title><style>{CSS}{EXPLORER_CSS}</style></head>"
           "<body>", f"<h1>{html.escape(title)}</h1>"]
    for section in sections:
        out.append(f"<h2>{html.escape(section.title)}</h2>")
        out += [f"<p>{html.escape(paragraph)}</p>" for paragraph in section.paragraphs]
        for header, rows in section.tables:
            out.append("<table><tr>" + "".join(f"<th>{html.escape(h)}</th>" for h in header)
                       + "</tr>")
            out += ["<tr>" + "".join(_cell(cell) for cell in row) + "</tr>" for row in rows]
            out.append("</table>")
        out += section.interactive
        figures = [_figure(root, path, caption) for path, caption in section.figures]
        if section.interactive and figures:
            out.append("<details class='static'><summary>static figure (PNG, as in "
                       "report.md)</summary>" + "".join(figures) + "</details>")
        else:
            out += figures
    out += [scripts, "</body></html>"]
    return "\n".join(out)


def write(root: Path, title: str, sections: list[Section],
          scripts: str = "") -> tuple[Path, Path]:
    markdown = root / "report.md"
    page = root / "report.html"
    markdown.write_text(to_markdown(title, sections))
    page.write_text(to_html(title, sections, root, scripts))
    return markdown, page
