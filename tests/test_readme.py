"""The README is the front door: short, its Python quickstart runs, its commands are the CLI's,
its results table is the one ``scripts/results_table.py`` generates, and the docs it maps exist
inside the repository."""

from __future__ import annotations

import importlib.util
import re
import shlex
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
DOCS = sorted((ROOT / "docs").glob("*.md"))
NOT_OURS = {"docs/long_runs.md"}
"""A page another change writes: the README may link it before it exists."""


def _text(path: Path = README) -> str:
    return path.read_text(encoding="utf-8")


def _blocks(language: str, text: str | None = None) -> list[str]:
    return re.findall(rf"```{language}\n(.*?)```", _text() if text is None else text, re.S)


def _results_table():
    spec = importlib.util.spec_from_file_location("results_table", ROOT / "scripts" /
                                                  "results_table.py")  # fmt: skip
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_readme_is_short_and_opens_with_the_two_commands():
    lines = _text().splitlines()
    assert len(lines) <= 200
    assert max(len(line) for line in lines) <= 200
    head = "\n".join(lines[:40])
    assert "make demo" in head and "make test" in head


def test_the_python_quickstart_runs(tmp_path, monkeypatch, capsys):
    """The README's one Python block, as a user would paste it (a few seconds)."""
    [code] = _blocks("python")
    assert len(code.strip().splitlines()) <= 15
    monkeypatch.chdir(tmp_path)
    exec(compile(code, str(README), "exec"), {"__name__": "__readme__"})
    out = capsys.readouterr().out
    assert "True" in out and "bop19_average_recall" in out


def _cli_options() -> dict[str, set[str]]:
    import typer

    from ncf.app.cli import app

    group = typer.main.get_command(app)
    return {name: {opt for p in cmd.params for opt in (*p.opts, *p.secondary_opts)}
            for name, cmd in group.commands.items()}  # fmt: skip


def test_every_command_in_the_readme_and_the_usage_page_is_the_clis():
    options = _cli_options()
    texts = [_text(), _text(ROOT / "docs" / "usage.md")]
    checked = 0
    for text in texts:
        for block in _blocks("bash", text):
            for line in block.replace("\\\n", " ").splitlines():
                words = shlex.split(line.split("#", 1)[0].replace("[", " ").replace("]", " "))
                if len(words) < 2 or words[0] != "ncf" or words[1].startswith("-"):
                    continue
                assert words[1] in options, line
                unknown = {w.split("=")[0] for w in words[2:] if w.startswith("--")}
                unknown -= options[words[1]] | {"--help"}
                assert not unknown, (line, unknown)
                checked += 1
    assert checked >= 10


def test_the_results_tables_are_the_scripts_output():
    tables = _results_table()
    records = tables.load()
    assert tables.marked(_text(), "") == tables.summary_table(records)
    results = _text(ROOT / "docs" / "results.md")
    assert tables.marked(results, "per-draw") == tables.per_draw_table(records)


def test_a_record_that_disagrees_with_its_draws_is_refused():
    tables = _results_table()
    records = tables.load()
    records["rows"][0]["mean"]["NCF"] = 0.7
    with pytest.raises(ValueError, match="is not its draws'"):
        tables.summary_table(records)


@pytest.mark.parametrize("page", [README, *DOCS], ids=lambda p: p.name)
def test_links_point_to_files_inside_the_repository(page):
    text = _text(page)
    assert "../shared" not in text
    for target in re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", text):
        if re.match(r"[a-z]+://", target):
            continue
        path = (page.parent / target).resolve()
        assert path.is_relative_to(ROOT), (page.name, target)
        if str(path.relative_to(ROOT)) not in NOT_OURS:
            assert path.exists(), (page.name, target)
