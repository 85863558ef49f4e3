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


def flatten(metrics: Mapping, prefix: str = "", max_list: int = 12) -> list[tuple[str, object]]:
    """Nested metrics as ``(dotted.key, value)`` rows; long lists are shortened."""
    rows: list[tuple[str, object]] = []
    for key, value in metrics.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            rows.extend(flatten(value, f"{name}.", max_list))
        elif isinstance(value, list | tuple):
            if value and all(isinstance(v, Mapping) for v in value):
                for i, v in enumerate(value[:max_list]):
                    rows.extend(flatten(v, f"{name}[{i}].", max_list))
                if len(value) > max_list:
                    rows.append((f"{name}", f"… {len(value) - max_list} more"))
            else:
                shown = ", ".join(fmt(v) for v in value[:max_list])
                rows.append((name, shown + (f", … ({len(value)} in all)" if len(value) > max_list else "")))
        else:
            rows.append((name, value))
    return rows


def metrics_table(metrics: Mapping, max_rows: int = 400) -> str:
    """All numbers of a metrics dict, one row per key."""
    rows = flatten(metrics)[:max_rows]
    body = "".join(
        f"<tr><td>{html.escape(k)}</td><td>{v if isinstance(v, str) and v.startswith('…') else fmt(v)}"
        "</td></tr>"
        for k, v in rows
    )
    return f"<table><tr><th>metric</th><th>value</th></tr>{body}</table>"


def frame_table(df: pd.DataFrame, columns: Iterable[str] | None = None, max_rows: int = 60) -> str:
    """A DataFrame as an HTML table (selected columns, numbers formatted)."""
    if columns is not None:
        df = df[[c for c in columns if c in df.columns]]
    head = "".join(f"<th>{html.escape(str(c))}</th>" for c in df.columns)
    body = "".join(
        "<tr>" + "".join(f"<td>{fmt(v)}</td>" for v in row) + "</tr>"
        for row in df.head(max_rows).itertuples(index=False)
    )
    return f"<table><tr>{head}</tr>{body}</table>"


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
