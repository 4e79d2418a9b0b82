"""What the reference train's sourced yaw damper moves (docs/reproduction.md, "The reference
train at every speed"): the exported slices of configs/reproduce-reference-train.yaml
(docs/reproduction/reference-train/T<period>/) and, where run, of its 100-300 km/h columns
(configs/reproduce-reference-train-rest.yaml, rest-T<period>/) against the committed grid's
cases at the same speeds (docs/reproduction/cases/T<period>/), and the lower-speed check
(low-T0.9/).

Per period and speed: the cases' states, the per-case limit ratio new/dashpot (median with a
90 % record-bootstrap interval), the limit modes; then every claim of the reproduction
(research.reproduction.claims) recomputed on the grid with the new train's 350 and 400 km/h
cases in place of the dashpot's, where they exist, beside the committed verdicts.

With the K = 3 subset's 350 km/h column rerun (docs/reproduction/reference-train/noise-350/,
configs/reproduce-reference-train-noise.yaml) and, where run, its 150/250 km/h columns
(noise-low/, configs/reproduce-reference-train-noise-low.yaml): their cases against the committed K = 3 study's
(docs/reproduction/sensitivity/noise/absolute-none-0.02-4/, the stored definition) and that
study's claims under every measure definition (the column remeasured, no rerun:
reference-train/noise-350-defs/<definition>/), the ranking claims decided with the
realizations resampled (research.reproduction.definitions), with the new columns in place of
the old (reference-train/<column>-defs/<definition>/ holds a column remeasured).

    python -m research.vehicle.reference_train_compare remeasure out/reference-train/noise-350.h5 \\
        docs/reproduction
    python -m research.vehicle.reference_train_compare remeasure out/reference-train/noise-low.h5 \\
        docs/reproduction
    python -m research.vehicle.reference_train_compare docs/reproduction
"""

from __future__ import annotations

import json
import shutil
import sys
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from research.vehicle.reference_train_grid import case_key, read_rows, replace_rows

N_BOOT = 2000
SEED = 0


def _ratio_summary(pairs: list[tuple[float, float]]) -> dict[str, Any]:
    r = np.array([b / a for a, b in pairs if a > 0 and b > 0])
    if r.size == 0:
        return {"cases": 0}
    rng = np.random.default_rng(SEED)
    boot = np.median(r[rng.integers(0, r.size, (N_BOOT, r.size))], axis=1)
    return {
        "cases": int(r.size),
        "median_ratio": float(np.median(r)),
        "ci90": [float(np.quantile(boot, 0.05)), float(np.quantile(boot, 0.95))],
        "min_ratio": float(r.min()),
        "max_ratio": float(r.max()),
        "higher": int(np.sum(r > 1)),
        "lower": int(np.sum(r < 1)),
    }


def compare_slice(old_rows: list[dict[str, str]], new_rows: list[dict[str, str]]) -> list[dict]:
    old = {case_key(r): r for r in old_rows}
    out = []
    speeds = sorted({float(r["speed_kmh"]) for r in new_rows})
    for v in speeds:
        pairs: list[tuple[float, float]] = []
        states_old: dict[str, int] = {}
        states_new: dict[str, int] = {}
        modes_old: dict[str, int] = {}
        modes_new: dict[str, int] = {}
        for r in new_rows:
            if float(r["speed_kmh"]) != v:
                continue
            o = old[case_key(r)]
            states_old[o["state"]] = states_old.get(o["state"], 0) + 1
            states_new[r["state"]] = states_new.get(r["state"], 0) + 1
            if o["state"] == "done" and r["state"] == "done":
                pairs.append((float(o["limit_pga_g"]), float(r["limit_pga_g"])))
                modes_old[o["limit_mode"]] = modes_old.get(o["limit_mode"], 0) + 1
                modes_new[r["limit_mode"]] = modes_new.get(r["limit_mode"], 0) + 1
        out.append(
            {
                "speed_kmh": v,
                "period_s": float(new_rows[0]["period_s"]),
                "states_dashpot": states_old,
                "states_sourced": states_new,
                "limit_ratio": _ratio_summary(pairs),
                "modes_dashpot": modes_old,
                "modes_sourced": modes_new,
            }
        )
    return out


def merged_results(root: Path, new_dir: Path) -> Any:
    """The grid (``read_slices``) with the new cases in place of the dashpot's."""
    from research.reproduction.exports import read_slices

    with tempfile.TemporaryDirectory() as tmp:
        cases = Path(tmp) / "cases"
        shutil.copytree(root / "cases", cases)
        for sl in [*sorted(new_dir.glob("T*")), *sorted(new_dir.glob("rest-T*"))]:
            if (sl / "cases.csv").is_file():
                target = cases / sl.name.removeprefix("rest-") / "cases.csv"
                replace_rows(target, sl / "cases.csv", case_key)
        return read_slices(cases)


def one_train(root: Path, new_dir: Path) -> dict[str, Any] | None:
    """Every claim on the periods whose every speed has been rerun (the 350/400 km/h slice and
    the 100-300 km/h one both exported): on those periods alone, the sourced train's grid beside
    the dashpot's (the committed cases), so that no claim there mixes the trains."""
    from research.reproduction.claims import claims
    from research.vehicle.reference_train_grid import grids, one_train_periods

    names = one_train_periods(root)
    if not names:
        return None
    out: dict[str, Any] = {"periods_s": [float(n[1:]) for n in names]}
    with tempfile.TemporaryDirectory() as tmp:
        sourced, dashpot = grids(root, Path(tmp))
        for grid, res in (("dashpot", dashpot), ("sourced", sourced)):
            out[grid] = {
                c["id"]: {"value": c.get("value"), "ci90": c.get("ci90"), "verdict": c["verdict"]}
                for c in claims(res)
            }
    out["moved"] = [
        k
        for k, v in out["sourced"].items()
        if v["verdict"] != out["dashpot"].get(k, {}).get("verdict")
    ]
    return out


def merged_claims(root: Path, new_dir: Path) -> list[dict[str, Any]]:
    """The reproduction's claims on the grid with the new cases in place of the dashpot's."""
    from research.reproduction.claims import claims

    return claims(merged_results(root, new_dir))


def merged_leaders(root: Path, res: Any) -> list[dict[str, Any]]:
    """Per period and recommended band, the leader and the measures tied with it (all speeds
    and below 400 km/h) on the merged grid beside the committed ``leaders.json``."""
    from research.reproduction.claims import leaders

    committed = json.loads((root / "leaders.json").read_text())
    bands = [
        {"from_s": b["from_s"], "to_s": b["to_s"], "measure": b["rq_rank_measure"],
         "periods_s": b["periods_s"]}
        for b in committed.get("bands", [])
    ]  # fmt: skip
    new = leaders(res, bands)
    out = []
    for kind in ("periods", "bands"):
        for old_row, new_row in zip(committed.get(kind, []), new.get(kind, []), strict=True):
            where = (
                {"period_s": old_row["period_s"]}
                if kind == "periods"
                else {"band_s": [old_row["from_s"], old_row["to_s"]]}
            )
            for sel in ("all speeds", "below 400 km/h"):
                o, n = old_row.get(sel), new_row.get(sel)
                if o is None or n is None:
                    continue
                tied_o = [x["measure"] for x in o["tied"]]
                tied_n = [x["measure"] for x in n["tied"]]
                out.append(
                    {
                        **where,
                        "speeds": sel,
                        "leader_committed": o["leader"],
                        "leader": n["leader"],
                        "tied_committed": tied_o,
                        "tied": tied_n,
                        "leader_moved": o["leader"] != n["leader"],
                        "tied_set_moved": sorted(tied_o) != sorted(tied_n),
                    }
                )
    return out


def thresholds(root: Path, res: Any) -> list[dict[str, Any]]:
    """The limits of the paper's measures (HI 0.1–0.5 s, PSD 0.5–1.3 s, PD 1.3–1.9 s; the
    minimum over records and the median) per speed and period, committed and merged."""
    from research.reproduction.exports import read_slices
    from research.reproduction.paper import PAPER_BANDS
    from research.reproduction.stats import done_values

    old = read_slices(root / "cases")
    out = []
    for label, r in (("dashpot", old), ("merged", res)):
        v = done_values(r)
        for lo, hi, m in PAPER_BANDS:
            mi = list(r.measures).index(m)
            for k, t in enumerate(r.periods_s):
                if not lo - 1e-9 <= t <= hi + 1e-9:
                    continue
                for j, sp in enumerate(r.speeds_kmh):
                    x = v[:, j, k, mi]
                    x = x[np.isfinite(x)]
                    out.append(
                        {
                            "grid": label,
                            "measure": m,
                            "period_s": float(t),
                            "speed_kmh": float(sp),
                            "minimum": float(x.min()) if x.size else None,
                            "median": float(np.median(x)) if x.size else None,
                        }
                    )
    return out


#: the K = 3 subset's columns rerun with the sourced damper: the 350 km/h one
#: (configs/reproduce-reference-train-noise.yaml) and the 150/250 km/h ones
#: (configs/reproduce-reference-train-noise-low.yaml)
NOISE_COLUMNS = ("noise-350", "noise-low")


def _noise_exports(root: Path) -> dict[str, list[Path]]:
    """The K = 3 subset's columns with the sourced damper (``NOISE_COLUMNS``), per measure
    definition: the stored one's exports (reference-train/<column>/) and the others' remeasured
    exports (reference-train/<column>-defs/<label>/), where they exist."""
    from research.reproduction.definitions import STORED, definitions, label

    out: dict[str, list[Path]] = {}
    for d in definitions():
        name = label(*d)
        for column in NOISE_COLUMNS:
            folder = (
                root / "reference-train" / column
                if d == STORED
                else root / "reference-train" / f"{column}-defs" / name
            )
            if (folder / "cases.csv").is_file():
                out.setdefault(name, []).append(folder)
    return out


def _claimread_rows(
    merged: dict[str, Any], before_verdicts: dict[str, str]
) -> list[dict[str, Any]]:
    return [
        {
            "id": c["id"],
            "value": c.get("value"),
            "ci90": c.get("ci90"),
            "verdict": merged["verdicts"].get(c["id"], c.get("verdict")),
            "committed_verdict": before_verdicts.get(c["id"]),
            "moved": merged["verdicts"].get(c["id"], c.get("verdict"))
            != before_verdicts.get(c["id"]),
        }
        for c in merged["claims"]
    ]


def remeasure_noise(source: Path, root: Path) -> None:
    """Remeasure one of the K = 3 subset's rerun columns (``source``, its results file, e.g.
    out/reference-train/noise-350.h5) under every measure definition but the stored one
    (``rq remeasure``, no rerun) into ``source``'s folder/<stem>-defs/<label>.h5 and export each
    to ``root``/reference-train/<stem>-defs/<label>/ (skipping what exists)."""
    from research.reproduction.definitions import remeasure_all

    remeasure_all(
        source,
        source.parent / f"{source.stem}-defs",
        root / "reference-train" / f"{source.stem}-defs",
        include_stored=False,
    )


def noise_column(root: Path) -> dict[str, Any] | None:
    """The K = 3 subset's columns rerun with the sourced damper (``NOISE_COLUMNS``: 350 km/h,
    and 150/250 km/h where exported): per period and speed the chosen realizations' limit ratio
    against the committed K = 3 study's (stored definition), and, for every measure definition
    whose export exists, every claim with the new columns in place beside the committed
    verdicts (``claims``: the stored definition's; ``definitions``: each one's, with the
    ``columns`` merged, so a definition whose 150/250 km/h columns are not remeasured yet says
    so)."""
    from research.reproduction.definitions import STORED, label, reduce_definitions

    stored = label(*STORED)
    news = _noise_exports(root)
    committed_root = root / "sensitivity" / "noise"
    if stored not in news or not (committed_root / stored / "cases.csv").is_file():
        return None
    old_rows = read_rows(committed_root / stored / "cases.csv")
    new_rows = [r for folder in news[stored] for r in read_rows(folder / "cases.csv")]
    out: dict[str, Any] = {"columns": [f.name for f in news[stored]], "slices": []}
    for t in sorted({float(r["period_s"]) for r in new_rows}):
        out["slices"].extend(
            compare_slice(
                [r for r in old_rows if float(r["period_s"]) == t],
                [r for r in new_rows if float(r["period_s"]) == t],
            )
        )
    with tempfile.TemporaryDirectory() as tmp:
        for name, folders in news.items():
            work = Path(tmp) / name
            shutil.copytree(committed_root / name, work)
            for new in folders:
                replace_rows(work / "cases.csv", new / "cases.csv", case_key)
                replace_rows(
                    work / "realizations.csv",
                    new / "realizations.csv",
                    lambda r: (*case_key(r), int(r["realization"])),
                )
        merged = {d["label"]: d for d in reduce_definitions(Path(tmp))["definitions"]}
    before = {
        d["label"]: d["verdicts"]
        for d in json.loads((root / "definitions.json").read_text())["definitions"]
    }
    out["claims"] = _claimread_rows(merged[stored], before[stored])
    out["ranking"] = merged[stored]["ranking"]
    out["definitions"] = []
    for name in merged:
        rows = _claimread_rows(merged[name], before[name])
        out["definitions"].append(
            {
                "label": name,
                "columns": [_column(f) for f in news[name]],
                "claims": rows,
                "moved": [c["id"] for c in rows if c["moved"]],
            }
        )
    return out


def _column(folder: Path) -> str:
    """Which of ``NOISE_COLUMNS`` an export folder holds (reference-train/<column>/ or
    reference-train/<column>-defs/<label>/)."""
    return folder.name if folder.name in NOISE_COLUMNS else folder.parent.name.removesuffix("-defs")


def main(root: Path) -> dict[str, Any]:
    new_dir = root / "reference-train"
    doc: dict[str, Any] = {"slices": [], "low_speed_check": None, "claims": []}
    for sl in sorted(new_dir.glob("T*")):
        if (sl / "cases.csv").is_file():
            old = read_rows(root / "cases" / sl.name / "cases.csv")
            doc["slices"].extend(compare_slice(old, read_rows(sl / "cases.csv")))
    # the 100-300 km/h columns (configs/reproduce-reference-train-rest.yaml), where run
    doc["rest_slices"] = []
    for sl in sorted(new_dir.glob("rest-T*")):
        if (sl / "cases.csv").is_file():
            old = read_rows(root / "cases" / sl.name.removeprefix("rest-") / "cases.csv")
            doc["rest_slices"].extend(compare_slice(old, read_rows(sl / "cases.csv")))
    low = new_dir / "low-T0.9" / "cases.csv"
    if low.is_file():
        doc["low_speed_check"] = compare_slice(
            read_rows(root / "cases" / "T0.9" / "cases.csv"), read_rows(low)
        )
    if doc["slices"]:
        from research.reproduction.claims import claims
        from research.reproduction.figures import paper_limits_figure
        from research.vehicle.reference_train_grid import complete as grid_complete
        from research.vehicle.reference_train_grid import reduce_grid

        res = merged_results(root, new_dir)
        committed = {c["id"]: c for c in json.loads((root / "claims.json").read_text())}
        doc["leaders"] = merged_leaders(root, res)
        doc["thresholds"] = thresholds(root, res)
        rest = sorted({s["period_s"] for s in doc["rest_slices"]})
        if grid_complete(root):
            # one train at every period: the grid's own reduction and figures (its
            # figures/paper-limits.png is the merged figure); the document's blocks are written
            # once comparison.json is
            reduce_grid(root)
            (new_dir / "paper-limits.png").unlink(missing_ok=True)
        else:
            fig = paper_limits_figure(
                res,
                "the 350 and 400 km/h columns with crh2-liu2021-sditt-yaw, the rest crh2-liu2021"
                if not rest
                else "crh2-liu2021-sditt-yaw at 350-400 km/h, and at 100-300 km/h at T1 = "
                + ", ".join(f"{t:g}" for t in rest)
                + " s",
            )
            fig.savefig(new_dir / "paper-limits.png", dpi=110)
        for c in claims(res):
            old = committed.get(c["id"], {})
            doc["claims"].append(
                {
                    "id": c["id"],
                    "value": c.get("value"),
                    "ci90": c.get("ci90"),
                    "verdict": c.get("verdict"),
                    "committed_value": old.get("value"),
                    "committed_verdict": old.get("verdict"),
                    "moved": c.get("verdict") != old.get("verdict"),
                }
            )
    doc["periods_rerun_s"] = sorted({s["period_s"] for s in doc["slices"]})
    doc["one_train"] = one_train(root, new_dir)
    doc["noise_column"] = noise_column(root)
    return doc


if __name__ == "__main__":
    if len(sys.argv) == 4 and sys.argv[1] == "remeasure":
        remeasure_noise(Path(sys.argv[2]), Path(sys.argv[3]))
        sys.exit(0)
    root = Path(sys.argv[1] if len(sys.argv) > 1 else "docs/reproduction")
    out = main(root)
    (root / "reference-train" / "comparison.json").write_text(
        json.dumps(out, indent=1, ensure_ascii=False, default=float) + "\n", encoding="utf-8"
    )
    from research.vehicle.reference_train_grid import complete, update_document

    if complete(root):
        update_document(root.parent / "reproduction.md", root / "reference-train" / "grid", root)
    moved = [c["id"] for c in out["claims"] if c["moved"]]
    noise = out["noise_column"]
    noise_moved = None if noise is None else [c["id"] for c in noise["claims"] if c["moved"]]
    print(json.dumps({"periods_rerun_s": out["periods_rerun_s"], "claims_moved": moved,
                      "noise_column_claims_moved": noise_moved}))  # fmt: skip
