"""`sh-opt experiment` says "1 figure" (it printed "1 figures"), "0 tables", "2 figures"."""

from __future__ import annotations

from types import SimpleNamespace

import pytest

from sh_opt.cli import main


@pytest.mark.parametrize(("n_tables", "n_figures", "said"), [
    (1, 1, "1 table, 1 figure"), (0, 2, "0 tables, 2 figures"), (3, 0, "3 tables, 0 figures"),
])
def test_the_closing_line_counts_in_the_singular_and_the_plural(
        tmp_path, monkeypatch, capsys, n_tables, n_figures, said):
    summary = tmp_path / "out" / "summary.md"

    def fake_run(name, out, **kwargs):
        summary.parent.mkdir()
        summary.write_text("# summary\n", encoding="utf-8")
        return SimpleNamespace(summary=summary, tables=[object()] * n_tables,
                               figures=[object()] * n_figures, wall_time_s=1.25, failures=[])

    monkeypatch.setattr("sh_opt.experiments.run", fake_run)
    assert main(["experiment", "paper-envs", "--out", str(summary.parent), "--quick"]) == 0
    last = capsys.readouterr().out.splitlines()[-1]
    assert last == f"wrote {summary}, {said} in 1.2 s"
