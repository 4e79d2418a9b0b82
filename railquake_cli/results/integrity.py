"""What the readers check before they trust a results file's data (docs/results-format.md,
"Integrity"): every stored dataset's kind and shape against its rule (``schema.DATASET_RULES``),
read through :func:`read_dataset`; damaged chunks (fletcher32, compression) and damaged digests;
the case states; and damaged stored values (±inf, NaN, negative limits, Q/P or measures). Each
problem is one line naming the file and what it holds (:class:`~railquake_cli.errors.ResultsError`,
exit 2); ``rq verify`` lists them all.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from railquake_cli.errors import ResultsError
from railquake_cli.results.schema import (
    CASE_CENSORED,
    CASE_DONE,
    DATASET_RULES,
    DIGEST_ATTR,
    NON_NEGATIVE_MEASURES_NAN_ALLOWED,
    STATE_NAMES,
    array_sha256,
    decode_text,
    layout_problem,
)

if TYPE_CHECKING:
    from railquake_cli.results.reader import StudyResults


def h5_message(exc: BaseException) -> str:
    return str(exc).splitlines()[0] if str(exc) else type(exc).__name__


def check_states(path: Path | str, state: NDArray[np.int8]) -> None:
    """ResultsError naming a case when ``state`` holds a code outside the known five (damage):
    such a case would be counted nowhere, and a resume would never redo it."""
    unknown = ~np.isin(state, list(STATE_NAMES))
    if unknown.any():
        i, j, k = (int(x[0]) for x in np.nonzero(unknown))
        raise ResultsError(
            f"{path}: cases/state holds {int(unknown.sum())} unknown state code(s) (e.g. "
            f"{int(state[i, j, k])} at record {i}, speed {j}, period {k}; known: "
            f"{', '.join(f'{c} {n}' for c, n in STATE_NAMES.items())}): the file is damaged; "
            "rerun the study with `rq run --fresh`"
        )


# -- integrity: damaged arrays and damaged values (docs/results-format.md, "Integrity") -------


def damage_reason(ds: Any) -> str:
    """Why a read of dataset ``ds`` failed: its fletcher32 checksum, or, in a file written
    before checksums, its compression (zlib's own check)."""
    if getattr(ds, "fletcher32", False):
        return "checksum mismatch"
    if getattr(ds, "compression", None):
        return "a compressed chunk does not decompress"
    return "unreadable"


def damaged_error(path: Path | str, name: str, why: str) -> ResultsError:
    """The one-line error for damaged data in array ``name`` of results file ``path``."""
    return ResultsError(
        f"{path}: damaged data in {name} ({why}); the file is damaged: `rq verify {path}` "
        "lists what is, restore it from a copy or rerun the study with `rq run --fresh`"
    )


def read_dataset(
    path: Path | str, ds: Any, sel: Any = (), sizes: Mapping[str, int] | None = None
) -> Any:
    """``ds[sel]`` (everything when ``sel`` is empty): the one read of a stored array.

    The dataset is checked against its rule first (:func:`check_dataset`: its kind of values
    and shape, ``schema.DATASET_RULES``; ``sizes`` as :func:`layout_sizes` gives them, read
    from the file when None), and a damaged chunk (a failed fletcher32 checksum, a chunk that
    does not decompress) is turned into a ResultsError naming the file and the array:
    ``OUT.h5: damaged data in cases/measures (checksum mismatch); ...``."""
    check_dataset(path, ds, sizes)
    try:
        return ds[sel] if sel != () else ds[()]
    except (OSError, RuntimeError):
        raise damaged_error(path, ds.name.lstrip("/"), damage_reason(ds)) from None


# -- the layout rule: every dataset's kind of values and shape (schema.DATASET_RULES) ----------

_SIZE_AXES = (
    ("record", "axes/record"),
    ("speed", "axes/speed_kmh"),
    ("period", "axes/period_s"),
    ("measure", "axes/measure"),
)


def _lookup(f: Any, name: str) -> Any:
    """The dataset ``name`` of the open file ``f`` (None: absent, or not a dataset)."""
    import h5py

    try:
        obj = f[name]
    except (KeyError, ValueError, TypeError):
        return None
    return obj if isinstance(obj, h5py.Dataset) else None


def layout_sizes(f: Any) -> dict[str, int]:
    """The sizes the datasets' rules name (``schema.LAYOUT_SIZES``) in the open results file
    ``f``: the lengths of its one-dimensional axes and its ``realizations`` attribute; a size
    that cannot be read is left out (the rule of the axis names it)."""
    sizes: dict[str, int] = {}
    for key, name in _SIZE_AXES:
        ds = _lookup(f, name)
        if ds is not None and len(ds.shape) == 1:
            sizes[key] = int(ds.shape[0])
    try:
        k = int(f.attrs.get("realizations", 1))
    except (TypeError, ValueError, OSError):
        k = 0
    if k >= 1:
        sizes["realization"] = k
    return sizes


def layout_error(path: Path | str, name: str, problem: str) -> ResultsError:
    """The one-line error for dataset ``name`` that breaks its rule (``schema.layout_problem``
    says how)."""
    return ResultsError(
        f"{path}: corrupt or incomplete railquake results file: {name} {problem}; "
        f"`rq verify {path}` lists what is damaged; restore it from a copy or rerun the study "
        "with `rq run --fresh`"
    )


def check_dataset(path: Path | str, ds: Any, sizes: Mapping[str, int] | None = None) -> None:
    """ResultsError naming the file, the dataset, what it holds and what is expected when the
    open dataset ``ds`` breaks its rule (``schema.DATASET_RULES``; ``sizes``: as
    :func:`layout_sizes`, read from its file when None). A dataset no rule names passes."""
    name = ds.name.lstrip("/")
    if name not in DATASET_RULES:
        return
    if sizes is None:
        sizes = layout_sizes(ds.file)
    problem = layout_problem(name, ds.dtype, tuple(ds.shape), sizes)
    if problem is not None:
        raise layout_error(path, name, problem)


def dataset(
    path: Path | str,
    f: Any,
    name: str,
    sizes: Mapping[str, int] | None = None,
    required: bool = True,
) -> Any:
    """The dataset ``name`` (``cases/state``) of the open results file ``f``, to read with
    :func:`read_dataset` (which checks its rule); a missing one is a ResultsError naming it
    (``required``) or None."""
    ds = _lookup(f, name)
    if ds is None:
        if not required:
            return None
        rule = DATASET_RULES.get(name)
        problem = (
            layout_problem(name, None, None, sizes if sizes is not None else layout_sizes(f))
            if rule is not None and rule.required
            else None
        ) or "is missing"
        raise layout_error(path, name, problem)
    return ds


def layout_problems(f: Any) -> list[tuple[str, str]]:
    """Every dataset of the open results file ``f`` that breaks its rule, or that the file must
    have and lacks: (name, what is wrong), in the order of ``schema.DATASET_RULES``."""
    sizes = layout_sizes(f)
    out: list[tuple[str, str]] = []
    for name in DATASET_RULES:
        try:
            ds = _lookup(f, name)
            problem = layout_problem(
                name,
                None if ds is None else ds.dtype,
                None if ds is None else tuple(ds.shape),
                sizes,
            )
        except (OSError, RuntimeError) as exc:  # the object's header itself is damaged
            problem = f"is unreadable ({h5_message(exc)})"
        if problem is not None:
            out.append((name, problem))
    return out


def check_layout(path: Path | str, f: Any | None = None) -> None:
    """ResultsError naming the first dataset of the results file ``path`` (open as ``f``, or
    opened here) that breaks its rule or is missing (:func:`layout_problems`)."""
    if f is None:
        from railquake_cli.results.reader import open_read

        with open_read(path) as opened:
            check_layout(path, opened)
        return
    problems = layout_problems(f)
    if problems:
        more = f" (and {len(problems) - 1} more)" if len(problems) > 1 else ""
        raise layout_error(path, problems[0][0], problems[0][1] + more)


def digest_problems(f: Any) -> list[str]:
    """The arrays written once at creation (``axes/*``, ``records/*``) whose contents no longer
    match their stored sha256 (or cannot be read): their names. Arrays without a stored digest
    (files from before digests) are not checked."""
    bad: list[str] = []
    for group in ("axes", "records"):
        try:
            names = list(f[group]) if group in f else []
        except (OSError, RuntimeError, KeyError, ValueError):
            bad.append(group)
            continue
        for name in names:
            try:
                ds = f[group][name]
                if DIGEST_ATTR not in ds.attrs:
                    continue
                ok = array_sha256(ds[()]) == decode_text(ds.attrs[DIGEST_ATTR])
            except (OSError, RuntimeError, KeyError, ValueError, TypeError, AttributeError):
                ok = False
            if not ok:
                bad.append(f"{group}/{name}")
    return bad


def check_digests(path: Path | str, f: Any) -> None:
    """ResultsError naming the first array of ``axes/`` or ``records/`` whose contents do not
    match its stored digest (:func:`digest_problems`)."""
    bad = digest_problems(f)
    if bad:
        raise damaged_error(path, bad[0], "checksum mismatch")


@dataclass(frozen=True)
class ValueProblem:
    """A stored value no computation may use: ``index`` (i, j, k) of the case, ``array`` (as in
    the file: ``cases/measures``), ``what`` (``PA = -inf``) and the case's state."""

    index: tuple[int, int, int]
    array: str
    what: str
    state: int


def _bad(values: NDArray[np.float64], finished: NDArray[np.bool_], nan_ok: bool) -> Any:
    bad = np.isinf(values) | (values < 0)
    if not nan_ok:
        bad |= np.isnan(values) & finished
    return bad


def value_problems(res: StudyResults, limit: int | None = None) -> list[ValueProblem]:
    """The stored values of ``res`` that are damage, not results (docs/results-format.md,
    "Integrity"): ±inf anywhere, a negative measure, limit or max Q/P (none can be negative),
    and NaN where a case must have a number: the limit of a done or censored case, the measures
    of a done case (``PD_rel``/``PV_rel`` excepted: a file may not know the relative motion).
    The same for every realization (K > 1) by its own state. At most ``limit`` problems (None:
    all)."""
    out: list[ValueProblem] = []
    state = res.state
    finished = np.isin(state, (CASE_DONE, CASE_CENSORED))
    done = state == CASE_DONE

    def add(mask: Any, array: str, describe: Any) -> bool:
        for idx in zip(*np.nonzero(mask), strict=True):
            ijk = (int(idx[0]), int(idx[1]), int(idx[2]))
            out.append(ValueProblem(ijk, array, describe(idx), int(state[ijk])))
            if limit is not None and len(out) >= limit:
                return True
        return False

    def num(x: float) -> str:
        return f"{x:g}"

    if add(
        _bad(res.limit_pga_g, finished, nan_ok=False),
        "cases/limit_pga_g",
        lambda idx: f"limit_pga_g = {num(res.limit_pga_g[tuple(idx)])}",
    ):
        return out
    if add(
        _bad(res.max_qp_at_limit, finished, nan_ok=True),
        "cases/max_qp_at_limit",
        lambda idx: f"max_qp_at_limit = {num(res.max_qp_at_limit[tuple(idx)])}",
    ):
        return out
    nan_ok = np.array([m in NON_NEGATIVE_MEASURES_NAN_ALLOWED for m in res.measures])
    mv = res.measure_values
    meas_bad = np.isinf(mv) | (mv < 0) | (np.isnan(mv) & done[..., None] & ~nan_ok)
    if add(
        meas_bad,
        "cases/measures",
        lambda idx: f"{res.measures[int(idx[3])]} = {num(mv[tuple(idx)])}",
    ):
        return out
    if res.realization_state is not None and res.realization_limit_pga_g is not None:
        rfin = np.isin(res.realization_state, (CASE_DONE, CASE_CENSORED))
        rdone = res.realization_state == CASE_DONE
        rl = res.realization_limit_pga_g
        if add(
            _bad(rl, rfin, nan_ok=False),
            "cases/realization_limit_pga_g",
            lambda idx: f"realization {int(idx[3])}: limit_pga_g = {num(rl[tuple(idx)])}",
        ):
            return out
        rm = res.realization_measures
        if rm is not None and rm.shape[-1] == len(res.measures):
            rbad = np.isinf(rm) | (rm < 0) | (np.isnan(rm) & rdone[..., None] & ~nan_ok)
            add(
                rbad,
                "cases/realization_measures",
                lambda idx: (
                    f"realization {int(idx[3])}: {res.measures[int(idx[4])]} = "
                    f"{num(rm[tuple(idx)])}"
                ),
            )
    return out


def describe_case(res: StudyResults, index: tuple[int, int, int]) -> str:
    """``record RSN953_a, speed 300 km/h, period 0.7 s`` of case ``index``."""
    i, j, k = index
    return (
        f"record {res.records[i].id}, speed {res.speeds_kmh[j]:g} km/h, period "
        f"{res.periods_s[k]:g} s"
    )


def check_values_of(res: StudyResults) -> None:
    """ResultsError naming the first damaged stored value of ``res`` (:func:`value_problems`)
    and how many there are: such values are refused, never averaged into a result."""
    problems = value_problems(res)
    if not problems:
        return
    p = problems[0]
    more = f" and {len(problems) - 1} more" if len(problems) > 1 else ""
    raise ResultsError(
        f"{res.path}: damaged value in {p.array}: {p.what} ({describe_case(res, p.index)}, "
        f"{STATE_NAMES.get(p.state, p.state)}){more}; a limit or measure is finite and >= 0: "
        f"`rq verify {res.path}` lists them; restore the file from a copy or rerun the study "
        "with `rq run --fresh`"
    )
