"""tools/mutation_report.py: the summary of a mutmut run, on a stand-in for mutmut's output."""

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tools"))

import mutation_report  # noqa: E402


def test_the_report_counts_killed_mutants_per_module(tmp_path, capsys):
    fake = tmp_path / "mutmut"
    fake.write_text("#!/bin/sh\ncat <<'END'\n"
                    "    stereocal.linear.x_fit_dlt__mutmut_1: killed\n"
                    "    stereocal.linear.x_fit_dlt__mutmut_2: survived\n"
                    "    stereocal.linear.x_fit_dlt__mutmut_3: timeout\n"
                    "    stereocal.correction.xǁPaperCameraǁoutside__mutmut_7: no tests\n"
                    "END\n", encoding="utf-8")
    fake.chmod(0o755)
    assert mutation_report.main(["report", str(fake)]) == 0
    out = capsys.readouterr().out
    assert "linear" in out and "66.7%" in out  # 2 of 3: a timeout counts as caught
    assert "correction.PaperCamera.outside: 7 (no tests)" in out
    assert "linear.fit_dlt: 2 (survived)" in out
    assert [line.split() for line in out.splitlines() if line.startswith("all")] == [["all", "4", "2", "1", "1", "50.0%"]]


def test_no_results_is_an_error(tmp_path, capsys):
    fake = tmp_path / "mutmut"
    fake.write_text("#!/bin/sh\ntrue\n", encoding="utf-8")
    fake.chmod(0o755)
    assert mutation_report.main(["report", str(fake)]) == 2
    assert "no mutmut results" in capsys.readouterr().err
