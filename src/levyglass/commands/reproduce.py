"""CLI: ``levyglass reproduce`` and ``levyglass presets`` (the paper's figures and tables)."""

from __future__ import annotations

import json

import click

from . import emit_json, output_dir
from .options import LazyChoice, out_option, seed_option
from .sweep import scheduler_options


#: Scale fields that hold a list (a single value becomes a one-element list).
_LIST_KEYS = ("r_max", "r_max_small_mfp", "geometry_alphas", "alpha_series")


def _parse_value(v: str):
    """A ``--set`` value: JSON (``20000``, ``1e5``, ``[10, 20]``, ``"free"``), else a
    comma-separated list of JSON values (``10,20,40``), else the bare string (``free``)."""
    try:
        return json.loads(v)
    except json.JSONDecodeError:
        pass
    if "," in v:
        vals = []
        for x in v.split(","):
            try:
                vals.append(json.loads(x))
            except json.JSONDecodeError:
                vals.append(x.strip())
        return vals
    return v.strip()


def _parse_set(items):
    """``--set rays=20000 --set r_max=10,20,40`` -> {"rays": 20000, "r_max": [10, 20, 40]}.

    Only parsing happens here; types and ranges are checked by :class:`Scale` itself, the
    same checks as for keyword overrides in Python."""
    out = {}
    for it in items:
        if "=" not in it:
            raise click.BadParameter(f"--set takes KEY=VALUE, got {it!r}")
        k, v = it.split("=", 1)
        k = k.strip()
        val = _parse_value(v)
        if k in _LIST_KEYS and not isinstance(val, list):
            val = [val]
        out[k] = val
    return out


def _ids(only):
    ids = []
    for o in only:
        ids += [x for x in o.replace(",", " ").split() if x]
    return ids or None


def register(cli, plot):
    @cli.command()
    @click.option("--scale", type=LazyChoice("levyglass.experiments.presets:SCALES"), default="quick",
                  show_default=True, help="quick: ~13 min on 2 cores; standard: ~2 h; headline: z(alpha) at the paper's "
                  "sizes, 10^6 rays (hours, resumable); paper: the paper's sizes and rays (a cluster).")
    @click.option("--only", multiple=True, metavar="ID", help="Preset id(s) to run (repeat or comma-separate); "
                  "see `levyglass presets`.")
    @out_option(directory=True, help="Output directory [default: results/SCALE].")
    @seed_option(help="Root seed (>= 0) [default: the scale's pinned seed].")
    @click.option("--alpha", "alphas", multiple=True, type=float, help="Override every preset's alpha list.")
    @click.option("--set", "sets", multiple=True, metavar="KEY=VALUE", help="Override a scale field (rays, r_max, ...).")
    @click.option("--show-config", is_flag=True, help="Print the resolved configuration and task count, run nothing.")
    @scheduler_options
    @click.pass_context
    def reproduce(ctx, scale, only, out, seed, alphas, sets, show_config, scheduler, workers,
                  security):
        """Rerun the paper's figures and tables and write a report with ours beside the paper's."""
        from ..experiments import reproduce as rp
        from ..experiments.presets import get_preset, get_scale, preset_ids

        ids = _ids(only)
        for pid in ids or []:
            get_preset(pid)
        overrides = _parse_set(sets)
        sc = get_scale(scale, **overrides)
        if show_config:
            ids = ids or list(sc.presets) or preset_ids()
            from ..experiments.cost import work_estimate

            tasks = rp.build_tasks(ids, sc, alpha=list(alphas) or None)
            est = work_estimate(tasks)
            emit_json({"scale": sc.to_dict(), "presets": ids, "alpha": list(alphas) or None,
                       "n_tasks": len(tasks), "tasks_by_kind": {k: sum(t.kind == k for t in tasks)
                                                                for k in sorted({t.kind for t in tasks})},
                       "estimated_cpu_hours": round(est.seconds / 3600, 2),
                       "estimated_cpu_hours_by_kind": {k: round(v / 3600, 2)
                                                       for k, v in sorted(est.by_kind.items())}})
            return
        if out is None:
            output_dir(ctx, click.Option(["--out"]), f"results/{scale}")
        res = rp.reproduce(scale, only=ids, out=out or f"results/{scale}", seed=seed, scheduler=scheduler, security=security,
                           n_workers=workers, progress=not ctx.obj.get("quiet"),
                           alpha=list(alphas) or None, **overrides)
        click.echo(f"report: {res.report}")
        bad = [k for k, (v, ok) in res.checks.items() if not ok]
        if bad:
            click.echo(f"headline checks that did not hold: {len(bad)} of {len(res.checks)}", err=True)

    @cli.command()
    @click.option("--json", "as_json", is_flag=True, help="One JSON object.")
    def presets(as_json):
        """List the presets: one per figure and table of the paper."""
        from ..experiments.presets import PRESETS, preset_ids

        if as_json:
            emit_json({pid: {"kind": PRESETS[pid].kind, "title": PRESETS[pid].title,
                             "what": PRESETS[pid].what} for pid in preset_ids()})
            return
        for pid in preset_ids():
            p = PRESETS[pid]
            click.echo(f"{pid:24s} {p.kind:6s} {p.title}")
