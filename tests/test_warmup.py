"""First contact: the kernels compile at set-up, and a command that must compile says so."""

from levyglass import _warmup
from levyglass.cli import main


def test_warm_up_leaves_every_entry_kernel_cached():
    _warmup.warm_up()
    assert not _warmup.cold()


def test_a_cold_cache_is_announced_in_one_line(monkeypatch, tmp_path, capsys):
    monkeypatch.setattr(_warmup, "cold", lambda: True)
    assert main(["presets"]) == 0                    # runs no kernel: nothing said
    assert "compiling" not in capsys.readouterr().err
    assert main(["pack", "--alpha", "1", "--r-max", "3", "--rs", "4", "--aspect", "2", "--seed", "1",
                 "-o", str(tmp_path / "p.h5")]) == 0
    err = capsys.readouterr().err
    lines = [x for x in err.splitlines() if "compiling" in x]
    assert len(lines) == 1 and "min" in lines[0]


def test_cold_sees_a_kernel_never_compiled(monkeypatch, tmp_path):
    import importlib.util

    src = tmp_path / "fresh_kernel.py"
    src.write_text("from numba import njit\n\n@njit(cache=True)\ndef f(x):\n    return x + 1\n")
    spec = importlib.util.spec_from_file_location("fresh_kernel", src)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    monkeypatch.setattr(_warmup, "_entry_kernels", lambda: [mod.f])
    assert _warmup.cold()
    mod.f(1)                                          # compiled and cached now
    assert not _warmup.cold()
