"""``sh_opt.warm_up`` / ``sh-opt warm-up``: every step runs its public entry point and reports."""

import json

from sh_opt.cli import main
from sh_opt.warmup import STEPS, WarmUpReport, warm_up


def test_warm_up_runs_every_step_and_reports_its_seconds(capsys):
    lines: list[str] = []
    report = warm_up(progress=lines.append)
    assert isinstance(report, WarmUpReport)
    assert list(report.steps) == [name for name, _ in STEPS]
    assert all(s > 0 for s in report.steps.values())
    assert report.runtime_s == sum(report.steps.values())
    assert len(lines) == 2 * len(STEPS) and lines[0] == "warm-up: exact solver ..."
    assert main(["warm-up", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out["steps"]) == set(report.steps) and out["runtime_s"] > 0
