"""Flight logs as JSON Lines: one JSON object per line, flushed as it is written.

A log starts with a ``header`` record (``format``, ``version`` and whatever describes the
run: seed, vehicle, scene, task) and continues with records of any ``type``; every record but
the header has a time ``t`` (s). The demo writes ``sample`` (vehicle state, command sent,
pilot stick, assistant state), ``event``, ``change_point``, ``suggestion``, ``completion``
and ``metrics`` records. Arrays become nested lists rounded to ``decimals``; NaN and
infinities become ``null``. Each line is flushed on write, so a crash loses at most the line
being written and a live log can be tailed.

When the optional ``mcap`` package is installed, :class:`FlightLogWriter` can also write an
MCAP file (JSON-encoded channels, one per record type, JSON Schemas left open) that opens in
Foxglove; without it ``mcap_path`` raises ``ValueError`` saying so.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import IO, Any

import numpy as np

__all__ = ["LOG_FORMAT", "LOG_VERSION", "FlightLogWriter", "read_flightlog", "to_json_value",
           "have_mcap"]

LOG_FORMAT = "autocomplete3d.flightlog"
LOG_VERSION = 1


def have_mcap() -> bool:
    """Whether the optional ``mcap`` package is importable."""
    try:
        import mcap.writer  # noqa: F401
    except ImportError:
        return False
    return True


def to_json_value(value: Any, decimals: int = 4) -> Any:
    """``value`` with arrays as lists, floats rounded, NaN/inf as None, enums as values."""
    if isinstance(value, dict):
        return {str(k): to_json_value(v, decimals) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [to_json_value(v, decimals) for v in value]
    if isinstance(value, np.ndarray):
        return to_json_value(value.tolist(), decimals)
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        v = float(value)
        return round(v, decimals) if math.isfinite(v) else None
    if value is None or isinstance(value, str):
        return value
    if hasattr(value, "value"):  # Enum
        return to_json_value(value.value, decimals)
    raise ValueError(f"cannot write a {type(value).__name__} to a flight log: {value!r}")


class FlightLogWriter:
    """Write a JSON Lines flight log (and optionally an MCAP twin).

    Parameters
    ----------
    path : the ``.jsonl`` file (parent directories are created).
    header : what describes the run; written first with ``format`` and ``version``.
    mcap_path : also write this MCAP file (needs the ``mcap`` package).
    decimals : rounding of floats.
    """

    def __init__(self, path: str | Path, header: dict[str, Any] | None = None, *,
                 mcap_path: str | Path | None = None, decimals: int = 4) -> None:
        self.path = Path(path)
        self.decimals = int(decimals)
        self.records = 0
        self._mcap = None
        self._channels: dict[str, int] = {}
        if mcap_path is not None and not have_mcap():
            raise ValueError("MCAP output needs the 'mcap' package: pip install mcap")
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._file: IO[str] | None = self.path.open("w", encoding="utf-8")
        if mcap_path is not None:
            from mcap.writer import Writer

            self.mcap_path = Path(mcap_path)
            self.mcap_path.parent.mkdir(parents=True, exist_ok=True)
            self._mcap_file = self.mcap_path.open("wb")
            self._mcap = Writer(self._mcap_file)
            self._mcap.start(profile="", library="autocomplete3d")
        body = {"format": LOG_FORMAT, "version": LOG_VERSION}
        body.update(header or {})
        self.write("header", body)

    def write(self, kind: str, record: dict[str, Any]) -> None:
        """Append one record of type ``kind`` and flush it."""
        if self._file is None:
            raise ValueError(f"the flight log {str(self.path)!r} is closed")
        if not isinstance(kind, str) or not kind:
            raise ValueError(f"record type must be a non-empty string, got {kind!r}")
        rec = {"type": kind}
        rec.update(to_json_value(record, self.decimals))
        line = json.dumps(rec, separators=(",", ":"), allow_nan=False)
        self._file.write(line + "\n")
        self._file.flush()
        self.records += 1
        if self._mcap is not None:
            self._write_mcap(kind, rec, line)

    def _write_mcap(self, kind: str, rec: dict[str, Any], line: str) -> None:
        ch = self._channels.get(kind)
        if ch is None:
            schema = self._mcap.register_schema(
                name=f"autocomplete3d.{kind}", encoding="jsonschema",
                data=json.dumps({"type": "object"}).encode())
            ch = self._mcap.register_channel(topic=f"/{kind}", message_encoding="json",
                                             schema_id=schema)
            self._channels[kind] = ch
        t = rec.get("t")
        stamp = int(round(float(t) * 1e9)) if isinstance(t, (int, float)) and t >= 0 else 0
        self._mcap.add_message(channel_id=ch, log_time=stamp, publish_time=stamp,
                               data=line.encode(), sequence=self.records)

    def close(self) -> None:
        """Close the files (idempotent)."""
        if self._file is not None:
            self._file.close()
            self._file = None
        if self._mcap is not None:
            self._mcap.finish()
            self._mcap_file.close()
            self._mcap = None

    def __enter__(self) -> FlightLogWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def read_flightlog(path: str | Path) -> list[dict[str, Any]]:
    """The records of a JSON Lines flight log; raises ``ValueError`` naming a bad line or a
    missing/foreign header."""
    records = []
    with Path(path).open(encoding="utf-8") as f:
        for i, line in enumerate(f, start=1):
            if not line.strip():
                continue
            try:
                records.append(json.loads(line))
            except json.JSONDecodeError as exc:
                raise ValueError(f"{path}: line {i} is not JSON: {exc}") from None
    if not records or records[0].get("type") != "header":
        raise ValueError(f"{path}: the first record is not a header")
    head = records[0]
    if head.get("format") != LOG_FORMAT or head.get("version") != LOG_VERSION:
        raise ValueError(f"{path}: format {head.get('format')!r} version {head.get('version')!r}; "
                         f"expected {LOG_FORMAT!r} version {LOG_VERSION}")
    return records
