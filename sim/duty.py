"""Drive cycles: a distance-based duty (speed limits and grade along the track, stops with dwell
times, the train's weight between stops, reversals) or a measured speed trace (time-based).

A duty is data (``cases/duties/*.toml`` or ``*.csv``); ``load_duty`` turns it into ``DutyArrays``, the
flat arrays the compiled train control reads. Positions: ``x`` is the track position, ``s`` the
distance travelled along the path (it grows on every movement, also when the train reverses). Grade
signs are turned into the direction of travel, so the kernel only sees grades along ``s``.
Simplification: the train is a point mass for grades and speed limits (train length ignored).
"""
from __future__ import annotations

import csv
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import numpy as np

from sim.errors import CaseError

KIND_DISTANCE = 0
KIND_TRACE = 1

WAGON_TYPES = ("P4", "T4", "T2", "U4", "U2")
TRACE_DEFAULT_WAGON_TYPE = "T4"  # loaded four-axle freight: the usual hauled load of a shunter

_DUTY_KEYS = {"name", "title", "description", "source", "track", "start", "move"}
_TRACK_KEYS = {"grade", "speed_limit"}
_START_KEYS = {"position_m", "dwell_s", "hauled_t", "wagons", "wagon_type"}
_MOVE_KEYS = {"to_m", "max_speed_kmh", "hauled_t", "wagons", "wagon_type", "dwell_s", "note"}


class DutyArrays(NamedTuple):
    """Flat arrays for the compiled train control (SI units)."""
    kind: int
    start_dwell_s: float
    start_wagons: float
    move_s_end_m: np.ndarray     # path coordinate of each stop
    move_x_start_m: np.ndarray   # track position where each movement starts
    move_dir: np.ndarray         # +1 / -1
    move_cap_mps: np.ndarray     # speed cap of the movement (inf if none)
    move_dwell_s: np.ndarray
    move_wagon_kg: np.ndarray
    move_wagon_type: np.ndarray  # index into WAGON_TYPES
    move_wagons: np.ndarray
    lim_offset: np.ndarray       # speed-limit segments of move m: lim_offset[m] .. lim_offset[m+1]
    lim_s_m: np.ndarray          # path coordinate where the segment starts
    lim_v_mps: np.ndarray
    grd_offset: np.ndarray       # grade segments, same layout
    grd_s_m: np.ndarray
    grd_permille: np.ndarray     # in the direction of travel
    trace_t_s: np.ndarray
    trace_v_mps: np.ndarray
    trace_grade_permille: np.ndarray
    trace_wagon_kg: np.ndarray
    trace_wagon_type: int


@dataclass(frozen=True)
class Duty:
    name: str
    title: str
    path: Path
    arrays: DutyArrays

    @property
    def n_moves(self) -> int:
        return len(self.arrays.move_s_end_m)

    @property
    def length_m(self) -> float:
        a = self.arrays
        if a.kind == KIND_TRACE:
            return float(np.sum(0.5 * (a.trace_v_mps[1:] + a.trace_v_mps[:-1]) * np.diff(a.trace_t_s)))
        return float(a.move_s_end_m[-1]) if len(a.move_s_end_m) else 0.0


def _number(path, field, value, *, minimum=None, strict=False, integer=False):
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise CaseError(path, field, f"must be a finite number, got {value!r}")
    if integer and int(value) != value:
        raise CaseError(path, field, f"must be a whole number, got {value!r}")
    if minimum is not None and (value < minimum or (strict and value == minimum)):
        raise CaseError(path, field, f"must be {'>' if strict else '>='} {minimum}, got {value!r}")
    return float(value)


def _check_keys(path, where, table, allowed):
    if not isinstance(table, dict):
        raise CaseError(path, where, f"must be a table, got {table!r}")
    unknown = sorted(set(table) - allowed)
    if unknown:
        raise CaseError(path, f"{where}.{unknown[0]}" if where else unknown[0],
                        f"unknown key (allowed: {', '.join(sorted(allowed))})")


def _profile(path, field, pairs, *, minimum=None, strict=False):
    """A piecewise-constant profile [[x_m, value], ...] with increasing x."""
    if not isinstance(pairs, list) or not pairs:
        raise CaseError(path, field, f"must be a non-empty list of [x_m, value] pairs, got {pairs!r}")
    xs, vs = [], []
    for i, pair in enumerate(pairs):
        if not isinstance(pair, list) or len(pair) != 2:
            raise CaseError(path, f"{field}[{i}]", f"must be a pair [x_m, value], got {pair!r}")
        xs.append(_number(path, f"{field}[{i}][0]", pair[0]))
        vs.append(_number(path, f"{field}[{i}][1]", pair[1], minimum=minimum, strict=strict))
        if i and xs[-1] <= xs[-2]:
            raise CaseError(path, f"{field}[{i}][0]", f"positions must increase, got {xs[-1]!r} after {xs[-2]!r}")
    return np.array(xs), np.array(vs)


def _wagon_type(path, field, value):
    if value not in WAGON_TYPES:
        raise CaseError(path, field, f"must be one of {', '.join(WAGON_TYPES)}, got {value!r}")
    return WAGON_TYPES.index(value)


def _segments_along_path(xs, vs, x0, x1, s0):
    """Piecewise-constant profile (xs, vs) restricted to the movement x0 -> x1 starting at path s0.
    Returns segment starts in path coordinates and values (grade sign not yet applied)."""
    direction = 1.0 if x1 >= x0 else -1.0
    lo, hi = min(x0, x1), max(x0, x1)

    def value_at(x, moving_up):
        # value that applies just after x in the direction of travel
        if moving_up:
            i = np.searchsorted(xs, x, side="right") - 1
        else:
            i = np.searchsorted(xs, x, side="left") - 1
        return vs[max(i, 0)]

    inner = [x for x in xs if lo < x < hi]
    points = [x0] + (sorted(inner) if direction > 0 else sorted(inner, reverse=True))
    s_starts = [s0 + abs(x - x0) for x in points]
    values = [value_at(x, direction > 0) for x in points]
    return s_starts, values


def load_duty(path) -> Duty:
    path = Path(path)
    if not path.is_file():
        raise CaseError(path, "file", "does not exist")
    if path.suffix.lower() == ".csv":
        return _load_trace(path)
    try:
        data = tomllib.loads(path.read_text())
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise CaseError(path, "file", f"is not valid TOML ({exc})") from None
    _check_keys(path, "", data, _DUTY_KEYS)
    for key in ("name", "track", "start", "move"):
        if key not in data:
            raise CaseError(path, key, "is missing")
    track, start, moves = data["track"], data["start"], data["move"]
    _check_keys(path, "track", track, _TRACK_KEYS)
    _check_keys(path, "start", start, _START_KEYS)
    for key in ("grade", "speed_limit"):
        if key not in track:
            raise CaseError(path, f"track.{key}", "is missing")
    gx, gv = _profile(path, "track.grade", track["grade"])
    lx, lv = _profile(path, "track.speed_limit", track["speed_limit"], minimum=0.0, strict=True)
    lv = lv / 3.6
    x = _number(path, "start.position_m", start.get("position_m", 0.0))
    start_dwell = _number(path, "start.dwell_s", start.get("dwell_s", 0.0), minimum=0.0)
    start_wagons = _number(path, "start.wagons", start.get("wagons", 0), minimum=0.0, integer=True)
    if "wagon_type" in start:
        _wagon_type(path, "start.wagon_type", start["wagon_type"])
    if not isinstance(moves, list) or not moves:
        raise CaseError(path, "move", "must be a non-empty array of tables [[move]]")
    for name, xs in (("track.grade", gx), ("track.speed_limit", lx)):
        if x < xs[0]:
            raise CaseError(path, name, f"first position {xs[0]!r} m is after the start position {x!r} m")
    s = 0.0
    cols = {k: [] for k in ("s_end", "x0", "dir", "cap", "dwell", "wkg", "wtype", "nw")}
    lim_off, lim_s, lim_v, grd_off, grd_s, grd_v = [0], [], [], [0], [], []
    for i, mv in enumerate(moves):
        where = f"move[{i}]"
        _check_keys(path, where, mv, _MOVE_KEYS)
        if "to_m" not in mv:
            raise CaseError(path, f"{where}.to_m", "is missing")
        x1 = _number(path, f"{where}.to_m", mv["to_m"])
        if x1 == x:
            raise CaseError(path, f"{where}.to_m", f"equals the previous position {x!r} m (a move must move)")
        for name, xs in (("track.grade", gx), ("track.speed_limit", lx)):
            if x1 < xs[0]:
                raise CaseError(path, f"{where}.to_m", f"{x1!r} m lies before the first {name} position {xs[0]!r} m")
        cap = (_number(path, f"{where}.max_speed_kmh", mv["max_speed_kmh"], minimum=0.0, strict=True) / 3.6
               if "max_speed_kmh" in mv else math.inf)
        direction = 1.0 if x1 > x else -1.0
        ls, lvals = _segments_along_path(lx, lv, x, x1, s)
        gs, gvals = _segments_along_path(gx, gv, x, x1, s)
        lim_s += ls
        lim_v += lvals
        lim_off.append(len(lim_s))
        grd_s += gs
        grd_v += [direction * g for g in gvals]
        grd_off.append(len(grd_s))
        s += abs(x1 - x)
        cols["s_end"].append(s)
        cols["x0"].append(x)
        cols["dir"].append(direction)
        cols["cap"].append(cap)
        cols["dwell"].append(_number(path, f"{where}.dwell_s", mv.get("dwell_s", 0.0), minimum=0.0))
        cols["wkg"].append(1000.0 * _number(path, f"{where}.hauled_t", mv.get("hauled_t", 0.0), minimum=0.0))
        cols["wtype"].append(_wagon_type(path, f"{where}.wagon_type", mv.get("wagon_type", TRACE_DEFAULT_WAGON_TYPE)))
        nw = _number(path, f"{where}.wagons", mv.get("wagons", 0), minimum=0.0, integer=True)
        if cols["wkg"][-1] > 0 and nw == 0:
            raise CaseError(path, f"{where}.wagons", f"must be >= 1 when hauled_t > 0, got {mv.get('wagons', 0)!r}")
        cols["nw"].append(nw)
        x = x1
    f = lambda v: np.asarray(v, dtype=np.float64)  # noqa: E731
    empty = np.zeros(0)
    arrays = DutyArrays(
        kind=KIND_DISTANCE, start_dwell_s=start_dwell, start_wagons=start_wagons,
        move_s_end_m=f(cols["s_end"]), move_x_start_m=f(cols["x0"]), move_dir=f(cols["dir"]),
        move_cap_mps=f(cols["cap"]), move_dwell_s=f(cols["dwell"]), move_wagon_kg=f(cols["wkg"]),
        move_wagon_type=np.asarray(cols["wtype"], dtype=np.int64), move_wagons=f(cols["nw"]),
        lim_offset=np.asarray(lim_off, dtype=np.int64), lim_s_m=f(lim_s), lim_v_mps=f(lim_v),
        grd_offset=np.asarray(grd_off, dtype=np.int64), grd_s_m=f(grd_s), grd_permille=f(grd_v),
        trace_t_s=empty, trace_v_mps=empty, trace_grade_permille=empty, trace_wagon_kg=empty,
        trace_wagon_type=0)
    name = data["name"]
    if not isinstance(name, str) or not name:
        raise CaseError(path, "name", f"must be a non-empty string, got {name!r}")
    return Duty(name=name, title=str(data.get("title", name)), path=path, arrays=arrays)


def _load_trace(path: Path) -> Duty:
    """A measured speed trace: CSV with header time_s,speed_kmh[,grade_permille][,mass_t]."""
    with path.open(newline="") as fh:
        reader = csv.reader(fh)
        try:
            header = [h.strip() for h in next(reader)]
        except StopIteration:
            raise CaseError(path, "header", "file is empty") from None
        allowed = {"time_s", "speed_kmh", "grade_permille", "mass_t"}
        for h in header:
            if h not in allowed:
                raise CaseError(path, "header", f"unknown column {h!r} (allowed: {', '.join(sorted(allowed))})")
        for need in ("time_s", "speed_kmh"):
            if need not in header:
                raise CaseError(path, "header", f"column {need!r} is missing")
        rows = []
        for lineno, row in enumerate(reader, start=2):
            if not row:
                continue
            if len(row) != len(header):
                raise CaseError(path, f"line {lineno}", f"has {len(row)} values, header has {len(header)}")
            vals = []
            for h, cell in zip(header, row):
                try:
                    v = float(cell)
                except ValueError:
                    raise CaseError(path, f"line {lineno}.{h}", f"is not a number: {cell!r}") from None
                if not math.isfinite(v):
                    raise CaseError(path, f"line {lineno}.{h}", f"is not finite: {cell!r}")
                vals.append(v)
            rows.append(vals)
    if len(rows) < 2:
        raise CaseError(path, "rows", f"need at least 2 samples, got {len(rows)}")
    table = np.array(rows)
    col = {h: table[:, i] for i, h in enumerate(header)}
    t = col["time_s"]
    if np.any(np.diff(t) <= 0):
        i = int(np.argmax(np.diff(t) <= 0)) + 3
        raise CaseError(path, f"line {i}.time_s", f"time must increase, got {t[i - 2]!r}")
    if t[0] != 0.0:
        raise CaseError(path, "line 2.time_s", f"the trace must start at 0 s, got {t[0]!r}")
    v = col["speed_kmh"]
    if np.any(v < 0):
        i = int(np.argmax(v < 0)) + 2
        raise CaseError(path, f"line {i}.speed_kmh", f"must be >= 0, got {v[i - 2]!r}")
    mass = col.get("mass_t", np.zeros_like(t))
    if np.any(mass < 0):
        i = int(np.argmax(mass < 0)) + 2
        raise CaseError(path, f"line {i}.mass_t", f"must be >= 0, got {mass[i - 2]!r}")
    empty = np.zeros(0)
    arrays = DutyArrays(
        kind=KIND_TRACE, start_dwell_s=0.0, start_wagons=0.0,
        move_s_end_m=empty, move_x_start_m=empty, move_dir=empty, move_cap_mps=empty, move_dwell_s=empty,
        move_wagon_kg=empty, move_wagon_type=np.zeros(0, dtype=np.int64), move_wagons=empty,
        lim_offset=np.zeros(1, dtype=np.int64), lim_s_m=empty, lim_v_mps=empty,
        grd_offset=np.zeros(1, dtype=np.int64), grd_s_m=empty, grd_permille=empty,
        trace_t_s=t.astype(np.float64), trace_v_mps=(v / 3.6).astype(np.float64),
        trace_grade_permille=col.get("grade_permille", np.zeros_like(t)).astype(np.float64),
        trace_wagon_kg=(1000.0 * mass).astype(np.float64),
        trace_wagon_type=WAGON_TYPES.index(TRACE_DEFAULT_WAGON_TYPE))
    return Duty(name=path.stem, title=f"measured trace {path.name}", path=path, arrays=arrays)
