"""The work estimate of a sweep: its formulas, each packing once, and the refusals."""

import json
import math

import pytest

from levyglass.experiments.cost import (MAX_SWEEP_SECONDS, MAX_TASK_SECONDS, PACK_SECONDS,
                                        TRANSMIT_SECONDS, check_work, task_seconds,
                                        work_estimate)
from levyglass.experiments.sweep import run_sweep
from levyglass.experiments.tasks import geometry_task, levy_task, spread_task, transmit_task
from levyglass.transport.observables import SCATTER_RATE

from tests.helpers.cli_checks import assert_one_line_error, run_cli

PACK = {"alpha": 1.0, "r_max": 20.0}


def test_transmit_estimate_is_the_formula():
    t = transmit_task(PACK, mfp=2.0, n_rays=1000, sample=0)
    lx = 6.0 * 20.0
    rays = TRANSMIT_SECONDS[2] * 1000 * (lx / 2.0) * math.e
    packing = PACK_SECONDS[2] * lx * lx * 4.0 * math.e
    assert task_seconds(t, with_packing=False) == pytest.approx(rays, rel=1e-12)
    assert task_seconds(t) == pytest.approx(rays + packing, rel=1e-12)
    # twice the rays, twice the ray cost; a 3D box costs by its volume
    t2 = transmit_task(PACK, mfp=2.0, n_rays=2000, sample=0)
    assert task_seconds(t2, with_packing=False) == pytest.approx(2 * rays, rel=1e-12)
    g3 = geometry_task({**PACK, "dim": 3, "aspect": 2.0}, sample=0)
    assert task_seconds(g3) == pytest.approx(PACK_SECONDS[3] * lx ** 3 * 4.0 * math.e, rel=1e-12)
    # ... and its rays by the 3D constant
    t3 = transmit_task({**PACK, "dim": 3, "aspect": 2.0}, mfp=2.0, n_rays=1000, sample=0)
    assert task_seconds(t3, with_packing=False) == pytest.approx(
        TRANSMIT_SECONDS[3] * 1000 * (lx / 2.0) * math.e, rel=1e-12)


def test_walkers_and_levy_walks():
    s = spread_task({**PACK, "aspect": 1.0}, mfp=0.5, n_walkers=100, times=[1.0, 1e4], sample=0)
    assert task_seconds(s, with_packing=False) == pytest.approx(100 * 1e4 / 0.5 / SCATTER_RATE)
    e = levy_task(lx=1000.0, law="exponential", n_rays=10)
    p = levy_task(lx=1000.0, law="pareto", alpha=1.0, n_rays=10)
    assert task_seconds(p) == pytest.approx(task_seconds(e) / math.sqrt(1000.0))


def test_a_packing_is_charged_once():
    tasks = [geometry_task(PACK, sample=0)] + [
        transmit_task(PACK, mfp=1.0, n_rays=100, sample=0, batch=b) for b in range(3)] + [
        transmit_task(PACK, mfp=1.0, n_rays=100, sample=1)]
    est = work_estimate(tasks)
    assert est.n_packings == 2
    one = task_seconds(tasks[0])
    rays = task_seconds(tasks[1], with_packing=False)
    assert est.packing_seconds == pytest.approx(2 * one)
    assert est.seconds == pytest.approx(2 * one + 4 * rays)
    assert sum(est.by_kind.values()) == pytest.approx(est.seconds)
    assert "of CPU" in est.describe(2) and "on 2 worker(s)" in est.describe(2)


def test_a_task_that_cannot_end_is_refused_before_any_store(tmp_path):
    times = [1.0, 1e10]
    big = spread_task({**PACK, "aspect": 1.0}, mfp=1.0, n_walkers=10**5, times=times, sample=0)
    assert task_seconds(big) > MAX_TASK_SECONDS
    with pytest.raises(ValueError, match=r"would take about .* years of CPU; a task takes at most 7.0 days of CPU"):
        run_sweep([big], tmp_path / "store")
    assert not (tmp_path / "store").exists()


def test_a_sweep_that_cannot_end_is_refused():
    # each task a little under the task limit, together beyond the sweep's
    per = 0.9 * MAX_TASK_SECONDS
    t_max = per * SCATTER_RATE / 1000
    n = int(MAX_SWEEP_SECONDS / per) + 2
    tasks = [spread_task({**PACK, "aspect": 1.0}, mfp=1.0, n_walkers=1000, times=[t_max],
                         sample=0, batch=b) for b in range(n)]
    with pytest.raises(ValueError, match=r"the sweep would take about .* years of CPU"):
        check_work(tasks)
    assert check_work(tasks[:3]).seconds > 2 * per


def test_the_sweep_command_refuses_it_in_one_line(capsys, tmp_path):
    cfg = tmp_path / "long.json"
    cfg.write_text(json.dumps({"seed": 1, "groups": [{
        "kind": "spread", "fixed": {"alpha": 1.0, "r_max": 20, "aspect": 1.0, "mfp": 1.0,
                                    "n_walkers": 100000, "times": [1.0, 1e10]}}]}))
    rc, out, err = run_cli(capsys, "sweep", str(cfg), "-o", str(tmp_path / "s"))
    assert_one_line_error(rc, err, "would take about", "a task takes at most")
    assert not (tmp_path / "s" / "config.json").exists()


def test_show_config_gives_the_estimate(capsys):
    rc, out, err = run_cli(capsys, "reproduce", "--scale", "quick", "--only", "fig:T_L_scale",
                           "--show-config")
    assert rc == 0
    d = json.loads(out)
    assert d["estimated_cpu_hours"] > 0
    assert sum(d["estimated_cpu_hours_by_kind"].values()) == pytest.approx(
        d["estimated_cpu_hours"], abs=0.01 * len(d["estimated_cpu_hours_by_kind"]))
