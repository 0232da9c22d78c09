"""Small HTML building blocks of the report pages: tables, images, number formatting."""
from __future__ import annotations

import html
import os

import numpy as np


def table(rows: list[list], head: list[str]) -> str:
    h = ''.join(f'<th>{html.escape(str(c))}</th>' for c in head)
    b = ''.join('<tr>' + ''.join(f'<td>{html.escape(str(c))}</td>' for c in r) + '</tr>'
                for r in rows)
    return f'<table><tr>{h}</tr>{b}</table>'


def img(path: str, out: str) -> str:
    rel = os.path.relpath(path, out)
    return f'<img src="{html.escape(rel)}" alt="{html.escape(os.path.basename(path))}">'


def fmt(v, nd=3):
    return '–' if v is None or (isinstance(v, float) and not np.isfinite(v)) else (
        f'{v:.{nd}f}' if isinstance(v, float) else v)
