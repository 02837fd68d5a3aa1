"""The command line the study's checking tools share: report what is wrong, or fix it.

``python tools/NAME.py`` prints each problem (or that there is none) and exits 1 if there is
any; ``python tools/NAME.py FLAG`` runs the fix instead. Used by ``glossary_links.py`` and
``exercises.py``.
"""

from __future__ import annotations

from typing import Callable


def check_or_fix(argv: list[str], flag: str, fix: Callable[[], None], problems: Callable[[], list[str]],
                 all_good: str) -> int:
    """Run ``fix`` when ``argv`` is ``[program, flag]``; otherwise print ``problems()`` (or
    ``all_good``) and return the exit status (1 if there are problems)."""
    if argv[1:] == [flag]:
        fix()
        return 0
    found = problems()
    print("\n".join(found) or all_good)
    return 1 if found else 0
