"""Write the study's canonical results table, or the README's findings from it.

Usage:
    python tools/findings.py [--master-seed S] [--jobs N]   # run every setting -> data/findings*.csv
    python tools/findings.py --readme                       # README's "What the study found" from the table
    python tools/findings.py --compare S                    # which verdicts differ between master seeds 0 and S

``make findings`` runs the first with master seed 0 (the committed table and its run tables), then with
master seed 1 (its rows only, ``data/findings_master1.csv``), then the README's findings.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

from stereocal.findings import load, statements_markdown, stated_ids, write_findings

README = Path(__file__).resolve().parents[1] / "README.md"
BEGIN, END = "<!-- findings: begin (tools/findings.py --readme writes this part) -->", "<!-- findings: end -->"


def readme_text(table) -> str:
    text = README.read_text(encoding="utf-8")
    head, rest = text.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    return f"{head}{BEGIN}\n{statements_markdown(table)}\n{END}{tail}"


def compare(master: int) -> int:
    a, b = load(0), load(master)
    changed = a.index[a["verdict"] != b.reindex(a.index)["verdict"]]
    stated = stated_ids()
    print(f"{len(changed)} of {len(a)} rows change verdict between master seeds 0 and {master}; "
          f"{len(set(changed) & stated)} of the {len(stated)} stated rows")
    for rid in changed:
        print(f"  {'STATED ' if rid in stated else ''}{rid}: {a.loc[rid, 'verdict']} -> {b.loc[rid, 'verdict']}")
    return 0


def main(argv: list[str]) -> int:
    if argv[:1] == ["--readme"]:
        README.write_text(readme_text(load()), encoding="utf-8")
        return 0
    if argv[:1] == ["--compare"]:
        return compare(int(argv[1]))
    master, jobs = 0, 2
    while argv:
        flag, value, argv = argv[0], int(argv[1]), argv[2:]
        if flag == "--master-seed":
            master = value
        elif flag == "--jobs":
            jobs = value
        else:
            raise SystemExit(f"findings: unknown option {flag}")
    start = time.perf_counter()
    rows = write_findings(master, jobs=jobs, progress=True)
    print(f"master seed {master}: {len(rows)} rows in {time.perf_counter() - start:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
