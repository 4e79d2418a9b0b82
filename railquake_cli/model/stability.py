"""Linear stability (hunting) of one car on rigid, smooth, straight track, and vehicle modes.

The wheel–rail forces of DESIGN.md §2.2 are linearised about the centred static state
(:func:`railquake_cli.model.vehicle.static_equilibrium`, every wheel at P0, δ0). Per wheelset
[y, z, φ, ψ], left wheel L at y = +b0 (side s = +1), right wheel R at y = −b0 (s = −1), speed V,
nominal radius r0, conicity λ::

    ξx_s = −s·(λ·y/r0 + b0·ψ̇/V)          longitudinal creepage
    ξy   = (ẏ + r0·φ̇)/V − ψ               lateral creepage (both wheels)
    ξsp  = ψ̇/V                            spin creepage
    Fx = −f11·ξx,   Fy = −f22·ξy − f23·ξsp,   Mz = f23·ξy − f33·ξsp     (Kalker, no saturation)
    P_s = P0 + k_H·(δ_s − δ0),  k_H = 1.5·P0/δ0,  δ_s = −z − s·b0·φ + s·λ·y
    lateral component of the normal force on the wheel: −s·λ·P_s

Each wheel's force (Fx, Fy − s·λ·P_s, P_s) acts at its contact point (0, s·b0, −r0) from the
wheelset centre (as the time-domain contact routine applies it), and Mz about z. The
generalised forces on [y, z, φ, ψ] are therefore::

    Q_y = Fy_tot,  Q_z = P,  Q_φ = s·b0·P + r0·Fy_tot,  Q_ψ = −s·b0·Fx + Mz.

With them, ``M q̈ + (C + C_wr) q̇ + (K + K_wr) q = 0`` and the 62×62 state matrix
``A = [[0, I], [−M⁻¹(K + K_wr), −M⁻¹(C + C_wr)]]``. The car is unstable at V if any eigenvalue of
A has a positive real part; the critical speed is the lowest such V (grid scan, then bisection).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg
from numpy.typing import NDArray

from railquake_cli.errors import ParameterError
from railquake_cli.model.creep import KalkerCoefficients, static_creep_coefficients
from railquake_cli.model.params import ContactParams, TrainParams
from railquake_cli.model.vehicle import CarModel, build_car, static_equilibrium

UNSTABLE_RE_TOL = 1e-6
"""An eigenvalue counts as unstable when its real part exceeds this [1/s]."""


@dataclass(frozen=True)
class LinearCar:
    """Everything the linearised car needs besides the speed."""

    car: CarModel
    train: TrainParams
    contact: ContactParams
    creep: KalkerCoefficients
    wheel_load_N: NDArray[np.float64]  # (4, 2) static P
    compression_m: NDArray[np.float64]  # (4, 2) static δ


def linear_car(
    train: TrainParams, contact: ContactParams, creep: KalkerCoefficients | None = None
) -> LinearCar:
    """Build the car, its static state and (unless given) the static creep coefficients."""
    car = build_car(train)
    contact.validate()
    st = static_equilibrium(car, train, contact)
    return LinearCar(
        car=car,
        train=train,
        contact=contact,
        creep=creep if creep is not None else static_creep_coefficients(train, contact),
        wheel_load_N=st.wheel_load_N,
        compression_m=st.compression_m,
    )


def wheel_rail_matrices(
    lin: LinearCar, speed_mps: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Linearised wheel–rail stiffness and damping (31×31), to be *added* to the car's K and C."""
    if not (math.isfinite(speed_mps) and speed_mps > 0):
        raise ParameterError(f"stability: speed = {speed_mps!r} m/s: must be > 0")
    V = speed_mps
    r0 = lin.train.wheel_radius_m
    b0 = lin.contact.half_contact_distance_m
    lam = lin.contact.conicity
    f11, f22, f23, f33 = lin.creep.f11, lin.creep.f22, lin.creep.f23, lin.creep.f33
    n = lin.car.n_dof
    K = np.zeros((n, n))
    C = np.zeros((n, n))
    # local columns: y, z, phi, psi ; force rows: Fx, Fy, Fz, Mz
    for w in range(4):
        idx = lin.car.wheelset_dofs[w]
        for side, s in ((0, 1.0), (1, -1.0)):
            kH = 1.5 * lin.wheel_load_N[w, side] / lin.compression_m[w, side]
            Kf = np.zeros((4, 4))
            Cf = np.zeros((4, 4))
            # longitudinal creep force Fx = f11·s·(λ y/r0 + b0 ψ̇/V)
            Kf[0, 0] = f11 * s * lam / r0
            Cf[0, 3] = f11 * s * b0 / V
            # lateral creep force −f22 ξy − f23 ξsp
            Cf[1, 0] = -f22 / V
            Cf[1, 2] = -f22 * r0 / V
            Kf[1, 3] = f22
            Cf[1, 3] = -f23 / V
            # normal force P = kH·Δδ and its lateral component −s·λ·P
            ddelta = np.array([s * lam, -1.0, -s * b0, 0.0])
            Kf[2, :] = kH * ddelta
            Kf[1, :] += -s * lam * kH * ddelta
            # spin moment Mz = f23 ξy − f33 ξsp
            Cf[3, 0] = f23 / V
            Cf[3, 2] = f23 * r0 / V
            Kf[3, 3] = -f23
            Cf[3, 3] = -f33 / V
            # generalised forces Q = Gm @ [Fx, Fy, Fz, Mz]
            Gm = np.array(
                [
                    [0.0, 1.0, 0.0, 0.0],
                    [0.0, 0.0, 1.0, 0.0],
                    [0.0, r0, s * b0, 0.0],
                    [-s * b0, 0.0, 0.0, 1.0],
                ]
            )
            K[np.ix_(idx, idx)] -= Gm @ Kf
            C[np.ix_(idx, idx)] -= Gm @ Cf
    return K, C


def state_matrix(
    lin: LinearCar, speed_kmh: float, series_stiffness: Mapping[str, float] | None = None
) -> NDArray[np.float64]:
    """The first-order state matrix of the linearised car at ``speed_kmh``: 62×62, or, with
    ``series_stiffness`` (element-name prefix → k_s [N/m], e.g. ``{"antiyaw": 8.82e6}``), with one
    more state per matching damper: its force F_e, a Maxwell element of the element's damping c_e
    (a law linearised at its first slope) in series with k_s::

        M q̈ + (C − Σ c_e g_e g_eᵀ + C_wr) q̇ + (K + K_wr) q + Σ g_e F_e = 0
        Ḟ_e = k_s (g_eᵀ q̇ − F_e / c_e)

    (g_e the element's elongation row, ``Assembly.element_vector``). The car's own damper
    elements (``CarModel.maxwell``) enter the same way, each linearised at its law's first slope
    (below its blow-off). Without either the matrix is the dashpot model's, unchanged."""
    Kw, Cw = wheel_rail_matrices(lin, speed_kmh / 3.6)
    M = lin.car.M
    Minv = np.diag(1.0 / np.diag(M))
    n = M.shape[0]
    # the car's own damper elements (train.yaw_damper and the like: not in C), each linearised
    # at its law's first slope, then the dashpots that ``series_stiffness`` turns into ones
    own = [
        (el.g, el.damper.law.slopes_Nspm[0], float(el.damper.series_stiffness_Npm or math.inf))
        for el in lin.car.maxwell
    ]
    if not series_stiffness and not own:
        A = np.zeros((2 * n, 2 * n))
        A[:n, n:] = np.eye(n)
        A[n:, :n] = -Minv @ (lin.car.K + Kw)
        A[n:, n:] = -Minv @ (lin.car.C + Cw)
        return A
    extra = maxwell_elements(lin.car, series_stiffness) if series_stiffness else []
    C = lin.car.C.copy()
    for g, c_e, _k in extra:
        C -= c_e * np.outer(g, g)
    els = own + extra
    m = len(els)
    G = np.zeros((n, m))
    for e, (g, _c, _k) in enumerate(els):
        G[:, e] = g
    k = np.array([x[2] for x in els])
    c = np.array([x[1] for x in els])
    A = np.zeros((2 * n + m, 2 * n + m))
    A[:n, n : 2 * n] = np.eye(n)
    A[n : 2 * n, :n] = -Minv @ (lin.car.K + Kw)
    A[n : 2 * n, n : 2 * n] = -Minv @ (C + Cw)
    A[n : 2 * n, 2 * n :] = -Minv @ G
    A[2 * n :, n : 2 * n] = k[:, None] * G.T
    A[2 * n :, 2 * n :] = np.diag(-k / c)
    return A


def maxwell_elements(
    car: CarModel, series_stiffness: Mapping[str, float]
) -> list[tuple[NDArray[np.float64], float, float]]:
    """(g_e, c_e, k_s) of every damper element whose name starts with a key of
    ``series_stiffness`` (``antiyaw``, ``secondary``, ``primary``, or a longer prefix such as
    ``secondary.bogie0``); a prefix that matches no damper is refused."""
    out: list[tuple[NDArray[np.float64], float, float]] = []
    for prefix, k in series_stiffness.items():
        if not (math.isfinite(k) and k > 0):
            raise ParameterError(f"stability: series stiffness of {prefix!r} = {k!r}: must be > 0")
        hits = [
            e for e in car.assembly.elements if e.name.startswith(prefix) and e.damping_Nspm > 0
        ]
        if not hits:
            raise ParameterError(f"stability: {prefix!r} names no damper of the car")
        out.extend((car.assembly.element_vector(e), e.damping_Nspm, float(k)) for e in hits)
    return out


def eigenvalues(
    lin: LinearCar, speed_kmh: float, series_stiffness: Mapping[str, float] | None = None
) -> NDArray[np.complex128]:
    """Eigenvalues of the state matrix at ``speed_kmh`` [1/s]."""
    A = state_matrix(lin, speed_kmh, series_stiffness)
    return np.asarray(np.linalg.eigvals(A), dtype=np.complex128)


def max_real_part(
    lin: LinearCar, speed_kmh: float, series_stiffness: Mapping[str, float] | None = None
) -> float:
    """Largest real part of the eigenvalues at ``speed_kmh`` [1/s] (> 0: unstable)."""
    return float(np.max(eigenvalues(lin, speed_kmh, series_stiffness).real))


@dataclass(frozen=True)
class CriticalSpeed:
    """Result of :func:`critical_speed`."""

    speed_kmh: float  # math.inf when stable up to v_max
    frequency_hz: float  # of the mode that loses stability (nan if none)
    dominant_dofs: tuple[str, ...]  # largest components of that mode's displacement shape
    scan_kmh: NDArray[np.float64]
    scan_max_real: NDArray[np.float64]
    min_damping_ratio: NDArray[np.float64]  # least damping ratio of oscillatory modes per speed


def _min_damping(ev: NDArray[np.complex128]) -> float:
    osc = ev[np.abs(ev.imag) > 1e-6]
    if osc.size == 0:
        return math.nan
    return float(np.min(-osc.real / np.abs(osc)))


def critical_speed(
    train: TrainParams,
    contact: ContactParams,
    v_max: float = 600.0,
    v_min: float = 10.0,
    step_kmh: float = 10.0,
    tol_kmh: float = 0.1,
    creep: KalkerCoefficients | None = None,
    series_stiffness: Mapping[str, float] | None = None,
) -> CriticalSpeed:
    """Lowest speed in [v_min, v_max] km/h with an eigenvalue of positive real part.

    Scans a grid of ``step_kmh``, then bisects between the last stable and the first unstable
    grid speed to ``tol_kmh``. ``series_stiffness``: dampers as Maxwell elements
    (:func:`state_matrix`).
    """
    if not (0 < v_min < v_max):
        raise ParameterError(f"critical_speed: need 0 < v_min < v_max (got {v_min}, {v_max})")
    lin = linear_car(train, contact, creep)
    grid = np.arange(v_min, v_max + 0.5 * step_kmh, step_kmh)
    grid = grid[grid <= v_max + 1e-9]
    mr = np.empty(grid.size)
    md = np.empty(grid.size)
    first_bad = None
    for i, v in enumerate(grid):
        ev = eigenvalues(lin, float(v), series_stiffness)
        mr[i] = float(np.max(ev.real))
        md[i] = _min_damping(ev)
        if first_bad is None and mr[i] > UNSTABLE_RE_TOL:
            first_bad = i
    if first_bad is None:
        return CriticalSpeed(math.inf, math.nan, (), grid, mr, md)
    if first_bad == 0:
        v_crit = float(grid[0])
    else:
        lo, hi = float(grid[first_bad - 1]), float(grid[first_bad])
        while hi - lo > tol_kmh:
            mid = 0.5 * (lo + hi)
            if max_real_part(lin, mid, series_stiffness) > UNSTABLE_RE_TOL:
                hi = mid
            else:
                lo = mid
        v_crit = hi
    A = state_matrix(lin, v_crit, series_stiffness)
    ev, vec = np.linalg.eig(A)
    k = int(np.argmax(ev.real))
    shape = np.abs(vec[: lin.car.n_dof, k]) * np.sqrt(np.diag(lin.car.M))
    top = np.argsort(shape)[::-1][:4]
    return CriticalSpeed(
        speed_kmh=v_crit,
        frequency_hz=float(abs(ev[k].imag) / (2 * math.pi)),
        dominant_dofs=tuple(lin.car.dof_names[i] for i in top),
        scan_kmh=grid,
        scan_max_real=mr,
        min_damping_ratio=md,
    )


def critical_speed_kmh(
    train: TrainParams, contact: ContactParams, v_max: float = 600.0, **kwargs: float
) -> float:
    """Linear critical (hunting) speed [km/h]; ``math.inf`` if stable up to ``v_max``."""
    return critical_speed(train, contact, v_max=v_max, **kwargs).speed_kmh  # type: ignore[arg-type]


# --------------------------------------------------------------------------------------------
# Vehicle modes
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Mode:
    """One natural mode of the (reduced) car: undamped frequency and modal damping ratio."""

    name: str  # e.g. "body bounce", "body lower sway", "bogies yaw (anti-phase)"
    body: str  # "body", "bogies", "bogie0" or "bogie1"
    frequency_hz: float  # undamped natural frequency √(λ)/2π of K φ = ω² M φ
    damping_ratio: float  # modal: φᵀCφ / (2ω·φᵀMφ) (may exceed 1: overdamped)
    participation: dict[str, float]  # mass-weighted share φ_i²·M_ii / Σ of each DOF


_DOF_WORD = {"y": "lateral", "z": "bounce", "phi": "roll", "psi": "yaw", "theta": "pitch"}


def _dof_shares(part: dict[str, float], bodies: Sequence[str]) -> dict[str, float]:
    out: dict[str, float] = {}
    for name, v in part.items():
        b, d = name.split(".")
        if b in bodies:
            out[d] = out.get(d, 0.0) + v
    return out


def _sway_or_dof(shares: dict[str, float], y: float, phi: float, what: str) -> str:
    y_s, phi_s = shares.get("y", 0.0), shares.get("phi", 0.0)
    if y_s + phi_s > 0.5 and min(y_s, phi_s) > 0.05 and phi != 0.0:
        # a point at height h above the CG moves laterally by y − φ·h: roll centre at h = y/φ
        return f"{what} {'lower' if y / phi < 0 else 'upper'} sway"
    return f"{what} {_DOF_WORD[max(shares, key=lambda d: shares[d])]}"


def vehicle_modes(car: CarModel, primary_rigid: bool = False) -> list[Mode]:
    """Natural modes of the car body and bogies with the wheelsets held fixed.

    Undamped modes of ``K φ = ω² M φ`` on the kept DOFs, with the modal damping ratio
    ``ζ = φᵀCφ / (2ω·φᵀMφ)`` (the diagonal of the modal damping matrix). ``primary_rigid=True``
    makes the primary suspension rigid: the bogies are then fixed to the (fixed) wheelsets in all
    five DOF and only the five car-body modes remain — validation 4, where the car-body bounce
    frequency is √(4·ksz/mc)/2π. Each mode is named after the group (car body or bogies) with
    the larger share of its mass-weighted shape and that group's dominant DOF; a shape mixing
    lateral and roll is a *lower* sway (roll centre below the CG) or an *upper* sway; the two
    bogies move in phase or in anti-phase. Sorted by frequency.
    """
    names = car.dof_names
    groups = ("body",) if primary_rigid else ("body", "bogie0", "bogie1")
    keep = [i for i, nm in enumerate(names) if nm.split(".")[0] in groups]
    M = car.M[np.ix_(keep, keep)]
    C = car.C[np.ix_(keep, keep)]
    K = car.K[np.ix_(keep, keep)]
    w2, phi_all = scipy.linalg.eigh(K, M)
    modes: list[Mode] = []
    for k in range(len(keep)):
        v = phi_all[:, k]
        omega = math.sqrt(max(float(w2[k]), 0.0))
        m_k = float(v @ M @ v)
        zeta = float(v @ C @ v) / (2.0 * omega * m_k) if omega > 0 else math.nan
        e = v * v * np.diag(M)
        e = e / e.sum()
        part = {names[keep[i]]: float(e[i]) for i in range(len(keep))}
        comp = {names[keep[i]]: float(v[i]) for i in range(len(keep))}
        body_share = sum(val for nm, val in part.items() if nm.startswith("body."))
        if body_share >= 0.5:
            sh = _dof_shares(part, ("body",))
            name = _sway_or_dof(sh, comp["body.y"], comp["body.phi"], "body")
            group = "body"
        else:
            b0s = sum(val for nm, val in part.items() if nm.startswith("bogie0."))
            b1s = sum(val for nm, val in part.items() if nm.startswith("bogie1."))
            if b0s > 9 * b1s or b1s > 9 * b0s:
                group = "bogie0" if b0s > b1s else "bogie1"
                sh = _dof_shares(part, (group,))
                name = _sway_or_dof(sh, comp[f"{group}.y"], comp[f"{group}.phi"], group)
            else:
                group = "bogies"
                sh = _dof_shares(part, ("bogie0", "bogie1"))
                d = max(sh, key=lambda dd: sh[dd])
                base = _sway_or_dof(sh, comp["bogie0.y"], comp["bogie0.phi"], "bogies")
                phase = comp[f"bogie0.{d}"] * comp[f"bogie1.{d}"]
                name = f"{base} ({'in phase' if phase > 0 else 'anti-phase'})"
        modes.append(
            Mode(
                name=name,
                body=group,
                frequency_hz=omega / (2.0 * math.pi),
                damping_ratio=zeta,
                participation=part,
            )
        )
    return modes


def mode_table(modes: Sequence[Mode]) -> list[tuple[str, float, float]]:
    """(name, frequency [Hz], modal damping ratio) rows."""
    return [(m.name, m.frequency_hz, m.damping_ratio) for m in modes]
