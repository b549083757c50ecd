"""Writing results safely: the ``--out`` folder checked before any work, file names made from case names,
atomic writes, and a folder that says whether it holds a complete result.

``check_out(path)``
    Before a command computes anything: ``--out`` must be a folder that can be made and written (not a
    file, nothing under a file, no NUL, no component longer than the file system allows, room below the
    path-length limit for the longest name written into it). It probes by making and removing a temporary
    folder in ``--out`` (or in its nearest existing ancestor, so nothing is left behind when the command
    then fails): permissions, read-only mounts and the rest are what the operating system says. One line,
    ``OutputError`` (a ``UsageError``: exit 2).

``safe_name(text)``
    A name taken from a case file (vehicle, duty, strategy) as one file-name component: characters other
    than ASCII letters, digits and ``. _ + -`` become ``_``, runs of dots are one dot, leading dots and
    underscores go (so no ``..``, no hidden file, no absolute path, no separator, no NUL), at most
    ``NAME_MAX_CHARS`` characters (a cut name ends with a hash of the whole, so two long names stay two
    files). A name that is already safe (``duty5``, ``hybrid744``) is returned as it is.

``atomic_path(path)`` / ``write_text`` / ``write_bytes``
    A file is written to a temporary file in the same folder and moved over the target with
    ``os.replace`` (atomic on POSIX within one file system): a reader sees the old file or the new one,
    never half of one; a failure or a kill leaves the old file (the temporary's name begins with ``.``
    and ends with ``.tmp`` + the suffix, and is removed on any exception, KeyboardInterrupt included).

``Result`` (``begin`` ... ``finish``)
    A folder's set of files as one result. ``begin`` writes ``INCOMPLETE`` (a one-line text: which
    command and process is writing) and removes ``complete.json``; the files are then written (atomically,
    one by one); ``finish`` removes the files of the previous result that this one did not write again
    (those its ``complete.json`` listed: nothing else is touched), writes ``complete.json`` (the command,
    the time, every file with its size and SHA-256) and removes ``INCOMPLETE``. ``state(folder)`` reads
    it back: ``complete`` (the marker there, no ``INCOMPLETE``, every file listed present with its size
    and hash), ``incomplete`` or ``empty``. A run killed at any point leaves a folder that is complete
    (the old result or the new) or marked incomplete.
"""
from __future__ import annotations

import contextlib
import hashlib
import json
import os
import re
import tempfile
import time
from pathlib import Path

from ems.commands.arguments import UsageError

NAME_MAX_CHARS = 64           # one part of a file name (a case's name); a stem joins up to three
LONGEST_FILE_NAME = 255       # what a command may write into --out: stems of safe names and a suffix
COMPLETE = "complete.json"
INCOMPLETE = "INCOMPLETE"


class OutputError(UsageError):
    """``--out`` cannot be written, or a write failed: one line."""


# ---- names ---------------------------------------------------------------------------------------

_UNSAFE = re.compile(r"[^A-Za-z0-9._+-]+")
_DOTS = re.compile(r"\.{2,}")


def safe_name(text, limit: int = NAME_MAX_CHARS) -> str:
    """``text`` as one safe file-name component (the module docstring); never empty."""
    text = str(text)
    name = _DOTS.sub(".", _UNSAFE.sub("_", text)).lstrip("._")
    name = name.rstrip(".") or "unnamed"
    if len(name) > limit:
        digest = hashlib.sha1(text.encode("utf-8", "surrogatepass")).hexdigest()[:8]
        name = f"{name[:limit - 9]}-{digest}"
    return name


def stem(*parts) -> str:
    """File stem ``a_b_c`` of case names, each made safe."""
    return "_".join(safe_name(p) for p in parts)


# ---- the folder ------------------------------------------------------------------------------------

def _exists(p: Path) -> bool:
    try:
        os.lstat(p)
        return True
    except OSError:
        return False


def _nearest_existing(path: Path) -> Path:
    p = path
    while not _exists(p) and p.parent != p:
        p = p.parent
    return p


def _limit(folder: Path, name: str, default: int) -> int:
    try:
        return os.pathconf(folder, name)
    except (OSError, ValueError, AttributeError):
        return default


def check_out(path, option: str = "--out") -> Path:
    """``path`` as an absolute folder that can be written; an ``OutputError`` of one line if not."""
    text = str(path)
    short = text if len(text) <= 80 else text[:60] + "..."
    if not text.strip():
        raise OutputError(f"{option}: empty path")
    if "\0" in text:
        raise OutputError(f"{option} {short!r}: the path holds a NUL byte")
    out = Path(os.path.abspath(text))
    for part in out.parts:                          # before any stat: a too long name is an OSError there
        if len(os.fsencode(part)) > 255:
            raise OutputError(f"{option} {short}: a folder name of {len(os.fsencode(part))} bytes; at most 255")
    base = _nearest_existing(out)
    if base.is_symlink() and not base.exists():
        raise OutputError(f"{option} {short}: {base} is a broken symbolic link")
    if base == out and not out.is_dir():
        raise OutputError(f"{option} {short}: is a file, not a folder")
    if not base.is_dir():
        raise OutputError(f"{option} {short}: {base} is a file, not a folder")
    name_max = _limit(base, "PC_NAME_MAX", 255)
    for part in out.relative_to(base).parts:
        if len(os.fsencode(part)) > name_max:
            raise OutputError(f"{option} {short}: a folder name of {len(os.fsencode(part))} bytes; at most {name_max}")
    path_max = _limit(base, "PC_PATH_MAX", 4096)
    if len(os.fsencode(str(out))) + 1 + LONGEST_FILE_NAME >= path_max:
        raise OutputError(f"{option} {short}: a path of {len(os.fsencode(str(out)))} bytes leaves no room "
                          f"for the file names below the limit of {path_max}")
    try:
        probe = tempfile.mkdtemp(prefix=".ems-probe-", dir=base)
        os.rmdir(probe)
    except OSError as exc:
        raise OutputError(f"{option} {short}: cannot write in {base} ({exc.strerror or exc})") from None
    return out


def make_folder(path) -> Path:
    """``mkdir -p`` with an OS error as one line."""
    path = Path(path)
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"cannot make the folder {path} ({exc.strerror or exc})") from None
    return path


# ---- atomic files ----------------------------------------------------------------------------------

@contextlib.contextmanager
def atomic_path(path):
    """Yield a temporary path beside ``path`` (same suffix) to write; on success it replaces ``path``."""
    path = Path(path)
    make_folder(path.parent)
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name[:80]}.", suffix=".tmp" + path.suffix, dir=path.parent)
    except OSError as exc:
        raise OutputError(f"cannot write {path} ({exc.strerror or exc})") from None
    os.close(fd)
    try:
        yield Path(tmp)
        os.replace(tmp, path)
    except BaseException as exc:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        if isinstance(exc, OSError):
            raise OutputError(f"cannot write {path} ({exc.strerror or exc})") from None
        raise


def write_bytes(path, data: bytes) -> Path:
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)
    return Path(path)


def write_text(path, text: str) -> Path:
    return write_bytes(path, text.encode("utf-8"))


def sha256(path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


# ---- a folder's result ------------------------------------------------------------------------------

def read_manifest(folder) -> dict | None:
    """``complete.json`` of ``folder`` as a dict, or None (missing or unreadable)."""
    try:
        data = json.loads((Path(folder) / COMPLETE).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) and isinstance(data.get("files"), dict) else None


def _inside(folder: Path, rel: str) -> Path | None:
    """``folder/rel`` if it stays inside ``folder`` (a manifest is read from disk: trust no path in it)."""
    p = Path(rel)
    if p.is_absolute() or ".." in p.parts or not p.parts:
        return None
    return folder / p


def state(folder) -> str:
    """``complete``, ``incomplete`` or ``empty`` (no result of ours: a missing folder, or neither marker)."""
    folder = Path(folder)
    manifest = read_manifest(folder)
    if (folder / INCOMPLETE).exists():
        return "incomplete"
    if manifest is None:
        return "incomplete" if (folder / COMPLETE).exists() else "empty"
    for rel, meta in manifest["files"].items():
        p = _inside(folder, rel)
        if p is None or not p.is_file() or p.stat().st_size != meta.get("bytes") or sha256(p) != meta.get("sha256"):
            return "incomplete"
    return "complete"


class Result:
    """The files one command writes into ``folder`` as one result (the module docstring)."""

    def __init__(self, folder, command: str):
        self.folder, self.command = Path(os.path.abspath(make_folder(folder))), command
        self.previous = read_manifest(self.folder)
        self.files: list[Path] = []

    def begin(self, remove=()) -> "Result":
        """Mark the folder incomplete; remove ``remove`` (names in it: stale summaries) and the marker."""
        write_text(self.folder / INCOMPLETE, f"{self.command} (process {os.getpid()}) began writing here at "
                                             f"{time.strftime('%Y-%m-%d %H:%M:%S')}; this folder does not hold "
                                             f"a complete result until {COMPLETE} is written\n")
        for name in (COMPLETE, *remove):
            with contextlib.suppress(FileNotFoundError):
                os.unlink(self.folder / name)
        return self

    def add(self, *paths) -> None:
        self.files.extend(Path(p) for p in paths)

    def finish(self, extra: dict | None = None) -> Path:
        """Remove the previous result's files not written again, write ``complete.json``, drop the mark."""
        rels = {}
        for p in self.files:   # paths as written: absolute, or relative to the working folder (a relative --out)
            rel = Path(os.path.abspath(p)).relative_to(self.folder).as_posix()
            rels[rel] = {"bytes": (self.folder / rel).stat().st_size, "sha256": sha256(self.folder / rel)}
        for rel in (self.previous or {}).get("files", {}):
            old = _inside(self.folder, rel)
            if old is not None and rel not in rels:
                with contextlib.suppress(OSError):
                    old.unlink()
        manifest = {"command": self.command, "finished": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
                    **(extra or {}), "files": dict(sorted(rels.items()))}
        path = write_text(self.folder / COMPLETE, json.dumps(manifest, indent=1) + "\n")
        with contextlib.suppress(FileNotFoundError):
            os.unlink(self.folder / INCOMPLETE)
        return path


# ---- a folder's lock ---------------------------------------------------------------------------------

LOCK = "sweep.lock"
UNREADABLE_LOCK_STALE_S = 60.0     # a lock file without a readable owner, older than this, is abandoned


def _process_start(pid: int):
    """(state, start time in clock ticks since boot) of a process from ``/proc``, or None where there is no
    ``/proc`` (the start time tells a reused PID from the process that took the lock)."""
    try:
        text = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    fields = text[text.rindex(")") + 2:].split()     # after the command name, which may hold spaces
    return fields[0], int(fields[19])


def _alive(owner: dict) -> bool:
    """Whether the process that wrote the lock ``owner`` is running (a zombie is not; a PID now of another
    process, told by its start time, is not)."""
    pid = owner.get("pid")
    if not isinstance(pid, int) or pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    proc = _process_start(pid)
    if proc is None:
        return True
    state, started = proc
    return state != "Z" and owner.get("started_ticks") in (None, started)


def _describe(owner: dict) -> str:
    return f"process {owner.get('pid')} on {owner.get('host')} since {owner.get('since')}"


class FolderLock:
    """``folder/sweep.lock``, made with ``O_EXCL`` (one process gets it), holding the owner's PID, host,
    start time and command (JSON). Held by a running process: ``acquire`` raises an ``OutputError`` of one
    line (exit 2). Left by a dead one (no such PID, a zombie, or the PID reused by a later process; only
    on the same host, where that can be checked): taken over, and ``note`` is told so. Released by the
    process that holds it (``release``; a context manager)."""

    def __init__(self, folder, command: str, note=None):
        self.path = Path(folder) / LOCK
        self.command, self.note = command, note or (lambda text: None)
        self.held = False

    def _owner_record(self) -> bytes:
        import socket
        proc = _process_start(os.getpid())
        return json.dumps({"pid": os.getpid(), "host": socket.gethostname(), "command": self.command,
                           "since": time.strftime("%Y-%m-%d %H:%M:%S"),
                           "started_ticks": proc[1] if proc else None}).encode() + b"\n"

    def _read_owner(self) -> dict | None:
        try:
            data = json.loads(self.path.read_bytes())
        except (OSError, ValueError):
            return None
        return data if isinstance(data, dict) else None

    def _create(self) -> bool:
        try:
            fd = os.open(self.path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
        except FileExistsError:
            return False
        except OSError as exc:
            raise OutputError(f"cannot make the lock {self.path} ({exc.strerror or exc})") from None
        try:
            os.write(fd, self._owner_record())
        finally:
            os.close(fd)
        return True

    def acquire(self) -> "FolderLock":
        import socket
        for _ in range(5):
            if self._create():
                self.held = True
                return self
            owner = self._read_owner()
            if owner is None:
                try:
                    age = time.time() - self.path.stat().st_mtime
                except FileNotFoundError:
                    continue                                  # released meanwhile: try again
                if age < UNREADABLE_LOCK_STALE_S:
                    raise OutputError(f"{self.path.parent}: another sweep is starting on this folder ({self.path} "
                                      f"is being written); wait for it or use another --out")
                why = f"an unreadable lock {age:.0f} s old"
            elif owner.get("host") != socket.gethostname():
                raise OutputError(f"{self.path.parent}: locked by a sweep of "
                                  f"{_describe(owner)} ({self.path}); if that sweep is not running, remove the lock")
            elif _alive(owner):
                raise OutputError(f"{self.path.parent}: another sweep is running on this folder ({_describe(owner)}, "
                                  f"lock {self.path}); wait for it or use another --out")
            else:
                why = f"the lock of {_describe(owner)}, which is not running"
            stale = self.path.with_name(f"{LOCK}.stale-{os.getpid()}")
            try:
                os.rename(self.path, stale)                   # atomic: of two processes taking over, one wins
            except FileNotFoundError:
                continue
            os.unlink(stale)
            self.note(f"took over {why} ({self.path})")
        raise OutputError(f"{self.path}: could not take the lock (other processes keep taking it)")

    def release(self) -> None:
        if self.held:
            owner = self._read_owner()
            if owner is not None and owner.get("pid") == os.getpid():
                with contextlib.suppress(OSError):
                    self.path.unlink()
            self.held = False

    def __enter__(self):
        return self.acquire()

    def __exit__(self, *exc):
        self.release()
