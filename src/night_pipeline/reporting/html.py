"""A self-contained HTML report: tables, metrics and images embedded, nothing fetched."""

from __future__ import annotations

import base64
import html
import math
from collections.abc import Iterable, Mapping

import cv2
import numpy as np
import pandas as pd

STYLE = """
body { font-family: system-ui, sans-serif; margin: 2em auto; max-width: 1100px; color: #222; }
h1 { border-bottom: 2px solid #4878a8; } h2 { margin-top: 2em; border-bottom: 1px solid #ccc; }
p.ran { background: #eef3f8; padding: .4em .7em; border-left: 4px solid #4878a8; }
table { border-collapse: collapse; font-size: 12px; margin: .5em 0; }
div.wide { max-width: 100%; overflow-x: auto; }  /* a wide table scrolls inside the page */
h4 { margin: .8em 0 .2em; font-size: 13px; color: #555; }
ul.findings li { margin: .3em 0; }
td, th { border: 1px solid #ccc; padding: 2px 6px; text-align: right; }
th { background: #f3f3f3; } td:first-child, th:first-child { text-align: left; }
img { max-width: 100%; border: 1px solid #ddd; margin: .3em 0; }
details { margin: .5em 0; } summary { cursor: pointer; color: #4878a8; }
"""


def fmt(value) -> str:
    """A number or value as text: floats with up to 4 significant decimals, NaN as a dash."""
    if isinstance(value, bool) or value is None:
        return html.escape(str(value))
    if isinstance(value, int | np.integer):
        return str(int(value))
    if isinstance(value, float | np.floating):
        if math.isnan(value):
            return "–"
        return f"{value:.4g}" if abs(value) < 1e4 else f"{value:.0f}"
    return html.escape(str(value))


def _scalar(value) -> bool:
    return not isinstance(value, Mapping | list | tuple) or (
        isinstance(value, list | tuple) and all(not isinstance(v, Mapping | list | tuple) for v in value)
    )


def _text(value, max_list: int = 12) -> str:
    if isinstance(value, list | tuple):
        shown = ", ".join(fmt(v) for v in value[:max_list])
        return shown + (f", … ({len(value)} in all)" if len(value) > max_list else "")
    return fmt(value)


def _label(key) -> str:
    return html.escape(str(key).replace("_", " "))


def metrics_table(metrics: Mapping, max_rows: int = 60) -> str:
    """A metrics dict laid out as tables, never as dotted keys: its plain values as one
    ``name | value`` table; a mapping whose entries are mappings of plain values (per traversal,
    per class, per method) as one table with a row per entry; a list of such mappings likewise;
    any other mapping under its own heading, recursively."""
    plain = [(k, v) for k, v in metrics.items() if _scalar(v)]
    parts = []
    if plain:
        body = "".join(f"<tr><td>{_label(k)}</td><td>{_text(v)}</td></tr>" for k, v in plain[:max_rows])
        parts.append(f'<div class="wide"><table>{body}</table></div>')
    for key, value in metrics.items():
        if _scalar(value) or not value:
            continue
        rows = list(value.items()) if isinstance(value, Mapping) else list(enumerate(value))
        if all(isinstance(v, Mapping) and all(_scalar(x) for x in v.values()) for _, v in rows):
            columns = list(dict.fromkeys(c for _, v in rows for c in v))
            head = "<th></th>" + "".join(f"<th>{_label(c)}</th>" for c in columns)
            body = "".join(
                f"<tr><td>{_label(k)}</td>" + "".join(f"<td>{_text(v.get(c, ''))}</td>" for c in columns)
                + "</tr>"
                for k, v in rows[:max_rows]
            )
            more = f"<p>… {len(rows) - max_rows} more</p>" if len(rows) > max_rows else ""
            table = f'<div class="wide"><table><tr>{head}</tr>{body}</table></div>'
            parts.append(f"<h4>{_label(key)}</h4>{table}{more}")
        elif isinstance(value, Mapping):
            parts.append(f"<h4>{_label(key)}</h4>" + metrics_table(value, max_rows))
        else:  # a list mixing mappings and plain values
            parts.append(f"<h4>{_label(key)}</h4><p>{html.escape(str(value)[:500])}</p>")
    return "".join(parts)


def frame_table(df: pd.DataFrame, columns: Iterable[str] | None = None, max_rows: int = 60) -> str:
    """A DataFrame as an HTML table (selected columns, numbers formatted)."""
    if columns is not None:
        df = df[[c for c in columns if c in df.columns]]
    head = "".join(f"<th>{html.escape(str(c))}</th>" for c in df.columns)
    body = "".join(
        "<tr>" + "".join(f"<td>{fmt(v)}</td>" for v in row) + "</tr>"
        for row in df.head(max_rows).itertuples(index=False)
    )
    return f'<div class="wide"><table><tr>{head}</tr>{body}</table></div>'


def image_tag(image: np.ndarray, alt: str) -> str:
    """An image embedded as a base64 PNG (the page opens offline)."""
    ok, buf = cv2.imencode(".png", np.asarray(image))
    if not ok:
        raise ValueError(f"could not encode the image {alt!r}")
    data = base64.b64encode(buf.tobytes()).decode("ascii")
    return f'<img alt="{html.escape(alt)}" src="data:image/png;base64,{data}">'


def section(title: str, ran: str, body: str) -> str:
    return f'<section><h2>{html.escape(title)}</h2><p class="ran">{html.escape(ran)}</p>{body}</section>'


def page(title: str, sections: list[str]) -> str:
    toc = "".join(f"<li>{s.split('<h2>')[1].split('</h2>')[0]}</li>" for s in sections)
    return (
        f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{html.escape(title)}</title>"
        f"<style>{STYLE}</style></head><body><h1>{html.escape(title)}</h1><ol>{toc}</ol>"
        + "".join(sections)
        + "</body></html>"
    )
