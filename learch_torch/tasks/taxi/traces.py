"""GPS traces of drivers: GPX files or CSV files with ``time, lat, lon`` columns (WGS84 degrees).

- GPX: every ``<trkseg>`` of every ``<trk>`` is one trace (its ``<trkpt lat= lon=>`` points, in time order
  where each point has a ``<time>``); the driver is 0, or the integer of the track's ``<type>`` element.
- CSV: a header row naming ``time``, ``lat`` (or ``latitude``) and ``lon`` (``lng``, ``longitude``), and
  optionally ``driver`` (an integer) and ``trip`` (rows of one trip share it); without ``trip`` the whole file
  is one trace per driver. ``time`` is seconds or an ISO 8601 date-time (UTC unless it names a zone); rows
  are sorted by it.

Each reader refusal is one line naming the file and the line or point.
"""

from __future__ import annotations

import csv
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

from learch_torch.io.notes import note

TRACE_SUFFIXES = (".gpx", ".csv")
LAT_NAMES, LON_NAMES = ("lat", "latitude"), ("lon", "lng", "long", "longitude")


@dataclass(frozen=True)
class Trace:
    """One driver's GPS fixes in time order: ``lat``, ``lon`` (T,) degrees; ``source`` names file and part."""

    driver: int
    lat: np.ndarray
    lon: np.ndarray
    source: str


def _seconds(text: str, where: str) -> float:
    """Seconds of a time written as a number or an ISO 8601 date-time (without a zone: UTC)."""
    try:
        value = float(text)
    except ValueError:
        try:
            stamp = datetime.fromisoformat(text.strip().replace("Z", "+00:00"))
        except ValueError:
            raise ValueError(f"{where}: time {text!r} is neither seconds nor an ISO 8601 date-time") from None
        value = (stamp if stamp.tzinfo else stamp.replace(tzinfo=timezone.utc)).timestamp()
    if not np.isfinite(value):
        raise ValueError(f"{where}: time {text!r} is not a finite number of seconds")
    return value


def _check_degrees(lat: float, lon: float, where: str) -> None:
    if not (np.isfinite(lat) and np.isfinite(lon) and -90 <= lat <= 90 and -180 <= lon <= 180):
        raise ValueError(
            f"{where}: lat {lat}, lon {lon} are not WGS84 degrees (lat in [-90, 90], lon in [-180, 180])"
        )


def _local(tag: str) -> str:
    return tag.rsplit("}", 1)[-1]


def read_gpx(path: str | Path) -> list[Trace]:
    """Every track segment of a GPX file as a trace."""
    path = Path(path)
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as err:
        raise ValueError(f"{path}: not a GPX (XML) file ({err})") from None
    out = []
    for t, trk in enumerate(e for e in root.iter() if _local(e.tag) == "trk"):
        kind = next((c.text for c in trk if _local(c.tag) == "type"), None)
        driver = int(kind) if kind and kind.strip().isdigit() else 0
        for s, seg in enumerate(e for e in trk if _local(e.tag) == "trkseg"):
            pts, times = [], []
            for k, pt in enumerate(e for e in seg if _local(e.tag) == "trkpt"):
                where = f"{path}: track {t} segment {s} point {k}"
                try:
                    lat, lon = float(pt.attrib["lat"]), float(pt.attrib["lon"])
                except (KeyError, ValueError):
                    raise ValueError(f"{where}: a trkpt needs numeric lat and lon attributes") from None
                _check_degrees(lat, lon, where)
                stamp = next((c.text for c in pt if _local(c.tag) == "time"), None)
                times.append(_seconds(stamp, where) if stamp else None)
                pts.append((lat, lon))
            if pts:
                arr = np.asarray(pts)
                timed = sum(x is not None for x in times)
                if timed == len(times):
                    arr = arr[np.argsort(np.asarray(times, dtype=np.float64), kind="stable")]
                elif timed:
                    note(
                        f"{path}: track {t} segment {s}: {len(times) - timed} of {len(times)} points have no <time>: kept in file order"
                    )
                out.append(Trace(driver, arr[:, 0], arr[:, 1], f"{path.name} track {t} segment {s}"))
    if not out:
        raise ValueError(f"{path}: no track point (<trk><trkseg><trkpt lat= lon=>) in this GPX file")
    return out


def _column(header: list[str], names: tuple[str, ...], path: Path, required: bool = True) -> int | None:
    lower = [h.strip().lower() for h in header]
    for name in names:
        if name in lower:
            return lower.index(name)
    if required:
        raise ValueError(f"{path}: the header row needs a {names[0]!r} column (has {header})")
    return None


def read_csv(path: str | Path) -> list[Trace]:
    """The traces of a CSV file (one per driver and trip)."""
    path = Path(path)
    try:
        with path.open(newline="", encoding="utf-8-sig") as f:  # utf-8-sig: a spreadsheet's byte-order mark
            rows = list(csv.reader(f))
    except UnicodeDecodeError as err:
        raise ValueError(
            f"{path}: not UTF-8 text ({err.reason} at byte {err.start}); save it as UTF-8 CSV"
        ) from None
    if len(rows) < 2:
        raise ValueError(
            f"{path}: expected a header row (time, lat, lon[, driver, trip]) and at least one fix"
        )
    header = rows[0]
    cols = [
        _column(header, ("time",), path),
        _column(header, LAT_NAMES, path),
        _column(header, LON_NAMES, path),
    ]
    driver_col = _column(header, ("driver",), path, required=False)
    trip_col = _column(header, ("trip",), path, required=False)
    groups: dict[tuple[int, str], list[tuple[float, float, float]]] = {}
    for n, row in enumerate(rows[1:], start=2):
        if not row or all(not c.strip() for c in row):
            continue
        where = f"{path}: line {n}"
        try:
            t, lat, lon = (row[c] for c in cols if c is not None)
            fix = (_seconds(t, where), float(lat), float(lon))
            driver = int(row[driver_col]) if driver_col is not None else 0
        except (IndexError, ValueError) as err:
            raise ValueError(f"{where}: expected {','.join(header)} ({err})") from None
        _check_degrees(fix[1], fix[2], where)
        trip = row[trip_col].strip() if trip_col is not None else ""
        groups.setdefault((driver, trip), []).append(fix)
    out = []
    for (driver, trip), fixes in groups.items():
        arr = np.asarray(sorted(fixes, key=lambda x: x[0]))
        name = (
            f"{path.name}"
            + (f" trip {trip}" if trip else "")
            + (f" driver {driver}" if driver_col is not None else "")
        )
        out.append(Trace(driver, arr[:, 1], arr[:, 2], name))
    return out


def read_traces(folder: str | Path) -> list[Trace]:
    """Every trace of the ``.gpx`` and ``.csv`` files of ``folder`` (sorted by file name)."""
    folder = Path(folder)
    files = (
        sorted(p for p in folder.iterdir() if p.suffix.lower() in TRACE_SUFFIXES) if folder.is_dir() else []
    )
    if not files:
        raise FileNotFoundError(f"{folder} holds no .gpx or .csv trace files")
    return [t for p in files for t in (read_gpx(p) if p.suffix.lower() == ".gpx" else read_csv(p))]
