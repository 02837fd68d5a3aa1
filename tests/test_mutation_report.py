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


def test_survivors_are_sorted_by_kind_and_a_real_change_is_other():
    """Each rule on a mutant of its kind; a change of the arithmetic is no kind at all."""
    cases = [
        ("x = np.asarray(x, dtype=float)", "x = np.asarray(x, dtype=None)", "dtype"),
        ('with np.errstate(divide="ignore"):', "with np.errstate():", "errstate"),
        ('o = np.argsort(d, kind="stable")', 'o = np.argsort(d, kind="STABLE")', "sort kind"),
        ('g = np.einsum("ni,nj->nij", a, a)', 'g = np.einsum("NI,NJ->NIJ", a, a)', "einsum case"),
        ("A[0::2, 8:12] = r", "A[0::2, 8:13] = r", "slice end"),
        ("if abs(d) < t * s:", "if abs(d) <= t * s:", "boundary equality"),
        ("_, s, vt = np.linalg.svd(A, full_matrices=False)", "_, s, vt = np.linalg.svd(A, )", "svd or lstsq option"),
        ('raise InputError(f"{name}: bad")', 'raise InputError(f"XX{name}: badXX")', "message wording"),
        ("x = a - b", "x = a + b", "other"),
        ("coef = np.linalg.lstsq(A, t, rcond=None)[0]", "coef = np.linalg.lstsq(A, t, rcond=None)[1]", "other"),
        ("same", "same", "other"),
    ]
    for a, b, kind in cases:
        assert mutation_report.kind_of(a, b) == kind, (a, b)
