"""Strict JSON output (non-finite floats become null)."""

import json
import math


def clean_json(obj):
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: clean_json(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [clean_json(v) for v in obj]
    return obj


def dumps(obj, **kw):
    return json.dumps(clean_json(obj), allow_nan=False, **kw)
