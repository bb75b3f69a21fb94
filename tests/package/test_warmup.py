"""First contact: the kernels compile at set-up, and a process that compiles says so once."""

import importlib.util
import io

from levyglass import _jitcache, _warmup
from levyglass.cli import main


def _fresh_kernel(tmp_path, name):
    src = tmp_path / f"{name}.py"
    src.write_text("from numba import njit\n\n@njit(cache=True)\ndef f(x):\n    return x + 1\n")
    spec = importlib.util.spec_from_file_location(name, src)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod.f


def test_a_compile_is_announced_once(monkeypatch, tmp_path):
    out = io.StringIO()
    monkeypatch.setattr(_jitcache, "_announcer", None)
    _jitcache.announce_compiles(stream=out)
    try:
        _fresh_kernel(tmp_path, "fresh_a")(1)
        _fresh_kernel(tmp_path, "fresh_b")(1)
        lines = [x for x in out.getvalue().splitlines() if x]
        assert len(lines) == 1 and "compiling" in lines[0] and "min" in lines[0]
    finally:
        from numba.core import event

        event.unregister("numba:compile", _jitcache._announcer)


def test_cached_kernels_and_bad_input_say_nothing(tmp_path, capsys):
    _warmup.warm_up()                                 # everything compiled and cached
    capsys.readouterr()                               # (the warm-up itself may have said so)
    assert main(["pack", "--alpha", "1", "--r-max", "3", "--rs", "4", "--aspect", "2", "--seed", "1",
                 "-o", str(tmp_path / "p.h5")]) == 0
    assert "compiling" not in capsys.readouterr().err
    assert main(["pack", "--alpha", "-1", "--r-max", "3", "-o", str(tmp_path / "q.h5")]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "compiling" not in err


def test_the_python_api_announces_a_compile_once(capsys):
    """Reaching a function of the public API registers the compile notice: the first kernel
    compiled in the process after that is announced on stderr, once, with the estimate."""
    import numba

    import levyglass as lg

    lg.transmit  # noqa: B018 - the lazy attribute registers the announcer
    assert _jitcache._announcer is not None
    _jitcache._announcer.said = False  # as in a fresh process
    capsys.readouterr()

    @numba.njit(cache=False)
    def _fresh(x):  # a kernel this process has never compiled
        return x * 3.5 + 1.25

    @numba.njit(cache=False)
    def _fresh2(x):
        return x * 1.5 - 2.0

    _fresh(2.0)
    _fresh2(3.0)
    err = capsys.readouterr().err
    assert err.count("levyglass: compiling the numba kernels this call needs") == 1
    assert "min for all of them" in err
