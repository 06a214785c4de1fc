"""Telemetry rows to JSON messages, fast enough for every control tick of every vehicle.

Each row becomes one JSON object whose keys follow the dtype's field order, written by orjson: floats
in their shortest round-trip form (values are recorded losslessly), NaN/inf as null (JSON has no
NaN), several times faster than the standard library on this hot path.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from typing import Any

import numpy as np
import orjson

from auvform.messages import BatchKind


def json_compatible(value: Any) -> Any:
    """`value` with NaN/inf floats replaced by None (recursively), ready for strict JSON."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, Mapping):
        return {str(k): json_compatible(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [json_compatible(v) for v in value]
    if isinstance(value, np.generic):
        return json_compatible(value.item())
    if isinstance(value, np.ndarray):
        return json_compatible(value.tolist())
    return value


def dumps(value: Any) -> bytes:
    """Compact strict JSON of `value` (NaN/inf as null)."""
    return json.dumps(json_compatible(value), separators=(",", ":"), allow_nan=False).encode()


def dumps_finite(value: Any) -> bytes:
    """Compact JSON of `value`, already made of dicts, lists, strings and finite numbers (orjson: the
    display topics write several such messages per vehicle and second of simulation)."""
    return orjson.dumps(value)


class RowEncoder:
    """Encodes rows of one kind of telemetry as JSON, its coded columns by their labels."""

    def __init__(self, kind: BatchKind) -> None:
        self.dtype = kind.dtype
        self.names: tuple[str, ...] = kind.dtype.names or ()
        self._convert: list[tuple[int, Mapping[int, str]]] = [
            (self.names.index(n), labels) for n, labels in kind.column_labels().items()]

    def encode(self, rows: np.ndarray) -> list[bytes]:
        """One JSON message per row."""
        if rows.dtype != self.dtype:
            raise ValueError(f"rows have dtype {rows.dtype}, expected {self.dtype}")
        names = self.names
        convert = self._convert
        out: list[bytes] = []
        for values in rows.tolist():
            if convert:
                values = list(values)
                for index, table in convert:  # a code without a label is written as the number
                    values[index] = table.get(values[index], values[index])
            # orjson writes floats in their shortest round-trip form and NaN/inf as null.
            out.append(orjson.dumps(dict(zip(names, values, strict=True))))
        return out


ENCODERS: dict[BatchKind, RowEncoder] = {kind: RowEncoder(kind) for kind in BatchKind}
"""The encoder of each kind of telemetry."""
