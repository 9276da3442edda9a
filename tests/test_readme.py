"""The README's library section runs as written (from a folder where data/fixtures is found)."""

import re

from conftest import ROOT


def library_snippets() -> list[str]:
    text = (ROOT / "README.md").read_text()
    section = text[text.index("## Library") :]
    section = section[: section.index("\n## ", 1)]
    return re.findall(r"```python\n(.*?)```", section, flags=re.S)


def test_readme_library_section_runs(tmp_path, monkeypatch, capsys):
    snippets = library_snippets()
    assert len(snippets) == 2
    (tmp_path / "data").symlink_to(ROOT / "data")
    monkeypatch.chdir(tmp_path)
    namespace: dict = {}
    for snippet in snippets:
        exec(compile(snippet, "README.md", "exec"), namespace)
    printed = capsys.readouterr().out
    assert "d_S" in printed and "leave-one-out 1-NN accuracy" in printed
    assert (tmp_path / "hop_on_walk.bvh").is_file()
    assert namespace["loop"].converged and namespace["half"].frame_count > 2
