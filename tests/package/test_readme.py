"""The README's Python examples run as written (in a scratch directory)."""

import re
from pathlib import Path

README = Path(__file__).resolve().parents[2] / "README.md"


def _python_blocks():
    return re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)


def test_readme_python_examples_run(tmp_path, monkeypatch):
    blocks = _python_blocks()
    assert blocks, "no python block in README.md"
    monkeypatch.chdir(tmp_path)
    for code in blocks:
        ns = {}
        exec(compile(code, "README.md", "exec"), ns)  # noqa: S102 - the project's own README
    assert 1.0 < ns["fit"].z < 2.5 and (tmp_path / "pack.h5").is_file()


def test_the_readmes_quick_task_count_is_the_codes():
    """The README quotes the quick reproduction's task count; it must be what the code plans."""
    import re
    from pathlib import Path

    from levyglass.experiments.presets import get_scale, preset_ids
    from levyglass.experiments.reproduce import build_tasks

    text = (Path(__file__).resolve().parents[2] / "README.md").read_text(encoding="utf-8")
    m = re.search(r"`levyglass reproduce --scale quick` \(([\d  ,]+) tasks", text)
    assert m, "README: the quick reproduction's task count is not quoted"
    quoted = int(re.sub(r"[^\d]", "", m.group(1)))
    assert quoted == len(build_tasks(preset_ids(), get_scale("quick")))
