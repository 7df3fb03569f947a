"""Writing outputs (plans, study summaries, per-day records): values made fit for strict JSON, and the studies' one
number formatter and text-table layout."""
from __future__ import annotations

import math
from datetime import date, datetime
from pathlib import PurePath

import numpy as np
import pandas as pd

from .errors import InputError, InputTypeError


def json_ready(obj, *, strict: bool = False):
    """``obj`` as strict-JSON values: the one converter of every file the package writes.

    numpy scalars and arrays become Python numbers and lists; non-finite floats (NaN, inf), ``None``,
    ``pd.NA`` and ``NaT`` become ``null``; timestamps, datetimes and dates ISO text; a ``Timedelta`` its
    seconds; paths text; mappings and Series dicts with text keys; a DataFrame a dict of row dicts keyed by
    its index (as text); lists, tuples and sets lists. Anything else becomes its text, or with ``strict``
    (a record that must read back as it was written) is refused with a ``TypeError``.
    """
    if obj is None or isinstance(obj, (bool, str)):
        return obj
    if isinstance(obj, np.bool_):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        v = float(obj)
        return v if math.isfinite(v) else None
    if obj is pd.NaT or obj is pd.NA:
        return None
    if isinstance(obj, (pd.Timestamp, datetime, date)):
        return obj.isoformat()
    if isinstance(obj, pd.Timedelta):
        return obj.total_seconds()
    if isinstance(obj, PurePath):
        return str(obj)
    if isinstance(obj, pd.DataFrame):
        return {str(i): json_ready(r.to_dict(), strict=strict) for i, r in obj.iterrows()}
    if isinstance(obj, (dict, pd.Series)):
        return {str(k): json_ready(v, strict=strict) for k, v in obj.items()}
    if isinstance(obj, np.ndarray):
        return [json_ready(v, strict=strict) for v in obj.tolist()]
    if isinstance(obj, (list, tuple, set, frozenset)):
        return [json_ready(v, strict=strict) for v in obj]
    if strict:
        raise InputTypeError(f"cannot store a {type(obj).__name__} in a JSON record: {obj!r:.80}")
    return str(obj)


def number(value, spec: str = ".4g", missing: str = "n/a") -> str:
    """``value`` formatted with ``spec`` (:func:`format`), or ``missing`` for None and a non-finite float: the one
    number formatter of the studies' tables."""
    if value is None or (isinstance(value, (float, np.floating)) and not math.isfinite(value)):
        return missing
    return format(value, spec)


def text_table(columns, rows, *, indent: str = "", rule: str | None = None) -> list[str]:
    """A fixed-width text table, the one layout of the studies' printed tables: a header line, an optional rule,
    then one line per row.

    Parameters
    ----------
    columns : sequence of (str, str)
        Each column's title and its alignment and width as a format spec (``"<13"``, ``">7"``).
    rows : iterable of sequences
        The cells, one per column: strings as they are (format numbers with :func:`number`), anything else
        through :class:`str`.
    indent : str
        Put before every line.
    rule : str, optional
        A character to draw a rule of the table's width with, under the header.
    """
    specs = [spec for _, spec in columns]

    def line(cells) -> str:
        if len(cells) != len(specs):
            raise InputError(f"text_table: a row of {len(cells)} cells for {len(specs)} columns")
        return indent + "".join(f"{c if isinstance(c, str) else str(c):{s}}" for c, s in zip(cells, specs))

    head = line([title for title, _ in columns])
    out = [head]
    if rule:
        out.append(indent + rule * (len(head) - len(indent)))
    return out + [line(list(r)) for r in rows]
