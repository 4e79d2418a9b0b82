"""Helper of scripts/reproduce.sh (`make reproduce`): write a period slice of the reference
study, or reduce the exported slices into docs/reproduction/ (railquake_cli.reduce.reproduction).

    python scripts/reproduce.py slice configs/reference.yaml 0.3 > out/reproduce/T0.3.yaml
    python scripts/reproduce.py reduce docs/reproduction
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from railquake_cli.reduce.reproduction import (
    REALIZATIONS_STUDY,
    read_export,
    read_sensitivities,
    read_slices,
    reduce_reproduction,
    slice_study_text,
    update_document,
)


def main(argv: list[str]) -> int:
    if len(argv) == 3 and argv[0] == "slice":
        sys.stdout.write(slice_study_text(Path(argv[1]).read_text(), float(argv[2])))
        return 0
    if len(argv) == 2 and argv[0] == "reduce":
        root = Path(argv[1])
        res = read_slices(root / "cases")
        k3 = root / "sensitivity" / REALIZATIONS_STUDY
        done = reduce_reproduction(
            res,
            root,
            sensitivities=read_sensitivities(root / "sensitivity"),
            realizations=read_export(k3) if (k3 / "cases.csv").is_file() else None,
        )
        doc = root.parent / "reproduction.md"
        if doc.is_file():
            update_document(
                doc, done["claims"], done["subsets"], done["sensitivity"], done["realizations"]
            )
        verdicts: dict[str, int] = {}
        for c in done["claims"]:
            verdicts[c["verdict"]] = verdicts.get(c["verdict"], 0) + 1
        print(json.dumps({"periods_s": res.periods_s.tolist(), "verdicts": verdicts}))
        return 0
    print(__doc__, file=sys.stderr)
    return 2


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
