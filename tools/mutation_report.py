"""Summarise a mutmut run (``make mutation``): per core module, how many mutants the tests killed.

Reads ``mutmut results --all true`` (run from the repository, after ``mutmut run``) and prints one
row per module and the surviving mutants by function, so that each can be killed by a test or
explained (``docs``: the closing note of issue 23 and ``tests/test_core_oracles.py``).
"""

from __future__ import annotations

import ast
import collections
import difflib
import re
import subprocess
import sys
from pathlib import Path

KILLED = {"killed", "timeout"}  # a mutant that makes the tests hang is caught too

#: Kinds of surviving mutant that change no result the core promises, recognised from the changed
#: line (original, mutant). Each is a reason, to be read with the mutant, not a verdict: the report
#: prints every survivor with its kind, "other" for those no rule describes.
KINDS = [
    ("dtype", "a dtype=float conversion dropped or set to None, on inputs that are already float arrays",
     lambda a, b: "dtype=float" in a and ("dtype=None" in b or "dtype=float" not in b)),
    ("errstate", "an np.errstate argument changed: it only silences floating-point warnings",
     lambda a, b: "errstate" in a),
    ("sort kind", "argsort's kind='stable' changed: NumPy reads the kind case-insensitively, and distinct keys "
     "sort the same whatever the algorithm", lambda a, b: 'kind="stable"' in a),
    ("einsum case", "einsum subscripts upper-cased: the same contraction",
     lambda a, b: "einsum" in a and a.lower() == b.lower()),
    ("slice end", "a slice end beyond the array's end: NumPy clips it", lambda a, b: ":1" in b and re.sub(r":1[23]\]", "]", a) ==
     re.sub(r":1[23]\]", "]", b) or re.sub(r"1:[23]\]", "]", a) == re.sub(r"1:[23]\]", "]", b)),
    ("convergence control", "the stopping test of the triangulation's shifted iteration, which converges in its "
     "first step on every input: only the number of iterations changes",
     lambda a, b: any(k in a for k in ("going", "QUADRATIC_STOP", "iteration ==", "sub_shift"))),
    ("precomputed argument", "a precomputed value the callee recomputes when it is not passed (transforms, "
     "world_transform)", lambda a, b: ("transforms" in a or "world_transform" in a) and
     ("None" in b or b.count(",") < a.count(","))),
    ("cache slot", "the name of a cached_property's slot: a miss recomputes the same value",
     lambda a, b: "__dict__[" in a),
    ("boundary equality", "< against <= (or > against >=) on a continuous quantity: differs only at exact equality",
     lambda a, b: a.replace("<=", "<").replace(">=", ">") == b.replace("<=", "<").replace(">=", ">")),
    ("unreachable raise", "an error no input reaches: RQ of a block with a positive determinant and positive "
     "diagonal is a proper rotation; a solve whose determinant passed the ray test is finite",
     lambda a, b: any(k in a for k in ("improper rotation", "triangulates to infinity"))),
    ("svd or lstsq option", "full_matrices/compute_uv of an SVD whose U is not used, or lstsq's rcond=None, "
     "NumPy's default", lambda a, b: _options_dropped(a) == _options_dropped(b)),
    ("spare column", "one more column allocated than the powers use, or the order of an empty exponent list",
     lambda a, b: "order + 1" in a and "order + 2" in b or "else 0" in a and "else 1" in b),
    ("unseen views", "the fill value or fast path of views a camera does not have, whose rows are then zeroed",
     lambda a, b: any(k in a for k in ("every = bool", "if every else", "seen = ~np.isnan"))),
    ("count dtype", "the dtype of a count of booleans: the same count", lambda a, b: "astype(int)" in a),
    ("message wording", "the case of a message's words, or XX around them, where the test checks the message's "
     "prefix (the argument it names) but not each word", lambda a, b: (a.startswith(('"', 'f"')) or "Error(" in a) and (
         re.sub(r'"XX(.*?)XX"', r'"\1"', b) == a or (b in (a.upper(), a.lower()) and "raise" not in a))),
]


def _options_dropped(line: str) -> str:
    """The line without the SVD/lstsq options that change no returned value used here."""
    line = re.sub(r"(full_matrices|compute_uv)=\w+|rcond=None", "", line)
    return re.sub(r"[\s,]+\)", ")", line).replace(" ", "")


def mutant_diffs(root: Path) -> dict[str, tuple[str, str]]:
    """Mutant name -> (original line, mutant line), from the trampolined sources mutmut writes in ``mutants/``."""
    out = {}
    for path in (root / "mutants" / "stereocal").glob("*.py"):
        lines = path.read_text(encoding="utf-8").splitlines()
        funcs = {n.name: lines[n.lineno - 1:n.end_lineno] for n in ast.walk(ast.parse("\n".join(lines)))
                 if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef))}
        for name, body in funcs.items():
            m = re.fullmatch(r"(.+)__mutmut_(\d+)", name)
            if not m or f"{m.group(1)}__mutmut_orig" not in funcs:
                continue
            orig = [line.replace(f"{m.group(1)}__mutmut_orig", "F") for line in funcs[f"{m.group(1)}__mutmut_orig"]]
            mut = [line.replace(name, "F") for line in body]
            changed = [line for line in difflib.ndiff(orig, mut) if line[:2] in ("- ", "+ ")]
            a = next((line[2:].strip() for line in changed if line.startswith("- ")), "")
            b = next((line[2:].strip() for line in changed if line.startswith("+ ")), "")
            module = path.stem
            out[f"stereocal.{module}.{m.group(1)}__mutmut_{m.group(2)}"] = (a, b)
    return out


def kind_of(a: str, b: str) -> str:
    """The first kind whose rule describes the change from line ``a`` to line ``b``, else "other"."""
    if a == b:
        return "other"
    return next((name for name, _, rule in KINDS if rule(a, b)), "other")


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
    diffs = mutant_diffs(Path.cwd()) if (Path.cwd() / "mutants").is_dir() else {}
    if diffs:
        kinds = collections.defaultdict(list)
        for name, status in found.items():
            if status == "survived" and name in diffs:
                kinds[kind_of(*diffs[name])].append(name)
        print("\nsurvivors by kind:")
        for name, reason, _ in KINDS + [("other", "no rule describes it: read the mutant", None)]:
            if kinds.get(name):
                print(f"  {name} ({len(kinds[name])}): {reason}")
        for name in sorted(kinds.get("other", [])):
            a, b = diffs[name]
            print(f"    {name.split('.', 1)[1]}:\n      - {a}\n      + {b}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
