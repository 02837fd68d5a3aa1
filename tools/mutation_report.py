"""Summarise a mutmut run (``make mutation``): per core module, how many mutants the tests killed.

Reads ``mutmut results --all true`` (run from the repository, after ``mutmut run``) and prints one
row per module and the surviving mutants by function, so that each can be killed by a test or
explained (``docs``: the closing note of issue 23 and ``tests/test_core_oracles.py``).
"""

from __future__ import annotations

import collections
import re
import subprocess
import sys
from pathlib import Path

KILLED = {"killed", "timeout"}  # a mutant that makes the tests hang is caught too


def results(mutmut: str) -> dict[str, str]:
    out = subprocess.run([mutmut, "results", "--all", "true"], capture_output=True, text=True, check=True).stdout
    found = {}
    for line in out.splitlines():
        m = re.match(r"\s*(stereocal\.\S+): (.+)$", line)
        if m:
            found[m.group(1)] = m.group(2).strip()
    return found


def main(argv: list[str]) -> int:
    mutmut = argv[1] if len(argv) > 1 else str(Path(sys.executable).with_name("mutmut"))
    found = results(mutmut)
    if not found:
        print("mutation_report: no mutmut results (run `mutmut run` first)", file=sys.stderr)
        return 2
    by_module = collections.defaultdict(collections.Counter)
    survivors = collections.defaultdict(list)
    for name, status in found.items():
        module = name.split(".")[1]
        by_module[module][status] += 1
        if status not in KILLED:
            function = re.sub(r"__mutmut_\d+$", "", name.split(".", 2)[2]).lstrip("x").replace("ǁ", ".").strip("._")
            survivors[f"{module}.{function}"].append(f"{name.rsplit('_', 1)[-1]} ({status})")
    print(f"{'module':<15}{'mutants':>9}{'killed':>9}{'survived':>10}{'no tests':>10}{'killed %':>10}")
    total = collections.Counter()
    for module in sorted(by_module):
        c = by_module[module]
        total.update(c)
        n, k = sum(c.values()), sum(c[s] for s in KILLED)
        print(f"{module:<15}{n:>9}{k:>9}{c['survived']:>10}{c['no tests']:>10}{100 * k / n:>9.1f}%")
    n, k = sum(total.values()), sum(total[s] for s in KILLED)
    print(f"{'all':<15}{n:>9}{k:>9}{total['survived']:>10}{total['no tests']:>10}{100 * k / n:>9.1f}%")
    print("\nnot killed, by function (mutant numbers; `mutmut show <name>` shows one):")
    for function in sorted(survivors):
        print(f"  {function}: {', '.join(sorted(survivors[function], key=lambda s: int(s.split()[0])))}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
