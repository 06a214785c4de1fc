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

from auvform.messages import (
    CONTROLLER_DTYPE,
    CURRENT_DTYPE,
    LINK_DTYPE,
    MODEM_EVENT_DTYPE,
    NAVIGATION_DTYPE,
    RANGE_DTYPE,
    TRUTH_DTYPE,
    ControllerMode,
    DropReason,
    FixKind,
    ModemEventKind,
)

# Fields written as strings (their integer codes mapped to names), per dtype.
_STRING_FIELDS: dict[np.dtype, dict[str, Mapping[int, str]]] = {
    TRUTH_DTYPE: {},
    CONTROLLER_DTYPE: {"mode": ControllerMode.labels()},
    MODEM_EVENT_DTYPE: {"kind": ModemEventKind.labels(), "reason": DropReason.labels()},
    LINK_DTYPE: {"reason": DropReason.labels()},
    NAVIGATION_DTYPE: {"fix": FixKind.labels()},
    RANGE_DTYPE: {},
    CURRENT_DTYPE: {},
}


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
    """Encodes rows of one telemetry dtype (TRUTH_DTYPE, CONTROLLER_DTYPE or MODEM_EVENT_DTYPE) as JSON."""

    def __init__(self, dtype: np.dtype) -> None:
        self.dtype = dtype
        self.names: tuple[str, ...] = dtype.names or ()
        self._strings = _STRING_FIELDS[dtype]
        self._float_names = [n for n in self.names if dtype[n].kind == "f"]
        parts = []
        for name in self.names:
            if name in self._strings:
                parts.append(f'"{name}":"%s"')
            elif dtype[name].kind == "f":
                parts.append(f'"{name}":%r')
            else:
                parts.append(f'"{name}":%d')
        self._template = "{" + ",".join(parts) + "}"
        self._convert: list[tuple[int, Mapping[int, str]]] = [
            (self.names.index(n), names) for n, names in self._strings.items()]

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


TRUTH_ENCODER = RowEncoder(TRUTH_DTYPE)
CONTROLLER_ENCODER = RowEncoder(CONTROLLER_DTYPE)
MODEM_ENCODER = RowEncoder(MODEM_EVENT_DTYPE)
LINK_ENCODER = RowEncoder(LINK_DTYPE)
NAVIGATION_ENCODER = RowEncoder(NAVIGATION_DTYPE)
RANGE_ENCODER = RowEncoder(RANGE_DTYPE)
CURRENT_ENCODER = RowEncoder(CURRENT_DTYPE)
