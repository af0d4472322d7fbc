"""One self-contained HTML page: BokehJS, styles, data and images all inline.

A :class:`Page` collects blocks (headings, prose, tables, code, Bokeh plots, frame players)
and renders them to a single string. Nothing in it refers to a URL: the page renders
offline, from a ``file://`` address, with the network off.
"""

from __future__ import annotations

import base64
import html
import json
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from ohmdrive.provenance import versions

_STYLE = """
body { font-family: system-ui, sans-serif; max-width: 1180px; margin: 1.5em auto;
       padding: 0 1em; color: #222; line-height: 1.45; }
h1 { font-size: 1.6em; } h2 { margin-top: 1.8em; border-bottom: 1px solid #ddd; }
table { border-collapse: collapse; font-size: 0.85em; margin: 0.8em 0; }
th, td { border: 1px solid #ccc; padding: 2px 7px; text-align: right; }
th { background: #f2f2f2; } td.text { text-align: left; }
pre { background: #f6f6f6; padding: 0.7em; overflow-x: auto; font-size: 0.85em; }
.ohm-note { background: #fff8e0; border-left: 4px solid #e0b000; padding: 0.4em 0.8em; }
.ohm-player { margin: 1em 0; }
.ohm-player img { display: block; border: 1px solid #999; max-width: 100%; }
.ohm-controls { margin-top: 0.4em; display: flex; gap: 0.8em; align-items: center; }
.ohm-controls input[type=range] { flex: 1; max-width: 520px; }
"""

_PLAYER_JS = """
document.querySelectorAll('.ohm-player').forEach(function (el) {
  var data = JSON.parse(el.querySelector('script.ohm-frames').textContent);
  var img = el.querySelector('img'), slider = el.querySelector('input'),
      button = el.querySelector('button'), label = el.querySelector('.ohm-time'), timer = null;
  function show(i) {
    img.src = 'data:image/png;base64,' + data.frames[i];
    slider.value = i; el.dataset.frame = i;
    label.textContent = 't = ' + data.times[i].toFixed(2) + ' s';
  }
  function stop() { clearInterval(timer); timer = null; button.textContent = 'Play'; }
  button.addEventListener('click', function () {
    if (timer !== null) { stop(); return; }
    button.textContent = 'Pause';
    timer = setInterval(function () {
      var i = (parseInt(slider.value, 10) + 1) % data.frames.length; show(i);
      if (i === data.frames.length - 1) { stop(); }
    }, 1000 / data.fps);
  });
  slider.addEventListener('input', function () { stop(); show(parseInt(slider.value, 10)); });
  show(0);
});
"""


def esc(text: object) -> str:
    """HTML-escape ``text`` (its ``str``).

    Parameters
    ----------
    text
        Anything.

    Returns
    -------
    str
        The escaped text.
    """
    return html.escape(str(text), quote=True)


@dataclass(frozen=True)
class Cell:
    """A table cell: what is shown, and the exact value and key it comes from.

    Attributes
    ----------
    text : str
        The displayed text.
    key : str or None
        Path of the value in the data file the table reproduces (``"a/b/c"``).
    value : object
        The exact value (JSON), checked against the data file by the browser test.
    """

    text: str
    key: str | None = None
    value: Any = None


@dataclass
class Page:
    """An HTML report under construction.

    Parameters
    ----------
    title
        Page title and first heading.
    command
        The command line that made the report.
    """

    title: str
    command: str
    _blocks: list[str] = field(default_factory=list, init=False)
    _plots: dict[str, Any] = field(default_factory=dict, init=False)

    def heading(self, text: str) -> None:
        """Add a section heading.

        Parameters
        ----------
        text
            The heading.
        """
        self._blocks.append(f"<h2>{esc(text)}</h2>")

    def prose(self, text: str) -> None:
        """Add a paragraph (plain text, escaped).

        Parameters
        ----------
        text
            The paragraph.
        """
        self._blocks.append(f"<p>{esc(text)}</p>")

    def note(self, text: str) -> None:
        """Add a highlighted note (decimation, aggregation).

        Parameters
        ----------
        text
            The note.
        """
        self._blocks.append(f'<p class="ohm-note">{esc(text)}</p>')

    def code(self, text: str, caption: str | None = None) -> None:
        """Add a preformatted block (a scenario file).

        Parameters
        ----------
        text
            The text, shown verbatim.
        caption
            A line above it.
        """
        if caption:
            self._blocks.append(f"<p><b>{esc(caption)}</b></p>")
        self._blocks.append(f"<pre>{esc(text)}</pre>")

    def table(self, header: Sequence[str], rows: Sequence[Sequence[Cell]], source: str,
              name: str) -> None:
        """Add a table whose cells carry their exact values and keys.

        Parameters
        ----------
        header
            Column titles.
        rows
            The cells.
        source
            The data file the keyed cells come from (``"metrics.json"``).
        name
            Identifier of the table.
        """
        out = [f'<table class="ohm-table" data-source="{esc(source)}" data-name="{esc(name)}">',
               "<tr>" + "".join(f"<th>{esc(h)}</th>" for h in header) + "</tr>"]
        for row in rows:
            cells = []
            for c in row:
                if c.key is None:
                    cells.append(f'<td class="text">{esc(c.text)}</td>')
                else:
                    cells.append(f'<td data-key="{esc(c.key)}" '
                                 f'data-value="{esc(json.dumps(c.value))}">{esc(c.text)}</td>')
            out.append("<tr>" + "".join(cells) + "</tr>")
        out.append("</table>")
        self._blocks.append("\n".join(out))

    def plot(self, name: str, model: Any) -> None:
        """Add a Bokeh plot or layout.

        Parameters
        ----------
        name
            Identifier of the plot (unique on the page).
        model
            The Bokeh model.
        """
        self._plots[name] = model
        self._blocks.append(f'<div class="ohm-plot" data-plot="{esc(name)}">{{{{plot:{name}}}}}'
                            "</div>")

    def player(self, name: str, pngs: Sequence[bytes], times: Sequence[float], fps: float,
               caption: str) -> None:
        """Add an animation: its frames, a play button and a slider.

        Parameters
        ----------
        name
            Identifier of the player.
        pngs
            The frames as PNG files.
        times
            Simulation time [s] of each frame.
        fps
            Playback rate [frames/s].
        caption
            A line under the player.
        """
        data = {"fps": fps, "times": [round(float(t), 4) for t in times],
                "frames": [base64.b64encode(p).decode("ascii") for p in pngs]}
        payload = json.dumps(data, separators=(",", ":")).replace("</", "<\\/")
        self._blocks.append(
            f'<div class="ohm-player" data-player="{esc(name)}" data-frame="0">'
            f'<img alt="{esc(caption)}">'
            '<div class="ohm-controls"><button type="button">Play</button>'
            f'<input type="range" min="0" max="{len(pngs) - 1}" value="0" step="1">'
            '<span class="ohm-time"></span></div>'
            f'<script type="application/json" class="ohm-frames">{payload}</script>'
            f"<p>{esc(caption)}</p></div>")

    def render(self) -> str:
        """The whole page: provenance appended, every plot and script inline.

        Returns
        -------
        str
            The HTML document.
        """
        from bokeh.embed import components
        from bokeh.resources import Resources

        self.heading("Provenance")
        self.prose(f"Made by: {self.command}")
        vers = versions()
        self.table(["package", "version"],
                   [[Cell(k), Cell(v)] for k, v in vers.items()], "versions", "versions")
        body = "\n".join(self._blocks)
        script = ""
        if self._plots:
            script, divs = components(self._plots)
            for name, div in divs.items():
                body = body.replace(f"{{{{plot:{name}}}}}", div)
        bokeh_js = Resources(mode="inline", components=["bokeh"]).render_js()
        return ("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
                f"<title>{esc(self.title)}</title>\n"
                '<link rel="icon" href="data:,">\n'
                f"<style>{_STYLE}</style>\n{bokeh_js}\n</head>\n<body>\n"
                f"<h1>{esc(self.title)}</h1>\n{body}\n{script}\n"
                f"<script>{_PLAYER_JS}</script>\n</body>\n</html>\n")


def metric_text(value: object) -> str:
    """How a metric value is shown: 4 significant digits, ``n/a`` for None.

    Parameters
    ----------
    value
        A float, bool or None.

    Returns
    -------
    str
        The text.
    """
    if value is None:
        return "n/a"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float | int):
        return f"{value:.4g}"
    return str(value)


def key_cell(data: Any, key: str) -> Cell:
    """A :class:`Cell` showing the value at ``key`` (``"a/b/c"``) of ``data``.

    Parameters
    ----------
    data
        The nested data the table reproduces (dicts and lists).
    key
        Slash-separated path into it.

    Returns
    -------
    Cell
        The cell.
    """
    value: Any = data
    for part in key.split("/"):
        value = value[int(part)] if isinstance(value, list) else value[part]
    return Cell(metric_text(value), key, value)
