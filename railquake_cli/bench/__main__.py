"""``python -m railquake_cli.bench standard|measures [OPTIONS]``: one benchmark, one JSON document.

``standard``: the standard train–bridge run and the machine (no options);
``measures``: the measures benchmark (``--repeats N``, ``--no-numpy-twin``). ``rq bench`` runs
both.
"""

from __future__ import annotations

import sys
from collections.abc import Callable

from railquake_cli.bench import measures, standard

PROG = "python -m railquake_cli.bench"


COMMANDS: dict[str, Callable[[list[str], str], None]] = {
    "standard": standard.main,
    "measures": measures.main,
}


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else list(argv)
    if args and args[0] in COMMANDS:
        COMMANDS[args[0]](args[1:], f"{PROG} {args[0]}")
        return 0
    usage = f"usage: {PROG} {{{','.join(COMMANDS)}}} [OPTIONS]\n\n" + __doc__.split("\n\n", 1)[1]
    if args and args[0] in ("-h", "--help"):
        print(usage)
        return 0
    print(usage, file=sys.stderr)
    return 2


if __name__ == "__main__":
    sys.exit(main())
