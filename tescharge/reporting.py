"""Writing outputs (plans, study summaries): values made fit for strict JSON."""
from __future__ import annotations

import math

import numpy as np
import pandas as pd


def json_ready(obj):
    """``obj`` as plain JSON values: frames and series as dicts, numpy scalars as Python ones,
    non-finite floats as null, timestamps as ISO text."""
    if isinstance(obj, pd.DataFrame):
        return {str(i): json_ready(r.to_dict()) for i, r in obj.iterrows()}
    if isinstance(obj, pd.Series):
        return {str(k): json_ready(v) for k, v in obj.items()}
    if isinstance(obj, dict):
        return {str(k): json_ready(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_ready(v) for v in obj]
    if isinstance(obj, (np.floating, float)):
        return None if not math.isfinite(float(obj)) else float(obj)
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, (np.bool_,)):
        return bool(obj)
    if isinstance(obj, (pd.Timestamp,)):
        return obj.isoformat()
    return obj if isinstance(obj, (int, str, bool, type(None))) else str(obj)
