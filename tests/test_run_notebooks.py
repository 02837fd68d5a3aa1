"""tools/run_notebooks.py: notebooks run two at a time, in their order where one reads another's tables."""

from __future__ import annotations

import importlib.util
import threading
import time
from pathlib import Path

import nbformat
import pytest

ROOT = Path(__file__).resolve().parents[1]
_SPEC = importlib.util.spec_from_file_location("run_notebooks", ROOT / "tools" / "run_notebooks.py")
run_notebooks = importlib.util.module_from_spec(_SPEC)
_SPEC.loader.exec_module(run_notebooks)


def test_the_plan_of_the_study():
    paths = run_notebooks.notebooks([str(ROOT / "notebooks"), str(ROOT / "notebooks" / "solutions")])
    plan = run_notebooks._plan(paths)
    by_name = {(p.parent.name, p.stem): v for p, v in plan.items()}
    assert not any(after for _, after, _ in plan.values())  # every notebook reads committed tables only
    assert [p for p, (_, _, alone) in plan.items() if alone] == [ROOT / "notebooks" / "A2_cost.ipynb"]  # timings
    assert not by_name[("notebooks", "05_where_it_works")][1]


def _notebook(folder: Path, name: str, code: str = "", alone: bool = False) -> Path:
    nb = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell(code)])
    if alone:
        nb.metadata["stereocal"] = {"run_alone": True}
    path = folder / f"{name}.ipynb"
    nbformat.write(nb, path)
    return path


def test_order_and_exclusive_runs_hold(tmp_path, monkeypatch):
    paths = [_notebook(tmp_path, "01_a"), _notebook(tmp_path, "02_b"), _notebook(tmp_path, "03_timing", alone=True),
             _notebook(tmp_path, "04_c"), _notebook(tmp_path, "05_reads", 'study_path("data", "04_c.csv")')]
    lock, running, events = threading.Lock(), set(), []

    def fake_execute(path, nb, out_dir):
        with lock:
            events.append(("start", path.stem, frozenset(running)))
            running.add(path.stem)
        time.sleep(0.05)
        with lock:
            running.discard(path.stem)
            events.append(("end", path.stem, frozenset(running)))
        return 0.05

    monkeypatch.setattr(run_notebooks, "_execute", fake_execute)
    run_notebooks.run(paths, 2, None)
    starts = {name: k for k, (what, name, _) in enumerate(events) if what == "start"}
    ends = {name: k for k, (what, name, _) in enumerate(events) if what == "end"}
    assert set(starts) == {p.stem for p in paths}
    assert max(len(others) for what, _, others in events if what == "start") == 1  # two at a time
    assert ends["04_c"] < starts["05_reads"]  # a reader waits for the writer
    assert not events[starts["03_timing"]][2] and all(  # the timing notebook runs alone
        "03_timing" not in others for what, _, others in events if what == "start")


def test_a_failing_notebook_fails_the_run(tmp_path):
    path = _notebook(tmp_path, "01_fails", "raise ValueError('no')")
    with pytest.raises(Exception, match="no"):
        run_notebooks.run([path], 2, tmp_path / "out")
