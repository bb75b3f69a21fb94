"""The 3D study of the reproduction (ext:3d, ext:3d_collapse): its tasks pack spheres, the
2D tasks are the ones they were, and the analysis answers with numbers."""

from __future__ import annotations

from levyglass.experiments.presets import Series, get_preset, get_scale
from levyglass.experiments.reproduce.plan import build_tasks


def test_the_3d_tasks_pack_spheres_and_the_2d_keys_do_not_change():
    sc = get_scale("quick")
    tasks = build_tasks(["ext:3d", "ext:3d_collapse"], sc)
    packs = [t.params["pack"] for t in tasks]
    assert packs and all(p["dim"] == 3 and p["aspect"] == 2.0 for p in packs)
    kinds = {t.kind for t in tasks}
    assert kinds == {"transmit", "geometry", "spread"}
    # the periodic box of the 3D spread series is the series' largest size, not the 2D box
    spread = [t for t in tasks if t.kind == "spread"]
    assert {t.params["pack"]["r_max"] for t in spread} == {20.0}
    # a 2D series carries no dim: its keys and seeds are those of every earlier store
    flat = Series(kind="transmit", alpha=1.0)
    assert "dim" not in flat.pack_params(10, sc)
    two_d = build_tasks(["fig:T_L_scale"], sc)
    assert all("dim" not in t.params["pack"] and "dim" not in t.key for t in two_d)
    assert "3D spheres" in get_preset("ext:3d").series(sc)[0].label()
