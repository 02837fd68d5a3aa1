"""Execute the study's notebooks, in place, in fresh kernels, several at a time.

Usage: python tools/run_notebooks.py [--output-dir DIR] [--jobs N] [FOLDER_OR_NOTEBOOK ...]

With --output-dir the executed notebooks are written there instead of in
place (the full Monte Carlo run uses it, so that it never rewrites the
committed notebooks).

``--jobs`` notebooks run at once (default: the number of CPUs, at most 2). The
order still holds where it matters: a notebook that reads a table another one
writes (``study_path("data", "07_...")``) starts after that notebook has
finished, and a notebook whose metadata says ``"stereocal": {"run_alone": true}``
(the timings of appendix A2) runs with nothing else beside it, so that its
measurements are not those of a shared machine. A notebook's results do not
depend on what runs beside it.

Timing metadata is not recorded, so a rerun changes a notebook only where an
output changed. Prints each notebook's wall time and the total.
"""

from __future__ import annotations

import os
import re
import sys
import time
from concurrent.futures import FIRST_COMPLETED, ThreadPoolExecutor, wait
from pathlib import Path

import nbformat
from nbclient import NotebookClient

#: A table of the study read by a notebook: ``study_path("data", "07_held_out.csv")`` reads notebook 07's.
_READS = re.compile(r"""study_path\(\s*["']data["']\s*,\s*["']([0-9A]\d)_""")

#: The study's notebooks in a folder, in reading order: the numbered path (01_..., 02_...), then the
#: appendices (A1_..., A2_...).
PATTERNS = ("[0-9]*.ipynb", "A[0-9]*.ipynb")


def notebooks(args: list[str]) -> list[Path]:
    paths: list[Path] = []
    for arg in args or ["notebooks"]:
        p = Path(arg)
        paths.extend([q for pattern in PATTERNS for q in sorted(p.glob(pattern))] if p.is_dir() else [p])
    return paths


def _plan(paths: list[Path]) -> dict:
    """Per notebook: the notebooks (among ``paths``) it must wait for, and whether it runs alone."""
    plan = {}
    for path in paths:
        nb = nbformat.read(path, as_version=4)
        code = "\n".join(c.source for c in nb.cells if c.cell_type == "code")
        prefixes = set(_READS.findall(code))
        after = {p for p in paths if p != path and p.name.split("_", 1)[0] in prefixes}
        alone = bool(nb.metadata.get("stereocal", {}).get("run_alone", False))
        plan[path] = (nb, after, alone)
    return plan


def coalesce_streams(nb) -> None:
    """Join each cell's consecutive outputs of the same stream (stdout, stderr) into one, in place.

    The kernel sends what a cell prints in batches, flushed every 0.2 s: prints separated by a longer
    computation arrive as several outputs, and how many depends on the machine's speed. Joined, the
    saved notebook is the same from run to run (nbval compares the joined text too).
    """
    for cell in nb.cells:
        outputs = []
        for out in cell.get("outputs", []):
            prev = outputs[-1] if outputs else None
            if (out.get("output_type") == "stream" and prev is not None and prev.get("output_type") == "stream"
                    and prev.get("name") == out.get("name")):
                prev["text"] = prev["text"] + out["text"]
            else:
                outputs.append(out)
        if "outputs" in cell:
            cell["outputs"] = outputs


def _execute(path: Path, nb, out_dir: Path | None) -> float:
    start = time.perf_counter()
    client = NotebookClient(nb, timeout=600, kernel_name="python3", record_timing=False,
                            resources={"metadata": {"path": str(path.parent)}})
    client.execute()
    coalesce_streams(nb)
    nbformat.write(nb, out_dir / path.name if out_dir else path)
    return time.perf_counter() - start


def run(paths: list[Path], jobs: int, out_dir: Path | None) -> None:
    """Execute ``paths`` with at most ``jobs`` at once, in their order where :func:`_plan` says so."""
    plan = _plan(paths)
    waiting, done, running = list(paths), set(), {}
    with ThreadPoolExecutor(max_workers=jobs) as pool:
        while waiting or running:
            alone_running = any(plan[p][2] for p in running.values())
            for path in list(waiting):
                nb, after, alone = plan[path]
                if len(running) >= jobs or alone_running or (alone and running) or not after <= done:
                    continue
                waiting.remove(path)
                running[pool.submit(_execute, path, nb, out_dir)] = path
                alone_running = alone
            if not running:  # what is left waits for notebooks that are not in this run
                raise SystemExit(f"run_notebooks: {waiting[0]} reads the tables of a notebook that is not run")
            finished, _ = wait(running, return_when=FIRST_COMPLETED)
            for future in finished:
                path = running.pop(future)
                print(f"{path}: executed in {future.result():.1f} s", flush=True)
                done.add(path)


def main(argv: list[str]) -> int:
    out_dir, jobs = None, min(os.cpu_count() or 1, 2)
    while argv[:1] in (["--output-dir"], ["--jobs"]):
        if argv[0] == "--output-dir":
            out_dir = Path(argv[1])
            out_dir.mkdir(parents=True, exist_ok=True)
        else:
            jobs = int(argv[1])
        argv = argv[2:]
    total = time.perf_counter()
    run(notebooks(argv), max(1, jobs), out_dir)
    print(f"all notebooks: {time.perf_counter() - total:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
