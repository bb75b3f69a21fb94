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
PAPER = HERE.parents[2] / "shared" / "paper" / "levy-glass-2d.tex"


def _paper_labels():
    if not PAPER.is_file():
        pytest.skip("the paper is not beside this checkout")
    text = PAPER.read_text()
    labels = set(re.findall(r"\\label\{((?:fig|tab):[^}]+)\}", text))
    return labels


def test_a_preset_for_every_figure_and_table():
    labels = _paper_labels()
    assert labels, "no labels parsed"
    assert labels == {p for p in ps.preset_ids() if not p.startswith("ext:")}


def _numbers(cell):
    return [float(v) for v in re.findall(r"\d+(?:\.\d+)?", cell)]


def _tex_table(label, n_cols):
    """Table ``label`` read from the paper's LaTeX: {(row label(s), column label): value},
    '-' entries left out, a ditto (``''``) repeating the row label above it."""
    text = PAPER.read_text()
    end = text.index(f"\\label{{{label}}}")
    beg = text.rindex("\\begin{tabular}", 0, end)
    body = re.sub(r"\\begin\{tabular\}\{[^}]*\}", "", text[beg:text.index("\\end{tabular}", beg)])
    rows = [r.replace("\\hline", "").strip() for r in body.split("\\\\")]
    rows = [[c.strip() for c in r.split("&")] for r in rows if r]
    cols = [_numbers(c)[-1] for c in rows[0][-n_cols:]]
    out, last = {}, None
    for r in rows[1:]:
        labels = [last[i] if c == "$''$" else _numbers(c)[-1] for i, c in enumerate(r[:-n_cols])]
        last = labels
        key = labels[0] if len(labels) == 1 else tuple(labels)
        for c, cell in zip(cols, r[-n_cols:]):
            if cell != "$-$":
                out[(key, c)] = _numbers(cell)[0]
    return out


@pytest.mark.parametrize("label", sorted(ps.PAPER_TABLES))
def test_paper_tables_are_the_papers(label):
    """PAPER_TABLES (the one copy of the paper's tables) against the tables of the LaTeX source."""
    if not PAPER.is_file():
        pytest.skip("the paper is not beside this checkout")
    ours = ps.PAPER_TABLES[label]
    n_cols = len({c for _, c in ours})
    assert _tex_table(label, n_cols) == ours


def test_scale_overrides_and_errors():
    s = ps.get_scale("quick", rays=123, r_max=[5, 7])
    assert s.rays == 123 and s.r_max == (5, 7)
    with pytest.raises(ValueError, match="scale"):
        ps.get_scale("huge")
    with pytest.raises(ValueError, match="override"):
        ps.get_scale("quick", bogus=1)
    with pytest.raises(ValueError, match="preset"):
        ps.get_preset("fig:nope")


def test_every_preset_packs_by_the_papers_rule_by_default():
    from levyglass.experiments.reproduce import build_tasks

    sc = ps.get_scale("quick")
    ids = [p for p in ps.preset_ids() if not p.startswith("ext:")]
    tasks = build_tasks(ids, sc)
    assert tasks
    for t in tasks:
        pk = t.params["pack"]
        assert pk["strategy"] == "trials" and pk["attempts"] == 10_000, t.key
        assert "coverage" not in pk  # one radius rule for every R_S (R_S = 2 included)
    # --set attempts=... reaches every packing and changes every task
    other = build_tasks(ids, ps.get_scale("quick", attempts=1000))
    assert {t.params["pack"]["attempts"] for t in other} == {1000}
    assert not {t.key for t in tasks} & {t.key for t in other}


def test_ext_attempts_tasks():
    from levyglass.experiments.reproduce import build_tasks

    sc = ps.get_scale("quick")
    tasks = build_tasks(["ext:attempts"], sc)
    rules = {(t.params["pack"]["strategy"], t.params["pack"].get("attempts")) for t in tasks}
    assert rules == {("trials", 1000), ("trials", 10_000), ("trials", 100_000), ("free", None)}
    assert {t.kind for t in tasks} == {"transmit", "geometry"}
    # its paper-rule series is the one fig:t_tot_vs_ff_a06 runs: shared, not repeated
    a06 = {t.key for t in build_tasks(["fig:t_tot_vs_ff_a06"], sc)}
    assert a06 <= {t.key for t in tasks}


def test_show_config_shows_the_packing_rule(capsys):
    import json

    assert main(["reproduce", "--only", "fig:ff", "--set", "attempts=500", "--show-config"]) == 0
    cfg = json.loads(capsys.readouterr().out)
    assert cfg["scale"]["strategy"] == "trials" and cfg["scale"]["attempts"] == 500


def test_report_prose_comes_from_the_configuration():
    from levyglass.experiments.reproduce.report import _differences

    text = " ".join(_differences([], ps.get_scale("quick", attempts=1234, rays=777), {}))
    assert "1,234 uniform trials" in text and "777 rays" in text
    text = " ".join(_differences([], ps.get_scale("quick", strategy="free"), {}))
    assert "saturated limit" in text and "not the paper's rule" in text
    # the R_S of the periodic boxes is the preset's, whatever it is
    sec = _section("fig:res_d2r_fig")
    rs = [x.rs for x in sec.preset.series(ps.get_scale("quick")) if x.kind == "spread"][0]
    text = " ".join(_differences([sec], ps.get_scale("quick"), {}))
    assert f"R_S = {rs:g}" in text


def _section(pid, numbers=None):
    from levyglass.experiments.reproduce.contents import Section

    sec = Section(ps.get_preset(pid))
    sec.numbers.update(numbers or {})
    return sec


@pytest.mark.parametrize("eps_hi, slope_hi, z_hi, holds", [
    (0.9, -0.05, 1.9, True),     # the paper's picture: eps grows, phi flattens, z rises beyond L_D
    (0.32, -0.50, 1.5, False),   # a saturated packing: eps flat, phi keeps falling, one regime
])
def test_packing_failure_checks(eps_hi, slope_hi, z_hi, holds):
    from levyglass.experiments.reproduce.checks import headline_checks

    eps = _section("fig:epsilon_L", {
        "alpha=0.2: eps(L_min), eps(L_max)": [0.3, eps_hi],
        "alpha=0.2: log-slope of phi, lower and upper third of sizes": [-0.45, slope_hi],
        "alpha=0.8: eps(L_min), eps(L_max)": [0.4, 0.4],
        "alpha=0.8: log-slope of phi, lower and upper third of sizes": [-0.2, -0.3]})
    a02 = _section("fig:t_tot_vs_ff_a02", {"z below L_D": {"z": 1.5, "z_err": 0.02},
                                          "z above L_D": {"z": z_hi, "z_err": 0.05}})
    checks = headline_checks([eps, a02])
    mine = {k: v for k, v in checks.items() if "alpha <= 0.4" in k or "two regimes" in k}
    assert len(mine) == 3
    assert all(ok == holds for _, ok in mine.values())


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
    import xarray as xr

    for f in (out / "data").glob("*.nc"):   # CF: every variable says what it is and its unit
        with xr.open_dataset(f, engine="h5netcdf") as ds:
            for name in ds.variables:
                assert {"long_name", "units"} <= set(ds[name].attrs), (f.name, name)


def test_a_store_resumes_whatever_other_stores_hold_by_then(tmp_path):
    """A run's store is keyed by all its tasks, not by those other stores lacked when it
    began: here the store of [tab:alpha_exp_2_4_6, ext:pinning] is made first, a store of
    tab:alpha_exp_2_4_6 alone appears beside it, and a rerun of the pair reads both (before
    this was refused as a store of another configuration)."""
    import shutil

    from levyglass.experiments.reproduce import reproduce

    out = tmp_path / "rep"
    kw = dict(out=out, n_workers=1, progress=False, alpha=[0.8], r_max=(8, 11, 16))
    reproduce("quick", only=["tab:alpha_exp_2_4_6"], **kw)
    (single,) = list((out / "store").iterdir())
    shutil.move(single, tmp_path / single.name)
    reproduce("quick", only=["tab:alpha_exp_2_4_6", "ext:pinning"], **kw)
    (pair,) = list((out / "store").iterdir())
    # the pair's run is stopped before one of the tasks only it holds is written
    held = {f.name for f in (tmp_path / single.name / "tasks").glob("*.nc")}
    last = sorted(f for f in (pair / "tasks").glob("*.nc") if f.name not in held)[-1]
    for f in (pair / "tasks").glob(last.name + "*"):
        f.unlink()
    shutil.move(tmp_path / single.name, out / "store" / single.name)
    res = reproduce("quick", only=["tab:alpha_exp_2_4_6", "ext:pinning"], **kw)
    assert sorted(d.name for d in (out / "store").iterdir()) == sorted([single.name, pair.name])
    n = len(list((pair / "tasks").glob("*.nc")))
    assert n == 24 and last.is_file()  # 8 readings x 3 sizes: the lost one written again
    assert "1 tasks run, 23 read from the stores of earlier runs" in res.report.read_text()


def test_a_new_preset_reads_the_tasks_earlier_stores_hold(tmp_path):
    """Adding a preset runs only its new tasks: the others are read from the store of the
    earlier run (same root seed); here ext:pinning adds its readings (trials, coverage) to
    the R_S = 6 slabs of tab:alpha_exp_2_4_6, whose default reading it shares.  A longer
    r_max series (another scale configuration) then runs only its new size."""
    from levyglass.experiments.reproduce import reproduce

    out = tmp_path / "rep"
    kw = dict(out=out, n_workers=1, progress=False, alpha=[0.8])
    reproduce("quick", only=["tab:alpha_exp_2_4_6"], r_max=(8, 11, 16), **kw)
    first = list(csv.DictReader(open(out / "tables" / "tab_alpha_exp_2_4_6.csv")))
    (old,) = list((out / "store").iterdir())
    res = reproduce("quick", only=["tab:alpha_exp_2_4_6", "ext:pinning"], r_max=(8, 11, 16), **kw)
    new = [d for d in (out / "store").iterdir() if d != old]
    assert len(new) == 1
    done = [r for r in Store.load(new[0]).runlog() if r["event"] == "done"]
    assert len(done) == 15  # 6 readings x 3 sizes, less the default one tab:alpha_exp stored
    assert list(csv.DictReader(open(out / "tables" / "tab_alpha_exp_2_4_6.csv"))) == first
    text = res.report.read_text()
    assert "15 tasks run, 9 read from the stores of earlier runs" in text and old.name in text
    assert "**Unstated geometric choices, pinned on φ(L).**" in text
    rows = list(csv.DictReader(open(out / "tables" / "ext_pinning.csv")))
    assert len(rows) == 6 and {r["reading"] for r in rows} == {
        f"{n:,} trials, coverage {c}" for n in (1_000, 10_000, 100_000) for c in (1, 2)}
    # twice the radii fill more of the box: a smaller turbid fraction at every reading
    phi = {r["reading"]: float(r["phi_L_max"]) for r in rows}
    for n in (1_000, 10_000, 100_000):
        assert phi[f"{n:,} trials, coverage 2"] < phi[f"{n:,} trials, coverage 1"]
    # a longer series in parts: the sizes stored already are read, the new one runs
    res = reproduce("quick", only=["tab:alpha_exp_2_4_6"], r_max=(8, 11, 16, 22), **kw)
    assert "3 tasks run, 9 read" in res.report.read_text()
    # a third run holds everything: nothing runs
    res = reproduce("quick", only=["tab:alpha_exp_2_4_6", "ext:pinning"], r_max=(8, 11, 16), **kw)
    assert "0 tasks run, 24 read" in res.report.read_text()


def test_every_preset_has_its_analysis_and_every_analysis_a_preset():
    """The explicit registry of analyses is the presets' (no name dispatched by string lookup)."""
    from levyglass.experiments.reproduce.sections import ANALYSES

    named = {ps.get_preset(i).analysis for i in ps.preset_ids()}
    assert named == set(ANALYSES)
    assert all(callable(f) for f in ANALYSES.values())


def test_ext_choices_changes_one_choice_at_a_time(tmp_path):
    """ext:choices: six readings, each the default with one choice changed; the default's
    tasks are fig:T_L_scale's (shared); injection reaches the rays' tasks."""
    from levyglass.experiments.reproduce import build_tasks

    sc = ps.get_scale("headline")
    tasks = build_tasks(["ext:choices"], sc)
    assert {t.kind for t in tasks} == {"transmit"}
    inj = {t.params["options"].get("injection") for t in tasks}
    assert inj == {None, "lambertian", "normal"}
    readings = {(t.params["pack"].get("attempts"), t.params["pack"].get("coverage"),
                 t.params["options"].get("injection")) for t in tasks}
    assert readings == {(10_000, None, None), (10_000, None, "lambertian"), (10_000, None, "normal"),
                        (1_000, None, None), (100_000, None, None), (10_000, 2.0, None)}
    assert {t.params["pack"]["r_max"] for t in tasks} == {250.0, 320.0, 400.0}
    base = {t.key for t in tasks if t.params["options"] == {} and t.params["pack"]["attempts"] == 10_000
            and "coverage" not in t.params["pack"] and t.params["pack"]["r_max"] != 320.0}
    assert base <= {t.key for t in build_tasks(["fig:T_L_scale"], sc)}


@pytest.mark.slow
def test_ext_choices_analysis(tmp_path):
    """The ext:choices analysis end to end (quick sizes, few rays): z for every reading,
    the weighting beside the whole series."""
    from levyglass.experiments.reproduce import reproduce

    res = reproduce("quick", only=["ext:choices", "fig:T_L_scale"], out=tmp_path / "rep",
                    n_workers=1, progress=False, alpha=[1.2], rays=3000,
                    r_max=(10, 14, 20, 28, 40))
    rows = list(csv.DictReader(open(tmp_path / "rep" / "tables" / "ext_choices.csv")))
    assert len(rows) == 6 and float(rows[0]["dz"]) == 0.0
    for r in rows:
        assert 1.0 < float(r["ours"]) < 2.6 and float(r["err"]) > 0
    w = list(csv.DictReader(open(tmp_path / "rep" / "tables" / "ext_choices_weighting.csv")))
    assert len(w) == 1 and abs(float(w[0]["dz"])) < 0.3
    assert "ext:choices" in res.report.read_text()


def test_an_entry_at_the_papers_sizes_is_read_against_its_last_window():
    """Where we differ at the paper's sizes: the whole-range fit against the last z(L) window."""
    from levyglass.experiments.presets import SCALES
    from levyglass.experiments.reproduce.report import _far_row

    row = {"alpha": 1.0, "rs": 6.0, "mfp": 1.0, "ours": 1.617, "err": 0.014, "paper": 1.76,
           "diff_sigma": -10.2, "L_max": 9000.0, "z_last_window": 1.74, "z_last_window_err": 0.018,
           "last_window_L_mid": 5700.0}
    text = _far_row("tab:z_d2r", row, SCALES["paper"])
    assert "1.740 ± 0.018, -0.020 from it (-1.1σ)" in text and "reads as the large-L z(L)" in text
    far = _far_row("tab:z_d2r", {**row, "z_last_window": 1.47, "z_last_window_err": 0.008},
                   SCALES["paper"])
    assert "not the large-L z(L) either" in far


def _lambda_sections(dz_plain, dz_ext):
    """One section as analyse_z_mfp_table leaves it: tab:z_mfp_max rows at lambda = 10 and
    1 (alpha 1), and the fits with an extrapolation length."""
    from types import SimpleNamespace

    from levyglass.experiments.reproduce.contents import Table
    from levyglass.experiments.reproduce.sections.transmission import LAMBDA_KEY

    t = Table("tab:z_mfp_max", "z")
    t.add({"alpha": 1.0, "rs": 6.0, "mfp": 10.0}, 1.76, 1.70 + dz_plain, 0.02, L_min=342.0, L_max=1920.0)
    t.add({"alpha": 1.0, "rs": 6.0, "mfp": 1.0}, 1.78, 1.70, 0.02, L_min=342.0, L_max=1920.0)
    ext = {"1": {"10": {"z": 1.75 + dz_ext, "z_err": 0.05, "L_e": 90.0, "L_e_err": 20.0, "L_range": [60, 1920]},
                 "1": {"z": 1.75, "z_err": 0.05, "L_e": 3.0, "L_e_err": 10.0, "L_range": [60, 1920]}}}
    return [SimpleNamespace(tables=[t], numbers={LAMBDA_KEY: ext})]


def test_the_lambda_bullet_says_what_the_extrapolation_length_does():
    """Where we differ on λ: the power-law difference, L_e, and a conclusion that follows
    the numbers (drop removed, not removed, none to remove)."""
    from levyglass.experiments.reproduce.report import _lambda_text

    removed = _lambda_text(_lambda_sections(-0.10, 0.02))
    assert "z(λ = 10) − z(λ = 1): α = 1: -0.100 ± 0.028" in removed
    assert "90 ± 20 at λ = 10" in removed and "L_e ≈ 9 λ," in removed
    assert "agrees with λ = 1 within 3σ at every α" in removed
    kept = _lambda_text(_lambda_sections(-0.10, -0.30))
    assert "does not remove the difference at α = 1" in kept
    none = _lambda_text(_lambda_sections(-0.01, 0.01))
    assert "Either way" in none
    assert _lambda_text([]) is None


def test_headline_runs_p_rt_in_the_papers_box():
    """fig:prt_T_t and fig:prt_lambda at headline scale: periodic boxes of L = R_S r_max =
    6000 (the captions' size), the scale's walkers split over its batches, and the T(L) of
    fig:prt_T_t's series read from fig:T_L_scale's tasks."""
    from levyglass.experiments.reproduce import build_tasks

    sc = ps.get_scale("headline")
    assert {"fig:prt_T_t", "fig:prt_lambda"} <= set(sc.presets)
    for pid in ("fig:prt_T_t", "fig:prt_lambda"):
        tasks = build_tasks([pid], sc)
        spread = [t for t in tasks if t.kind == "spread"]
        assert spread, pid
        for t in spread:
            pk = t.params["pack"]
            assert pk["boundary"] == "periodic" and pk["rs"] * pk["r_max"] == 6000.0
        series = {(t.params["pack"]["alpha"], t.params["mfp"]) for t in spread}
        assert sum(t.params["n_walkers"] for t in spread) == sc.walkers * len(series)
    shared = {t.key for t in build_tasks(["fig:prt_T_t"], sc) if t.kind == "transmit"}
    assert shared and shared <= {t.key for t in build_tasks(["fig:T_L_scale"], sc)}
