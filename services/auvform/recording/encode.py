"""Telemetry rows to JSON messages, fast enough for every control tick of every vehicle.

Each row becomes one JSON object whose keys follow the dtype's field order. The common case (all
floats finite) fills a precompiled `%`-template, which is about 1.5x faster than `json.dumps` of a
dict; `%r` of a float is its shortest round-trip repr, so values are recorded losslessly. Rows with a
non-finite value (e.g. the latency of a transmission) take the `json.dumps` path with null in place
of NaN/inf (JSON has no NaN).
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from auvform.messages import (
    CONTROLLER_DTYPE,
    MODEM_EVENT_DTYPE,
    TRUTH_DTYPE,
    ControllerMode,
    DropReason,
    ModemEventKind,
)

# Fields written as strings (their integer codes mapped to names), per dtype.
_STRING_FIELDS: dict[np.dtype, dict[str, Mapping[int, str]]] = {
    TRUTH_DTYPE: {},
    CONTROLLER_DTYPE: {"mode": ControllerMode.NAMES},
    MODEM_EVENT_DTYPE: {"kind": ModemEventKind.NAMES, "reason": DropReason.NAMES},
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
    """Compact strict JSON of `value`, which the caller guarantees holds only finite floats (faster)."""
    return json.dumps(value, separators=(",", ":"), allow_nan=False).encode()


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
        finite = np.ones(len(rows), dtype=bool)
        for name in self._float_names:
            finite &= np.isfinite(rows[name])
        out: list[bytes] = []
        template = self._template
        for values, ok in zip(rows.tolist(), finite.tolist(), strict=True):
            if self._convert:
                values = list(values)
                for index, names in self._convert:
                    values[index] = names.get(values[index], f"unknown_{values[index]}")
            if ok:
                out.append((template % tuple(values)).encode())
            else:
                clean = [None if isinstance(v, float) and not math.isfinite(v) else v for v in values]
                obj = dict(zip(self.names, clean, strict=True))
                out.append(json.dumps(obj, separators=(",", ":")).encode())
        return out


TRUTH_ENCODER = RowEncoder(TRUTH_DTYPE)
CONTROLLER_ENCODER = RowEncoder(CONTROLLER_DTYPE)
MODEM_ENCODER = RowEncoder(MODEM_EVENT_DTYPE)
