"""Execute the study's notebooks in order, in place, in fresh kernels.

Usage: python tools/run_notebooks.py [--output-dir DIR] [FOLDER_OR_NOTEBOOK ...]

With --output-dir the executed notebooks are written there instead of in
place (the full Monte Carlo run uses it, so that it never rewrites the
committed notebooks).

Timing metadata is not recorded, so a rerun changes a notebook only where an
output changed. Prints each notebook's wall time and the total.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import nbformat
from nbclient import NotebookClient


def notebooks(args: list[str]) -> list[Path]:
    paths: list[Path] = []
    for arg in args or ["notebooks"]:
        p = Path(arg)
        paths.extend(sorted(p.glob("[0-9]*.ipynb")) if p.is_dir() else [p])
    return paths


def main(argv: list[str]) -> int:
    out_dir = None
    if argv[:1] == ["--output-dir"]:
        out_dir, argv = Path(argv[1]), argv[2:]
        out_dir.mkdir(parents=True, exist_ok=True)
    total = time.perf_counter()
    for path in notebooks(argv):
        start = time.perf_counter()
        nb = nbformat.read(path, as_version=4)
        client = NotebookClient(nb, timeout=600, kernel_name="python3", record_timing=False,
                                resources={"metadata": {"path": str(path.parent)}})
        client.execute()
        nbformat.write(nb, out_dir / path.name if out_dir else path)
        print(f"{path}: executed in {time.perf_counter() - start:.1f} s", flush=True)
    print(f"all notebooks: {time.perf_counter() - total:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
