"""The annealed walk (levyglass.transport.annealed): independent steps in a slab, against
exact limits and the literature's T ~ L^-(alpha/2) for a Pareto tail."""

import numpy as np
import pytest
from numba import njit

import levyglass as lg
from levyglass.fitting.fits import fit_z
from levyglass.rng import stream_states
from levyglass.transport.annealed import StepLaw, _draw, annealed


def _z(law, sizes, n, seed, **kw):
    k = [annealed(lx, n, law, seed=seed, key=("z", lx), **kw).transmitted for lx in sizes]
    return fit_z(sizes, k, [n] * len(sizes))


@pytest.mark.parametrize("alpha", [0.5, 1.0, 1.5])
def test_pareto_walk_gives_z_one_plus_half_alpha(alpha):
    # T ~ L^-(alpha/2) for independent steps with p(l) ~ l^-(1+alpha), 0 < alpha < 2; the
    # sizes L = 100 ... 3e4 (l_min = 1) are far enough into the scaling range that the
    # measured z lies within its own 4 sigma of 1 + alpha/2 (checked: 1.247, 1.499, 1.743)
    f = _z(StepLaw.pareto(alpha), [100, 300, 1000, 3000, 10000, 30000], 20_000, seed=2)
    assert abs(f.z - (1 + alpha / 2)) < 4 * f.z_err + 0.005, (f.z, f.z_err)


def test_exponential_walk_is_diffusive():
    f = _z(StepLaw.exponential(1.0), [20, 40, 80, 160, 320, 640], 20_000, seed=3)
    assert abs(f.z - 2.0) < 4 * f.z_err, (f.z, f.z_err)


def test_every_walker_ends_transmitted_reflected_or_lost():
    for law in (StepLaw.pareto(0.8), StepLaw.exponential(2.0)):
        for dim in (2, 3):
            r = annealed(50.0, 5000, law, dim=dim, seed=4, max_steps=30)
            assert r.transmitted + r.reflected + r.lost == r.n_rays
            assert r.lost > 0 or law.kind == "pareto"
            assert r.time_hist_transmitted.sum() + r.time_underflow[0] + r.time_overflow[0] == r.transmitted


def test_steps_longer_than_the_slab_cross_it_at_once():
    # every step at least 10 L: each walker crosses on its first step, at time L / cos(theta)
    lx = 7.0
    r = annealed(lx, 3000, StepLaw.pareto(1.2, l_min=10 * lx), injection="normal", seed=5)
    assert r.transmitted == r.n_rays and r.scatterings == 0 and r.step_count == 0
    assert r.time_sum_transmitted == pytest.approx(lx * r.n_rays, rel=1e-12)
    # isotropic injection in 2D: theta uniform in (-pi/2, pi/2), E[1/cos] diverges, but the
    # median of L / cos(theta) is L / cos(pi/4)
    r = annealed(lx, 20001, StepLaw.pareto(1.2, l_min=1e9), seed=6)
    cdf = np.cumsum(r.time_hist_transmitted) / r.n_rays
    med = r.time_edges[1:][np.searchsorted(cdf, 0.5)]
    assert med == pytest.approx(lx * np.sqrt(2), rel=0.1)


@njit(cache=False)
def _sample(law, p0, p1, cdf, edges, n, state):
    out = np.empty(n)
    s0, s1, s2, s3 = state[0], state[1], state[2], state[3]
    for i in range(n):
        out[i], s0, s1, s2, s3 = _draw(law, p0, p1, cdf, edges, s0, s1, s2, s3)
    return out


def _draws(law, n, seed):
    return _sample(law.code, law.p0, law.p1, law.cdf, law.edges, n, stream_states(seed, "t", 1)[0])


def test_measured_law_draws_the_glass_steps():
    # the sampler against the measured law: the mean within 4 standard errors, and bin by
    # bin the counts against the law's probabilities (chi-square)
    p = lg.pack(1.0, 10.0, rs=4, aspect=2, seed=1)
    glass = lg.transmit(p, 4000, seed=2)
    law = StepLaw.measured(glass)
    assert law.source["n_steps"] == glass.steps.n
    x = _draws(law, 200_000, 7)
    assert abs(x.mean() - law.mean()) < 4 * x.std() / np.sqrt(x.size)
    assert abs(law.mean() - glass.steps.mean) < 0.02 * glass.steps.mean  # log-uniform within bins
    assert x.max() <= glass.steps.edges[-1]
    h, _ = np.histogram(x, bins=law.edges)
    exp = np.diff(law.cdf) * x.size
    ok = exp > 20
    chi2 = float(np.sum((h[ok] - exp[ok]) ** 2 / exp[ok]))
    assert chi2 < ok.sum() + 6 * np.sqrt(2 * ok.sum())


def test_pareto_and_exponential_draws_follow_their_laws():
    x = _draws(StepLaw.pareto(1.5, l_min=2.0), 200_000, 8)
    assert x.min() >= 2.0
    for q in (4.0, 20.0, 100.0):  # P(l > q) = (l_min / q)^alpha, binomial errors
        p = (2.0 / q) ** 1.5
        assert abs(np.mean(x > q) - p) < 4 * np.sqrt(p * (1 - p) / x.size)
    x = _draws(StepLaw.exponential(3.0), 200_000, 9)
    assert abs(x.mean() - 3.0) < 4 * 3.0 / np.sqrt(x.size)


def test_same_seed_same_result_on_any_number_of_threads():
    law = StepLaw.pareto(1.3)
    a = annealed(300.0, 5000, law, seed=8, workers=1)
    b = annealed(300.0, 5000, law, seed=8, workers=2)
    assert (a.transmitted, a.reflected, a.scatterings, a.time_sum_transmitted) == \
           (b.transmitted, b.reflected, b.scatterings, b.time_sum_transmitted)
    assert np.array_equal(a.time_hist_reflected, b.time_hist_reflected)


def test_a_result_is_a_transmission_with_its_file_layout(tmp_path):
    r = annealed(100.0, 2000, StepLaw.pareto(1.0), seed=9)
    ds = r.to_dataset()
    for name in ("time_hist", "transmitted", "n_rays", "step_hist"):
        assert name in ds
    assert ds.attrs["walk"] == "annealed" and ds.attrs["law"] == "pareto"
    ds.to_netcdf(tmp_path / "a.nc", engine="h5netcdf")
    back = lg.Transmission.from_dataset(__import__("xarray").open_dataset(tmp_path / "a.nc", engine="h5netcdf"))
    assert back.transmitted == r.transmitted


@pytest.mark.parametrize("kw,name", [(dict(lx=0.0), "lx"), (dict(n_rays=0), "n_rays"), (dict(dim=4), "dim"),
                                     (dict(law="pareto"), "law"), (dict(injection="up"), "injection")])
def test_bad_input_names_the_parameter(kw, name):
    args = dict(lx=10.0, n_rays=10, law=StepLaw.pareto(1.0))
    args.update(kw)
    with pytest.raises(ValueError, match=name):
        annealed(args.pop("lx"), args.pop("n_rays"), args.pop("law"), **args)


def test_bad_laws_are_refused():
    with pytest.raises(ValueError, match="alpha"):
        StepLaw.pareto(0.0)
    with pytest.raises(ValueError, match="mean"):
        StepLaw.exponential(-1.0)
    with pytest.raises(ValueError, match="StepLengths or a Transmission"):
        StepLaw.measured([1.0, 2.0])


def test_cli_annealed(tmp_path):
    from click.testing import CliRunner

    from levyglass.cli import cli

    out = tmp_path / "a.nc"
    res = CliRunner().invoke(cli, ["annealed", "--lx", "100", "--rays", "2000", "--law", "pareto",
                                   "--alpha", "1.2", "--seed", "3", "--json", "-o", str(out)])
    assert res.exit_code == 0, res.output
    import json

    d = json.loads(res.output.strip().splitlines()[-1])
    assert d["n_rays"] == 2000 and d["seed"] == 3 and out.is_file()
    bad = CliRunner().invoke(cli, ["annealed", "--lx", "100", "--law", "pareto"])
    assert bad.exit_code != 0 and "--alpha" in (bad.output + str(bad.exception))
