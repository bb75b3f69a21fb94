"""Presets and ``levyglass reproduce``: every figure and table of the paper has a preset, the
presets hold the paper's values, and a tiny reproduction writes its report, CSVs and data."""

from __future__ import annotations

import csv
import re
from pathlib import Path

import pytest

from levyglass.cli import main
from levyglass.experiments import presets as ps
from levyglass.experiments.store import Store

HERE = Path(__file__).parent
PAPER = HERE.parent.parent / "shared" / "paper" / "levy-glass-2d.tex"


def _paper_labels():
    if not PAPER.is_file():
        pytest.skip("the paper is not beside this checkout")
    text = PAPER.read_text()
    labels = set(re.findall(r"\\label\{((?:fig|tab):[^}]+)\}", text))
    return labels


def test_a_preset_for_every_figure_and_table():
    labels = _paper_labels()
    assert labels, "no labels parsed"
    assert labels == set(ps.preset_ids())


def _validation_rows(name):
    with open(HERE / "validation" / f"{name}.csv") as f:
        return list(csv.DictReader(f))


def test_preset_tables_match_validation_data():
    # the validation CSVs were transcribed separately from the paper (tests/validation/README.md)
    rows = _validation_rows("tab_z_d2r")
    t = ps.PAPER_TABLES["tab:z_d2r"]
    assert len(rows) == len(t)
    for r in rows:
        assert t[(float(r["alpha"]), float(r["rs"]))] == pytest.approx(float(r["z_paper"]))
    rows = _validation_rows("tab_z_mfp_max")
    t = ps.PAPER_TABLES["tab:z_mfp_max"]
    for r in rows:
        assert t[(float(r["alpha"]), float(r["mfp"]))] == pytest.approx(float(r["z_paper"]))
    rows = _validation_rows("tab_z_d2r_f_fix")
    t = ps.PAPER_TABLES["tab:z_d2r_f_fix"]
    assert len(rows) == len(t)
    for r in rows:
        assert t[(float(r["alpha"]), float(r["rs"]))] == pytest.approx(float(r["z_paper"]))
    rows = _validation_rows("tab_z_tutti_casi")
    t = ps.PAPER_TABLES["tab:z_tutti_casi"]
    assert len(rows) == len(t)
    for r in rows:
        assert t[((float(r["mfp"]), float(r["alpha"])), float(r["fill"]))] == pytest.approx(float(r["z_paper"]))
    rows = _validation_rows("tab_alpha_exp_2_4_6")
    t = ps.PAPER_TABLES["tab:alpha_exp_2_4_6"]
    assert len(rows) == len(t)
    for r in rows:
        assert t[(float(r["rs"]), float(r["alpha"]))] == pytest.approx(float(r["alpha_exp_paper"]))


def test_scale_overrides_and_errors():
    s = ps.get_scale("quick", rays=123, r_max=[5, 7])
    assert s.rays == 123 and s.r_max == (5, 7)
    with pytest.raises(ValueError, match="scale"):
        ps.get_scale("huge")
    with pytest.raises(ValueError, match="override"):
        ps.get_scale("quick", bogus=1)
    with pytest.raises(ValueError, match="preset"):
        ps.get_preset("fig:nope")


def test_tasks_are_shared_between_presets():
    from levyglass.experiments.reproduce import build_tasks

    sc = ps.get_scale("quick")
    a = build_tasks(["tab:z_d2r"], sc)
    b = build_tasks(["tab:z_d2r", "fig:T_L_scale"], sc)
    # fig:T_L_scale is the R_S = 6 column of tab:z_d2r: it adds no task
    assert {t.key for t in a} == {t.key for t in b}
    assert len({t.key for t in a}) == len(a)


@pytest.mark.parametrize("argv, msg", [
    (["reproduce", "--only", "fig:nope"], "unknown preset"),
    (["reproduce", "--scale", "huge"], "huge"),
])
def test_cli_bad_input(argv, msg, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert msg in err and err.count("\n") == 1 and "Traceback" not in err


def test_cli_unwritable_out(tmp_path, capsys):
    f = tmp_path / "file"
    f.write_text("x")
    assert main(["reproduce", "--only", "tab:alpha_eff", "--out", str(f / "sub")]) == 2
    err = capsys.readouterr().err
    assert "--out" in err and err.count("\n") == 1


def test_tiny_reproduction_writes_report(tmp_path):
    """A tiny end-to-end run: geometry + transmission presets on a real LocalCluster."""
    from levyglass.experiments.reproduce import reproduce

    out = tmp_path / "rep"
    res = reproduce("quick", only=["tab:alpha_eff", "tab:z_d2r", "fig:ff"], out=out, n_workers=2,
                    progress=False, alpha=[0.8, 1.6], r_max=(5, 7, 10, 14), rays=800,
                    geometry_alphas=(0.6, 1.2))
    text = res.report.read_text()
    assert "tab:z_d2r" in text and "Where we differ" in text
    assert (out / "figures" / "tab_z_d2r.png").stat().st_size > 1000
    rows = list(csv.DictReader(open(out / "tables" / "tab_z_d2r.csv")))
    assert len(rows) == 2 * 3  # alpha x R_S
    for r in rows:
        assert {"alpha", "rs", "mfp", "paper", "ours", "err"} <= set(r)
        z, e = float(r["ours"]), float(r["err"])
        assert 1.0 < z < 2.6 and 0 < e < 0.5
    # a rerun reuses the store: nothing recomputed, same numbers
    def n_done():
        return sum(r["event"] == "done" for st in (out / "store").iterdir() for r in Store.load(st).runlog())

    before = n_done()
    reproduce("quick", only=["tab:alpha_eff", "tab:z_d2r", "fig:ff"], out=out, n_workers=1,
                     progress=False, alpha=[0.8, 1.6], r_max=(5, 7, 10, 14), rays=800,
                     geometry_alphas=(0.6, 1.2))
    rows2 = list(csv.DictReader(open(out / "tables" / "tab_z_d2r.csv")))
    assert [r["ours"] for r in rows] == [r["ours"] for r in rows2]
    assert n_done() == before
    assert any((out / "data").glob("*.nc"))
