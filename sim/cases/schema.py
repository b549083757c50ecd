"""The case-file schema machinery: declarative tables of typed, range-checked fields.

A table is declared once as a list of fields, each with its key, unit, allowed range and default
(``sim.cases.vehicles`` declares the vehicle files, ``sim.cases.engines`` the engine files, ``sim.cases.duties``
the duty files); ``Table.read`` checks a parsed TOML table against it and returns a plain dict of the values
in the file's units.
Every check that fails raises one ``CaseError`` naming the file, the dotted field (list items as
``move[3].dwell_s`` or ``track.grade[2][0]``) and the offending value. Unknown keys are errors (with
the nearest known key suggested), so a typo cannot pass silently; so are numbers given as strings,
booleans given as numbers and floats given where the field counts something (``wagons = 6.0``).

Ranges are written as intervals: ``"(0, inf)"`` positive, ``"[0, inf)"`` non-negative, ``"(0, 1]"``
an efficiency, ``"[0, 1]"`` a state of charge. The checks that relate fields to each other (a SOC
window, a mass below another) stay in the loaders, next to the model they protect; ``below``, ``at_most``
and ``at_least`` word their messages.

File reading: ``read_toml`` and ``read_text_lines`` turn every way a file can fail to be read (missing,
a folder, unreadable, not UTF-8, empty, not TOML) into a ``CaseError`` on the ``file`` field;
``referenced_file`` resolves a file named inside another relative to it and reports a missing one on
the referring field.
"""
from __future__ import annotations

import csv
import difflib
import errno
import io
import math
import os
import re
import stat
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from sim.cases.errors import CaseError

REQUIRED = object()   # default of a field that must be given
ABSENT = None         # default of an optional field without a value (the loader decides)
DEFAULTS = "defaults"  # default of an optional table: read as an empty table, every field at its default


def show(value, limit=70):
    """The value as the message quotes it: repr, shortened to keep the message on one line."""
    if isinstance(value, np.generic):  # a numpy scalar reads as the number it is
        value = value.item()
    r = repr(value)
    return r if len(r) <= limit else r[:limit - 4] + " ..."


def _is_number(v):
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _is_finite_number(v):
    """A TOML integer or float that is finite as a float (TOML integers may be too large for one)."""
    if not _is_number(v):
        return False
    try:
        return math.isfinite(float(v))
    except OverflowError:
        return False


_NUMBER = re.compile(r"[+-]?([0-9]+\.?[0-9]*|\.[0-9]+)([eE][+-]?[0-9]+)?|[+-]?(nan|inf|infinity)", re.IGNORECASE)


def parse_number(cell: str) -> float:
    """A CSV cell as a number: decimal or exponent notation, ``nan`` or ``inf``, blanks around allowed.
    Stricter than ``float`` (which also takes ``1_000`` and non-ASCII digits). ValueError otherwise."""
    text = cell.strip()
    if not _NUMBER.fullmatch(text):
        raise ValueError(cell)
    return float(text)


class Interval:
    """A closed, open or half-open interval written as text, e.g. ``"(0, 1]"``."""

    def __init__(self, text):
        text = text.replace(" ", "")
        self.text = text.replace(",", ", ")
        self.lo_closed, self.hi_closed = text[0] == "[", text[-1] == "]"
        lo, hi = text[1:-1].split(",")
        self.lo, self.hi = float(lo), float(hi)

    def __contains__(self, v):
        return ((v > self.lo or (self.lo_closed and v == self.lo))
                and (v < self.hi or (self.hi_closed and v == self.hi)))

    def describe(self, unit=""):
        u = f" {unit}" if unit else ""
        if math.isinf(self.hi):
            return f"{'>=' if self.lo_closed else '>'} {self.lo:g}{u}"
        if math.isinf(self.lo):
            return f"{'<=' if self.hi_closed else '<'} {self.hi:g}{u}"
        return f"in {self.text}{u}"


ANY = "(-inf, inf)"
POSITIVE = "(0, inf)"
NONNEGATIVE = "[0, inf)"
EFFICIENCY = "(0, 1]"
FRACTION = "[0, 1]"


@dataclass(frozen=True)
class Num:
    """A finite number (TOML integer or float) in a range; read as a float in the file's unit."""
    key: str
    unit: str = ""
    range: str = ANY
    default: object = REQUIRED
    why: str = ""          # where a range is not obvious from the physics: the reason for it

    def read(self, path, where, v):
        if not _is_finite_number(v):
            raise CaseError(path, where, f"must be a finite number{f' [{self.unit}]' if self.unit else ''}, "
                                         f"got {show(v)}")
        rng = Interval(self.range)
        if v not in rng:
            raise CaseError(path, where, f"must be {rng.describe(self.unit)}{f' ({self.why})' if self.why else ''}, "
                                         f"got {show(v)}")
        return float(v)


@dataclass(frozen=True)
class Int:
    """A count: a TOML integer (no decimal point) in a range."""
    key: str
    range: str = "[1, 100000]"   # a count beyond 100000 is a slip (and too large for some float arithmetic)
    default: object = REQUIRED

    def read(self, path, where, v):
        if not isinstance(v, int) or isinstance(v, bool):
            raise CaseError(path, where, f"must be a whole number written without a decimal point, got {show(v)}")
        rng = Interval(self.range)
        if v not in rng:
            raise CaseError(path, where, f"must be {rng.describe()}, got {show(v)}")
        return v


# Text limits. A name goes into messages, reports and file names: one line of printable characters, at most
# NAME_LENGTH of them (longer names are descriptions; 100 keeps a file name made of three of them under the
# 255 bytes a file system allows). A file reference is a path: no control character (a NUL byte cannot be
# passed to the OS at all) and at most PATH_LENGTH characters (Linux's PATH_MAX is 4096). Free text
# (descriptions, sources, notes) may hold any character (it is only quoted), up to TEXT_LENGTH of them.
NAME_LENGTH = 100
PATH_LENGTH = 1024
TEXT_LENGTH = 20000
NAME, PATH, FREE = "name", "path", "free"
_CONTROL = re.compile(r"[\x00-\x1f\x7f]")


def text_problem(kind, v):
    """What is wrong with the string ``v`` as a text of ``kind`` (NAME, PATH or FREE), or None."""
    limit = {NAME: NAME_LENGTH, PATH: PATH_LENGTH, FREE: TEXT_LENGTH}[kind]
    if len(v) > limit:
        return f"must be at most {limit} characters, got {len(v)}"
    bad = _CONTROL.search(v) if kind != FREE else None
    if bad:
        return f"must not hold the control character {bad.group()!r} (at {bad.start()})"
    return None


@dataclass(frozen=True)
class Text:
    """A string (``nonempty``: with at least one non-blank character) of a ``kind`` (``text_problem``): a
    name, a path or free text."""
    key: str
    default: object = REQUIRED
    nonempty: bool = False
    kind: str = FREE

    def read(self, path, where, v):
        if not isinstance(v, str):
            raise CaseError(path, where, f"must be a string, got {show(v)}")
        if self.nonempty and not v.strip():
            raise CaseError(path, where, f"must be a non-empty string, got {show(v)}")
        problem = text_problem(self.kind, v)
        if problem:
            raise CaseError(path, where, f"{problem}: {show(v, 40)}")
        return v


@dataclass(frozen=True)
class Choice:
    """One of a fixed set of strings."""
    key: str
    options: tuple
    default: object = REQUIRED

    def read(self, path, where, v):
        if not isinstance(v, str) or v not in self.options:
            raise CaseError(path, where, f"must be one of {', '.join(self.options)}, got {show(v)}")
        return v


@dataclass(frozen=True)
class Numbers:
    """A list of finite numbers (a table axis or coefficients); read as a float array."""
    key: str
    unit: str = ""
    range: str = ANY
    length: int | None = None      # exact length, else at least ``min_length``
    min_length: int = 2
    max_length: int = 10000        # a table axis or coefficients: a slip beyond this
    increasing: bool = False       # strictly
    nondecreasing: bool = False
    default: object = REQUIRED

    def read(self, path, where, v):
        n = f"{self.length}" if self.length else f"at least {self.min_length}"
        if not isinstance(v, list) or (len(v) != self.length if self.length else len(v) < self.min_length):
            raise CaseError(path, where, f"must be a list of {n} numbers, got {show(v)}")
        if len(v) > self.max_length:
            raise CaseError(path, where, f"must have at most {self.max_length} numbers, got {len(v)}")
        rng = Interval(self.range)
        for i, x in enumerate(v):
            if not _is_finite_number(x):
                raise CaseError(path, f"{where}[{i}]", f"must be a finite number, got {show(x)}")
            if x not in rng:
                raise CaseError(path, f"{where}[{i}]", f"must be {rng.describe(self.unit)}, got {show(x)}")
            if i and self.increasing and not x > v[i - 1]:
                raise CaseError(path, f"{where}[{i}]", f"must be above the value before ({show(v[i - 1])}): the "
                                                       f"axis increases strictly, got {show(x)}")
            if i and self.nondecreasing and x < v[i - 1]:
                raise CaseError(path, f"{where}[{i}]", f"must not be below the value before ({show(v[i - 1])}), "
                                                       f"got {show(x)}")
        return np.asarray(v, dtype=float)


@dataclass(frozen=True)
class Profile:
    """A piecewise-constant profile along the track, ``[[x_m, value], ...]`` with increasing x; read as
    the arrays (x [m], value)."""
    key: str
    unit: str = ""
    range: str = ANY
    why: str = ""
    default: object = REQUIRED
    x_range: str = ANY             # the positions' range [m]
    max_length: int = 100000       # breakpoints (a profile every metre of 100 km of track)
    allow_empty: bool = False      # ``[]`` is a profile without breakpoints (the loader says what it means)

    def read(self, path, where, v):
        if isinstance(v, list) and not v and self.allow_empty:
            return np.zeros(0), np.zeros(0)
        if not isinstance(v, list) or not v:
            raise CaseError(path, where, f"must be a non-empty list of [x_m, {self.unit}] pairs, got {show(v)}")
        if len(v) > self.max_length:
            raise CaseError(path, where, f"must have at most {self.max_length} pairs, got {len(v)}")
        x_rng = Interval(self.x_range)
        xs, vs = [], []
        rng = Interval(self.range)
        for i, pair in enumerate(v):
            if not isinstance(pair, list) or len(pair) != 2:
                raise CaseError(path, f"{where}[{i}]", f"must be a pair [x_m, {self.unit}], got {show(pair)}")
            x, y = pair
            if not _is_finite_number(x):
                raise CaseError(path, f"{where}[{i}][0]", f"must be a finite number [m], got {show(x)}")
            if x not in x_rng:
                raise CaseError(path, f"{where}[{i}][0]", f"must be {x_rng.describe('m')}, got {show(x)}")
            if xs and not x > xs[-1]:
                raise CaseError(path, f"{where}[{i}][0]",
                                f"positions must increase, got {show(x)} after {show(xs[-1])}")
            if not _is_finite_number(y):
                raise CaseError(path, f"{where}[{i}][1]", f"must be a finite number [{self.unit}], got {show(y)}")
            if y not in rng:
                raise CaseError(path, f"{where}[{i}][1]", f"must be {rng.describe(self.unit)}"
                                                          f"{f' ({self.why})' if self.why else ''}, got {show(y)}")
            xs.append(float(x))
            vs.append(float(y))
        return np.array(xs), np.array(vs)


@dataclass(frozen=True)
class Table:
    """A TOML table of the given fields (and sub-tables). ``key`` "" is a file's top level."""
    key: str
    fields: tuple = field(default=())
    default: object = REQUIRED      # ABSENT: an optional table, read as None when not given

    def __post_init__(self):
        object.__setattr__(self, "fields", tuple(self.fields))

    def by_key(self):
        return {f.key: f for f in self.fields}

    def read(self, path, where, table):
        if not isinstance(table, dict):
            raise CaseError(path, where or "file", f"must be a table, got {show(table)}")
        known = self.by_key()
        for key in table:
            if key not in known:
                near = difflib.get_close_matches(key, list(known), n=1)
                hint = f"; did you mean {near[0]!r}?" if near else f" (allowed: {', '.join(known)})"
                raise CaseError(path, join(where, key), f"unknown key (value {show(table[key])}){hint}")
        out = {}
        for key, f in known.items():
            dotted = join(where, key)
            if key in table:
                out[key] = f.read(path, dotted, table[key])
            elif f.default is REQUIRED:
                raise CaseError(path, dotted, "is missing")
            elif f.default is DEFAULTS:
                out[key] = f.read(path, dotted, {})
            else:
                out[key] = f.default
        return out


@dataclass(frozen=True)
class Tables:
    """A TOML array of tables ``[[key]]``, each read by ``table``."""
    key: str
    table: Table
    min_length: int = 1
    default: object = REQUIRED
    max_length: int = 10000        # a slip beyond this (a shift has tens to a few hundred moves)

    def read(self, path, where, v):
        if not isinstance(v, list) or len(v) < self.min_length:
            raise CaseError(path, where, f"must be an array of at least {self.min_length} tables [[{self.key}]], "
                                         f"got {show(v)}")
        if len(v) > self.max_length:
            raise CaseError(path, where, f"must have at most {self.max_length} tables [[{self.key}]], got {len(v)}")
        return [self.table.read(path, f"{where}[{i}]", t) for i, t in enumerate(v)]


def join(where, key):
    return f"{where}.{key}" if where else key


def leaves(table: Table, where=""):
    """Every field of a schema with its dotted path (``[*]`` for an array of tables): for tests and docs."""
    for f in table.fields:
        dotted = join(where, f.key)
        if isinstance(f, Table):
            yield from leaves(f, dotted)
        elif isinstance(f, Tables):
            yield from leaves(f.table, f"{dotted}[*]")
        else:
            yield dotted, f


# ---- checks between fields -------------------------------------------------------------------------

def below(path, field, value, other_field, other_value, why=""):
    """Cross-field check ``value < other_value``."""
    if not value < other_value:
        raise CaseError(path, field, f"must be below {other_field} ({other_value:g}){why}, got {show(value)}")


def at_most(path, field, value, other_field, other_value, why=""):
    if not value <= other_value:
        raise CaseError(path, field, f"must not exceed {other_field} ({other_value:g}){why}, got {show(value)}")


def at_least(path, field, value, other_field, other_value, why=""):
    if not value >= other_value:
        raise CaseError(path, field, f"must not be below {other_field} ({other_value:g}){why}, got {show(value)}")


# ---- reading files --------------------------------------------------------------------------------

# A case file is read whole: MAX_FILE_BYTES bounds it before it is read (64 MB: a speed trace of a whole
# day at 10 Hz is about 30 MB; a vehicle, engine, map or duty file is a few kB).
MAX_FILE_BYTES = 64 * 2**20
NAME_MAX_BYTES = 255   # one component of a path (every common file system)


def file_problem(path) -> str | None:
    """Why ``path`` cannot be read as a case file (missing, a folder, a loop, too long, a NUL byte, not a
    regular file, too large), or None. Never raises."""
    text = str(path)
    if "\x00" in text:
        return "the path holds a NUL byte"
    if len(text) > PATH_LENGTH:
        return f"the path is {len(text)} characters long, more than {PATH_LENGTH}"
    long = next((part for part in Path(text).parts if len(part.encode("utf-8", "surrogateescape")) > NAME_MAX_BYTES),
                None)
    if long is not None:
        return f"a part of the path is longer than {NAME_MAX_BYTES} bytes: {show(long, 40)}"
    try:
        st = os.stat(text)
    except OSError as exc:
        return {errno.ENOENT: "does not exist", errno.ELOOP: "is a loop of symbolic links",
                errno.ENAMETOOLONG: "the path is too long for the file system",
                errno.EACCES: "cannot be read (permission denied)",
                errno.ENOTDIR: "does not exist (a part of its path is not a folder)"}.get(
            exc.errno, f"cannot be read ({exc.strerror or exc})")
    except ValueError as exc:  # a path the OS cannot take
        return f"is not a usable path ({exc})"
    if stat.S_ISDIR(st.st_mode):
        return "is not a file (a folder)"
    if not stat.S_ISREG(st.st_mode):
        return "is not a regular file (a device, socket or pipe)"
    if st.st_size > MAX_FILE_BYTES:
        return f"is {st.st_size / 2**20:.0f} MB, more than the {MAX_FILE_BYTES // 2**20} MB a case file may have"
    return None


def read_text(path) -> str:
    """A case file's text (UTF-8; a byte-order mark is dropped). Every failure is a CaseError."""
    path = Path(path)
    problem = file_problem(path)
    if problem:
        raise CaseError(path, "file", problem)
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise CaseError(path, "file", f"cannot be read ({exc.strerror or exc})") from None
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = raw[:exc.start].count(b"\n") + 1
        raise CaseError(path, "file", f"is not UTF-8 text: byte 0x{raw[exc.start]:02x} on line {line}") from None
    if not text.strip():
        raise CaseError(path, "file", "is empty")
    return text


def read_toml(path) -> dict:
    text = read_text(path)
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise CaseError(path, "file", f"is not valid TOML: {exc}") from None
    except RecursionError:  # tomllib parses nested arrays and inline tables recursively
        raise CaseError(path, "file", "is nested too deeply to be a case file (arrays or tables inside each "
                                      "other hundreds of levels deep)") from None


def csv_rows(path, text, first_line=1):
    """(line number, cells) of each record of a CSV text whose first line is ``first_line`` of the file; a
    malformed record is a CaseError of its line."""
    reader = csv.reader(io.StringIO(text, newline=""))
    offset = first_line - 1
    while True:
        try:
            row = next(reader)
        except StopIteration:
            return
        except csv.Error as exc:
            raise CaseError(path, f"line {reader.line_num + offset}", f"is not valid CSV ({exc})") from None
        yield reader.line_num + offset, row


def referenced_file(path, where, name) -> Path:
    """A file named in ``path`` (relative to its folder); a file that cannot be read (``file_problem``) is an
    error of the naming field."""
    problem = text_problem(PATH, name)
    if problem:
        raise CaseError(path, where, f"{problem}: {show(name, 40)}")
    try:
        target = (Path(path).parent / name).resolve()
    except (OSError, RuntimeError):  # RuntimeError: a loop of symbolic links (Python < 3.13)
        raise CaseError(path, where, f"{show(name, 40)} is a loop of symbolic links") from None
    problem = file_problem(target)
    if problem == "does not exist":
        raise CaseError(path, where, f"{show(name)} does not exist (looked for {target})")
    if problem:
        raise CaseError(path, where, f"{show(name, 40)}: {problem}")
    return target
