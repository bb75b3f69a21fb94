"""What a report was made with: the source commit and the golden digests of the results.

Why this module exists: a committed report (docs/quick, docs/standard, docs/paper) is only
worth reading while the code still produces its numbers.  The golden digests
(``tests/golden/digests.json``: hashes of packings and transport tallies that every change
must leave alone unless it means to change results) fingerprint what the code computes, so
a report names the fingerprint of the digests it was made with, and a test fails when a
committed report names other digests than the code's: a change that alters results forces
its reports to be rebuilt.
"""

from __future__ import annotations

import hashlib
import subprocess
from pathlib import Path

__all__ = ["golden_path", "golden_fingerprint", "source_commit", "provenance_line",
           "PROVENANCE_PREFIX"]

#: The report line that names the commit and the golden digests (parsed by the tests).
PROVENANCE_PREFIX = "Made with:"


def golden_path() -> Path | None:
    """``tests/golden/digests.json`` of the source tree this package runs from, or None
    (an installed copy has no tests beside it)."""
    p = Path(__file__).resolve().parents[2] / "tests" / "golden" / "digests.json"
    return p if p.is_file() else None


def golden_fingerprint(path: Path | None = None) -> str | None:
    """The first 16 hex digits of the SHA-256 of the golden digests file, or None."""
    path = golden_path() if path is None else Path(path)
    if path is None or not path.is_file():
        return None
    return hashlib.sha256(path.read_bytes()).hexdigest()[:16]


def source_commit() -> str | None:
    """The git commit of the source tree (with ``+changes`` when files under ``src/`` differ
    from it), or None outside a git checkout."""
    root = Path(__file__).resolve().parents[2]
    try:
        head = subprocess.run(["git", "-C", str(root), "rev-parse", "--short=12", "HEAD"],
                              capture_output=True, text=True, timeout=10)
        if head.returncode != 0:
            return None
        dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain", "--", "src"],
                               capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return None
    return head.stdout.strip() + ("+changes" if dirty.stdout.strip() else "")


def provenance_line() -> str:
    """The report's provenance: ``Made with: commit <c>;`` and, on the next line of the same
    paragraph, ``golden digests <fingerprint>``."""
    c = source_commit() or "unknown (not a git checkout)"
    g = golden_fingerprint() or "unknown (no tests/golden/digests.json beside the package)"
    # two lines of one paragraph: the commit alone on its line, so that a reader (or a
    # script taking the first hash of a line) finds it
    return f"{PROVENANCE_PREFIX} commit `{c}`;\ngolden digests `{g}` (SHA-256 of tests/golden/digests.json)."
