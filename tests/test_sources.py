"""Everything the project cites is inside the repository.

* No tracked text file (Python, TOML, Markdown, the comment and header lines of CSV files) cites the
  parameter notes that used to live outside the repository, or a path outside it; ``cases/SOURCES.md``
  is the project's own copy of what it needs of them.
* Every ``SOURCES.md#<section>`` cited anywhere, and every ``(#<section>)`` link inside ``cases/SOURCES.md``,
  names a heading of ``cases/SOURCES.md``.

Files are read as bytes (some bad case files are deliberately not UTF-8). Takes a few tens of ms.
"""
from __future__ import annotations

import re
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SOURCES = ROOT / "cases" / "SOURCES.md"
TEXT = {".py", ".toml", ".md", ".csv", ".txt", ".cfg", ".ini", ".yml", ".yaml"}
CSV_HEAD_LINES = 5  # a CSV's provenance is in its first comment lines and its header row

# written in pieces so that this file does not cite them itself
FORBIDDEN = [b"parameters" + b".md", b"../" + b"shared", b"/work/" + b"shared", b"shared/" + b"design"]
ARCHITECTURE = b"architecture" + b".md"  # the design notes of that name live outside the repository
ANCHOR = re.compile(rb"SOURCES\.md#([A-Za-z0-9_-]+)")


def _tracked() -> list[Path]:
    """The repository's tracked text files (every text file under ROOT when git is not available)."""
    try:
        out = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, check=True).stdout
        paths = [ROOT / p.decode() for p in out.split(b"\0") if p]
    except (OSError, subprocess.CalledProcessError):
        paths = [p for p in ROOT.rglob("*") if ".git" not in p.parts]
    return [p for p in paths if p.suffix in TEXT and p.is_file()]


def _text(path: Path) -> bytes:
    data = path.read_bytes()
    if path.suffix == ".csv":
        return b"\n".join(data.splitlines()[:CSV_HEAD_LINES])
    return data


FILES = {p.relative_to(ROOT).as_posix(): _text(p) for p in _tracked()}


def _slug(heading: str) -> str:
    """GitHub's anchor of a Markdown heading: lower case, punctuation dropped, spaces to hyphens."""
    return re.sub(r"[^\w\- ]", "", heading.strip().lower()).replace(" ", "-")


def _anchors() -> set[str]:
    text = SOURCES.read_text(encoding="utf-8")
    return {_slug(m.group(1)) for m in re.finditer(r"^#{1,6}\s+(.+?)\s*#*\s*$", text, re.M)}


def _citations(name: str, data: bytes, pattern: re.Pattern) -> list[tuple[str, int, str]]:
    return [(name, data.count(b"\n", 0, m.start()) + 1, m.group(1).decode()) for m in pattern.finditer(data)]


def test_the_scan_sees_the_case_files_and_sources():
    assert "cases/SOURCES.md" in FILES and "cases/vehicles/hybrid744.toml" in FILES
    assert "cases/maps/cat_c15_bsfc_map.csv" in FILES
    assert sum(name.endswith(".py") for name in FILES) > 20  # the packages, wherever they sit


def test_nothing_cites_a_file_outside_the_repository():
    hits = [(name, data.count(b"\n", 0, data.find(bad)) + 1, bad.decode())
            for name, data in FILES.items() for bad in FORBIDDEN if bad in data]
    if ARCHITECTURE.decode() not in {Path(n).name for n in FILES}:  # cited only while it is not tracked
        hits += [(name, data.count(b"\n", 0, data.find(ARCHITECTURE)) + 1, ARCHITECTURE.decode())
                 for name, data in FILES.items() if ARCHITECTURE in data]
    assert not hits, "citations of files outside the repository (file, line, text): " + repr(hits)


def test_every_cited_section_of_sources_exists():
    anchors = _anchors()
    cited = [c for name, data in FILES.items() for c in _citations(name, data, ANCHOR)]
    inner = _citations("cases/SOURCES.md", FILES["cases/SOURCES.md"], re.compile(rb"\]\(#([A-Za-z0-9_-]+)\)"))
    assert cited, "no file cites a section of cases/SOURCES.md"
    missing = [c for c in cited + inner if c[2] not in anchors]
    assert not missing, f"sections not in cases/SOURCES.md {sorted(anchors)} (file, line, anchor): {missing}"


def test_sources_has_the_reference_paper():
    text = FILES["cases/SOURCES.md"].decode("utf-8")
    assert "10.14311/TEE.2016.3.075" in text and "Simulation Model of Hybrid Shunting Locomotive" in text
