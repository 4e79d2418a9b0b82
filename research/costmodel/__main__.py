"""``python -m research.costmodel calibrate|validate``: see the package's docstring."""

from __future__ import annotations

import json
import sys


def main(argv: list[str]) -> int:
    if argv[:1] == ["calibrate"] and len(argv) == 1:
        from research.costmodel.calibrate import calibrate

        print(json.dumps(calibrate(), indent=1))
        return 0
    if argv[:1] == ["validate"] and len(argv) == 1:
        from research.costmodel.validate import validate

        print(json.dumps(validate(), indent=1))
        return 0
    print("usage: python -m research.costmodel calibrate|validate", file=sys.stderr)
    return 2


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
