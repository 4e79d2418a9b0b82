"""HDF5 file of one ``rq simulate`` run (its summary and, when asked, the histories).

Layout: root attributes hold the summary (``max_qp``, ``criterion_exceeded``, ``time_of_max_s``,
``wheel_of_max``, ``record``, ``speed_kmh``, ``period_s``, ``pga_g``, ``window_s``, rq version);
datasets ``track_accel_mps2`` (attr ``dt_s``) and, under ``histories/``, ``time_s``, ``Q_N`` and
``P_N`` (samples × wheels, wheel order car-major, wheelset, then L/R, names in attr ``wheels``),
``wheel_rail_dy_m`` (samples × wheelsets), ``body_lateral_accel_mps2`` (samples × cars, absolute),
``secondary_lateral_deflection_m`` (samples × bogies, car-major: car body minus bogie at the
secondary suspension), ``ground_accel_mps2``.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from railquake_cli import __version__
from railquake_cli.files import write_atomically


def write_run(path: str | os.PathLike[str], result: Any, meta: dict[str, Any]) -> None:
    """Write a :class:`~railquake_cli.model.run.RunResult` and its case description."""

    def write(tmp: Path) -> None:
        with h5py.File(tmp, "w") as f:
            f.attrs["format"] = "railquake-run"
            f.attrs["rq_version"] = __version__
            for key in (
                "max_qp",
                "criterion_exceeded",
                "time_of_max_s",
                "wheel_of_max",
                "max_unloading",
                "max_wheelset_lateral_N",
                "steps",
                "nonconverged_steps",
                "stopped_early",
                "wall_s",
            ):
                f.attrs[key] = getattr(result, key)
            for key, value in meta.items():
                if value is not None:  # absent: not given (a run without a vertical)
                    f.attrs[key] = value
            d = f.create_dataset(
                "track_accel_mps2", data=result.track_accel_mps2, compression="gzip"
            )
            d.attrs["dt_s"] = result.track_dt_s
            d.attrs["unit"] = "m/s2"
            if result.histories is not None:
                g = f.create_group("histories")
                for key, value in result.histories.items():
                    g.create_dataset(key, data=np.asarray(value), compression="gzip")
                n_wheels = result.histories["Q_N"].shape[1]
                from railquake_cli.model.run_result import wheel_name

                g.attrs["wheels"] = [wheel_name(i) for i in range(n_wheels)]

    write_atomically(path, write)  # beside the target, renamed into place
