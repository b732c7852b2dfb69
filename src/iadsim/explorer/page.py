"""HTML of the interactive maps: Plotly's JavaScript embedded once, the explorer script
(``iadsim/data/explorer.js``), one JSON payload per sweep and one ``<div>`` per map.

Everything is inline, so a page opens offline and can be mailed as one file.
"""

from __future__ import annotations

import html
import json
from importlib import resources

from plotly.offline import get_plotlyjs

from iadsim.plotting import REGIME_STYLE

#: Style of the explorers (added to the page's own).
CSS = """.explorer{margin:1em 0;padding:.5em;border:1px solid #ddd}
.ex-row{display:flex;flex-wrap:wrap;gap:8px}.ex-map{width:600px;height:470px}
.ex-series{width:470px;height:470px}.ex-controls{font-size:90%}
.ex-hint{color:#666;margin-left:1em}.ex-title{font-weight:bold;margin-bottom:.3em}
pre.spec{font-size:80%;background:#f6f6f6;padding:.5em;overflow-x:auto}
@media print{.ex-controls{display:none}}"""


#: Colour of cells without a value in the chosen field (rejected fit, failed run).
MASKED_COLOUR = "#d9d9d9"


def plotly_script() -> str:
    """Plotly's JavaScript as an inline ``<script>`` (about 4.8 MB)."""
    return f'<script type="text/javascript">{get_plotlyjs()}</script>'


def _json_script(element_id: str, value) -> str:
    text = json.dumps(value, separators=(",", ":"), allow_nan=False).replace("</", "<\\/")
    return f'<script type="application/json" id="{element_id}">{text}</script>'


def _config() -> dict:
    regimes = [[name, label, colour] for name, (label, colour) in REGIME_STYLE.items()]
    return {"regimes": regimes + [["unclassified", "not classified", "#ffffff"]],
            "masked": MASKED_COLOUR}


def explorer(element_id: str, payload_key: str, colour: str = "b_fit",
             title: str | None = None) -> str:
    """The ``<div>`` of one map of payload ``payload_key``, first coloured by ``colour``
    ('b_fit', 'b_linear' or 'regime'), titled ``title`` (default the payload's)."""
    titled = f' data-title="{html.escape(title)}"' if title else ""
    return (f'<div class="explorer" id="{html.escape(element_id)}" '
            f'data-payload="{html.escape(payload_key)}" data-colour="{html.escape(colour)}"'
            f'{titled}><div class="ex-title"></div><div class="ex-controls">'
            'colour: <select class="ex-colour"></select> '
            '<label><input type="checkbox" class="ex-zero" checked> B = 0 line</label>'
            '<span class="ex-hint">hover a cell for its values; click it for alpha(t) and '
            'Delta theta(t); drag to zoom, shift-drag or the pan tool to pan, double-click '
            'to reset</span></div>'
            '<div class="ex-row"><div class="ex-map"></div><div class="ex-series"></div>'
            '</div></div>')


def scripts(payloads: dict[str, dict]) -> str:
    """Everything after the explorers: the payloads, Plotly and the explorer script."""
    script = resources.files("iadsim").joinpath("data/explorer.js").read_text()
    parts = [_json_script("iadsim-explorer-config", _config())]
    parts += [_json_script(f"iadsim-payload-{key}", value) for key, value in payloads.items()]
    parts += [plotly_script(), f"<script>{script}</script>"]
    return "\n".join(parts)


def standalone(title: str, paragraphs: list[str], maps: list[tuple[str, str, str]],
               payloads: dict[str, dict], preformatted: str = "") -> str:
    """A page of its own: ``maps`` are (element id, payload key, colour); ``preformatted``
    (the spec) is shown verbatim after the maps."""
    body = [f"<h1>{html.escape(title)}</h1>"]
    body += [f"<p>{html.escape(p)}</p>" for p in paragraphs]
    body += [explorer(*m) for m in maps]
    if preformatted:
        body.append(f'<pre class="spec">{html.escape(preformatted)}</pre>')
    return ("<!DOCTYPE html>\n<html><head><meta charset='utf-8'>"
            f"<title>{html.escape(title)}</title><style>body{{font-family:Helvetica,Arial,"
            f"sans-serif;max-width:1150px;margin:2em auto;color:#222}}{CSS}</style></head>"
            f"<body>\n{''.join(body)}\n{scripts(payloads)}\n</body></html>\n")
