"""Committed reports cannot go stale unseen: each names the golden digests it was made with
(:mod:`levyglass._provenance`), and they must be the code's (tests/golden/digests.json,
which tests/test_golden.py holds equal to what the code computes)."""

import re
from pathlib import Path

import pytest

from levyglass._provenance import PROVENANCE_PREFIX, golden_fingerprint, provenance_line

DOCS = Path(__file__).resolve().parents[2] / "docs"
REPORTS = sorted(DOCS.glob("*/report.md"))
#: Reports known to be stale, each with what rebuilds it.  strict: once rebuilt, the mark
#: fails and must go.
STALE: dict = {}


def _marked(p):
    name = p.parent.name
    if name in STALE:
        return pytest.param(p, id=name, marks=pytest.mark.xfail(strict=True, reason=STALE[name]))
    return pytest.param(p, id=name)


def test_the_provenance_line_names_commit_and_digests():
    line = provenance_line()
    assert line.startswith(PROVENANCE_PREFIX)
    fp = golden_fingerprint()
    assert fp is not None and re.fullmatch(r"[0-9a-f]{16}", fp)
    assert f"golden digests `{fp}`" in line


def test_fingerprint_follows_the_digests_file(tmp_path):
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    a.write_text('{"x": "1"}')
    b.write_text('{"x": "2"}')
    assert golden_fingerprint(a) != golden_fingerprint(b)
    assert golden_fingerprint(tmp_path / "missing.json") is None


@pytest.mark.parametrize("report", [_marked(p) for p in REPORTS])
def test_committed_report_was_made_with_the_codes_golden_digests(report):
    text = report.read_text()
    m = re.search(re.escape(PROVENANCE_PREFIX) + r" commit `([^`]+)`;\s+golden digests `([0-9a-f]{16})`", text)
    assert m, f"{report} names no golden digests: rebuild it (levyglass reproduce)"
    assert m.group(2) == golden_fingerprint(), (
        f"{report} was made with golden digests {m.group(2)}, the code's are {golden_fingerprint()}: "
        "the results changed, rebuild the report")
