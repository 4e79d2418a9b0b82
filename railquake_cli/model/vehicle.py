"""CRH2 car as a multi-rigid-body system: a small assembler of M, C, K from element geometry.

Conventions (see :mod:`railquake_cli.model.params`): x forward, y to the **left**, z **up**;
roll φ about x, pitch θ about y, yaw ψ about z, right-handed. A point at body-fixed offset
``p = (px, py, pz)`` from a body's centre of gravity moves by::

    u_x = θ·pz − ψ·py,   u_y = y + ψ·px − φ·pz,   u_z = z + φ·py − θ·px

(no body has a longitudinal DOF; a wheelset has no pitch DOF, its spin is not modelled).

A linear spring/damper *element* acts along one axis ``e`` (x, y or z) between a point on body A
and a point on body B (or the ground). Its elongation is ``δ = e·(u_B(p_B) − u_A(p_A)) = g·q``
with a constant row vector ``g``; the element adds ``k·gᵀg`` to K and ``c·gᵀg`` to C. Gravity
acts at each centre of gravity (−m·g on the z DOF).

One car has 31 DOF, ordered::

    0–4    car body   [y, z, φ, ψ, θ]
    5–9    bogie 0 (front)  [y, z, φ, ψ, θ]
    10–14  bogie 1 (rear)   [y, z, φ, ψ, θ]
    15+4w … 18+4w  wheelset w = 0..3 (front to rear) [y, z, φ, ψ]

Static equilibrium on a rigid smooth track (:func:`static_equilibrium`) adds the Hertz wheel
loads of DESIGN.md §2.2 and solves the nonlinear static equations by Newton's method.

Gravity on displaced bodies (:func:`gravity_stiffness`, on by default: ``train.gravity_stiffness``)
adds the roll-plane geometric stiffness of the vertical elements' static preloads to K; the
derivation is in docs/model.md, "Gravity stiffness".
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from railquake_cli import G_MPS2
from railquake_cli.errors import ParameterError, RunFailure
from railquake_cli.model.damper import MaxwellDamper
from railquake_cli.model.params import ContactParams, TrainParams

RIGID_BODY_DOFS = ("y", "z", "phi", "psi", "theta")
"""DOF names a body may have, in the order they are numbered within a body."""

WHEELSET_DOFS = ("y", "z", "phi", "psi")

N_CAR_DOF = 31


# --------------------------------------------------------------------------------------------
# The assembler
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Body:
    """A rigid body of the multibody model.

    Parameters
    ----------
    name : str
        Unique name, e.g. ``"body"``, ``"bogie0"``, ``"ws2"``.
    dofs : tuple of str
        Its DOFs, a subsequence of :data:`RIGID_BODY_DOFS` in that order.
    mass_kg : float
    Ix_kgm2, Iy_kgm2, Iz_kgm2 : float
        Principal moments of inertia about the CG (roll, pitch, yaw) [kg·m²]; those of rotations
        the body does not have are ignored.
    x_m : float
        Longitudinal position of the CG from the car centre (forward +) [m] (documentation and
        rigid-motion checks; the matrices do not depend on it).
    height_m : float
        Height of the CG above the rail top [m].
    """

    name: str
    dofs: tuple[str, ...]
    mass_kg: float
    Ix_kgm2: float = 0.0
    Iy_kgm2: float = 0.0
    Iz_kgm2: float = 0.0
    x_m: float = 0.0
    height_m: float = 0.0

    def inertia(self, dof: str) -> float:
        return {
            "y": self.mass_kg,
            "z": self.mass_kg,
            "phi": self.Ix_kgm2,
            "psi": self.Iz_kgm2,
            "theta": self.Iy_kgm2,
        }[dof]


@dataclass(frozen=True)
class Element:
    """A linear spring + viscous damper along one axis between two body points.

    ``body_a``/``body_b`` name bodies (``None`` = ground, which does not move); ``point_a``/
    ``point_b`` are offsets from the respective CG [m]. Elongation δ = e·(u_B(p_B) − u_A(p_A)).
    """

    name: str
    direction: str  # "x", "y" or "z"
    body_a: str | None
    point_a: tuple[float, float, float]
    body_b: str | None
    point_b: tuple[float, float, float]
    stiffness_Npm: float = 0.0
    damping_Nspm: float = 0.0


def point_jacobian(body: Body, offset: Sequence[float]) -> NDArray[np.float64]:
    """Small-rotation Jacobian of a body point: ``u = J @ q_body`` with J of shape (3, n_dofs).

    Rows are u_x, u_y, u_z; columns follow ``body.dofs``.
    """
    px, py, pz = (float(v) for v in offset)
    full = {
        "y": (0.0, 1.0, 0.0),
        "z": (0.0, 0.0, 1.0),
        "phi": (0.0, -pz, py),
        "psi": (-py, px, 0.0),
        "theta": (pz, 0.0, -px),
    }
    return np.array([full[d] for d in body.dofs], dtype=np.float64).T


@dataclass(frozen=True)
class Assembly:
    """M, C, K and bookkeeping of an assembled multibody model."""

    bodies: tuple[Body, ...]
    elements: tuple[Element, ...]
    first_dof: dict[str, int]
    dof_names: tuple[str, ...]
    M: NDArray[np.float64]
    C: NDArray[np.float64]
    K: NDArray[np.float64]
    gravity_N: NDArray[np.float64]

    def body(self, name: str) -> Body:
        for b in self.bodies:
            if b.name == name:
                return b
        raise KeyError(name)

    def dof(self, body: str, dof: str) -> int:
        """Global index of ``body``'s DOF ``dof``."""
        return self.first_dof[body] + self.body(body).dofs.index(dof)

    def element_vector(self, element: Element) -> NDArray[np.float64]:
        """Row vector g with the element elongation δ = g·q."""
        axis = "xyz".index(element.direction)
        g = np.zeros(len(self.dof_names))
        for sign, name, point in (
            (1.0, element.body_b, element.point_b),
            (-1.0, element.body_a, element.point_a),
        ):
            if name is None:
                continue
            b = self.body(name)
            i0 = self.first_dof[name]
            g[i0 : i0 + len(b.dofs)] += sign * point_jacobian(b, point)[axis]
        return g

    def point_displacement(
        self, q: NDArray[np.float64], body: str, offset: Sequence[float]
    ) -> NDArray[np.float64]:
        """Displacement (u_x, u_y, u_z) of a body point for the global DOF vector q [m]."""
        b = self.body(body)
        i0 = self.first_dof[body]
        return point_jacobian(b, offset) @ np.asarray(q, dtype=float)[i0 : i0 + len(b.dofs)]


def assemble(
    bodies: Sequence[Body], elements: Sequence[Element], g_mps2: float = G_MPS2
) -> Assembly:
    """Assemble diagonal M and the K, C of linear spring/damper elements.

    Raises
    ------
    ParameterError
        On duplicate body names, unknown DOF names, elements naming unknown bodies or axes,
        non-positive masses/inertias or negative element values.
    """
    first: dict[str, int] = {}
    names: list[str] = []
    for b in bodies:
        if b.name in first:
            raise ParameterError(f"vehicle: duplicate body name {b.name!r}")
        order = [RIGID_BODY_DOFS.index(d) for d in b.dofs if d in RIGID_BODY_DOFS]
        if len(order) != len(b.dofs) or order != sorted(order) or len(set(order)) != len(order):
            raise ParameterError(
                f"vehicle: body {b.name!r} dofs {b.dofs}: expected a subsequence of {RIGID_BODY_DOFS}"
            )
        first[b.name] = len(names)
        names.extend(f"{b.name}.{d}" for d in b.dofs)
    n = len(names)
    M = np.zeros((n, n))
    gravity = np.zeros(n)
    for b in bodies:
        for j, d in enumerate(b.dofs):
            m = b.inertia(d)
            if not (np.isfinite(m) and m > 0):
                raise ParameterError(
                    f"vehicle: body {b.name!r} inertia for {d} = {m!r}: must be > 0"
                )
            M[first[b.name] + j, first[b.name] + j] = m
        if "z" in b.dofs:
            gravity[first[b.name] + b.dofs.index("z")] = -b.mass_kg * g_mps2
    asm = Assembly(
        bodies=tuple(bodies),
        elements=tuple(elements),
        first_dof=first,
        dof_names=tuple(names),
        M=M,
        C=np.zeros((n, n)),
        K=np.zeros((n, n)),
        gravity_N=gravity,
    )
    for e in elements:
        if e.direction not in ("x", "y", "z"):
            raise ParameterError(
                f"vehicle: element {e.name!r} direction {e.direction!r}: x, y or z"
            )
        for nm in (e.body_a, e.body_b):
            if nm is not None and nm not in first:
                raise ParameterError(f"vehicle: element {e.name!r} names unknown body {nm!r}")
        if e.stiffness_Npm < 0 or e.damping_Nspm < 0:
            raise ParameterError(f"vehicle: element {e.name!r}: stiffness and damping must be >= 0")
        g = asm.element_vector(e)
        gg = np.outer(g, g)
        asm.K[...] += e.stiffness_Npm * gg
        asm.C[...] += e.damping_Nspm * gg
    return asm


def static_preloads(asm: Assembly, fixed_bodies: Sequence[str]) -> NDArray[np.float64]:
    """Static force ``T0_e = k_e·δ0_e`` of every element under gravity, with ``fixed_bodies``
    (e.g. the wheelsets standing on rigid rails) held [N]; sign as the elongation δ = g·q.

    A common settlement of the fixed bodies is a rigid translation of everything above them, so
    the preloads do not depend on it (or on the wheels' Hertz compression)."""
    n = len(asm.dof_names)
    fixed = np.zeros(n, dtype=bool)
    for name in fixed_bodies:
        i0 = asm.first_dof[name]
        fixed[i0 : i0 + len(asm.body(name).dofs)] = True
    free = ~fixed
    q = np.zeros(n)
    q[free] = np.linalg.solve(asm.K[np.ix_(free, free)], asm.gravity_N[free])
    return np.array([e.stiffness_Npm * float(asm.element_vector(e) @ q) for e in asm.elements])


def gravity_stiffness(
    asm: Assembly, preloads_N: Sequence[float] | NDArray[np.float64]
) -> NDArray[np.float64]:
    """Roll-plane geometric stiffness of the vertical elements' static preloads (docs/model.md).

    A vertical (``z``) element carrying the static force ``T0`` (sign of δ = g·q) between point
    ``p_A`` of body A and ``p_B`` of body B has, to second order in the roll angles φ,

        δ₂ = −½·pz_B·φ_B² + ½·pz_A·φ_A² − φ_S·Δy,    Δy = e_y·(u_B(p_B) − u_A(p_A)) = g_y·q,

    where S is the *supporting* body of the element (the one of A, B with the lower centre of
    gravity; the ground, φ = 0, if one end is the ground): the element's axis stays normal to its
    seat on S, and its load passes through the other body's (displaced) attachment point. The
    first two terms lift or lower the attachment points of a rolled body (a body rolled on
    supports below its centre of gravity loses restoring moment, −W·h); the last one is the
    couple T0·Δy of a load that has moved sideways with the supported body (the "P-Δ" of the
    suspension's lateral deflection). Its Hessian, times T0, summed over the elements, is the
    returned symmetric matrix K_g; it couples the φ DOFs with y, φ and (through the yaw part of
    Δy) ψ. The second-order terms of pitch (the analogous θ-terms, −W·h ≈ 0.3 % of the car
    body's pitch stiffness) and of yaw are left out.
    """
    n = len(asm.dof_names)
    Kg = np.zeros((n, n))
    for e, T0 in zip(asm.elements, preloads_N, strict=True):
        if e.direction != "z" or T0 == 0.0:
            continue
        H = np.zeros((n, n))
        heights = []
        for sign, name, point in ((1.0, e.body_b, e.point_b), (-1.0, e.body_a, e.point_a)):
            if name is None:
                heights.append(-np.inf)
                continue
            b = asm.body(name)
            heights.append(b.height_m)
            if "phi" in b.dofs:
                i = asm.dof(name, "phi")
                H[i, i] += -sign * float(point[2])
        # supporting body: the lower one (ground = lowest)
        support = e.body_b if heights[0] < heights[1] else e.body_a
        if support is not None and "phi" in asm.body(support).dofs:
            f = np.zeros(n)
            f[asm.dof(support, "phi")] = 1.0
            g_y = asm.element_vector(dataclasses.replace(e, direction="y"))
            H -= np.outer(f, g_y) + np.outer(g_y, f)
        Kg += T0 * H
    return Kg


# --------------------------------------------------------------------------------------------
# The CRH2 car
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class MaxwellElement:
    """One damper with series stiffness on the car (``train.yaw_damper`` and the like): its name
    (the dashpot's element name with ``.maxwell``), its stroke row g (elongation δ = g·q, as
    ``Assembly.element_vector``) and its law. It is not in C or K: the integrator carries its
    force as a state (docs/model-vehicle.md, "Damper elements")."""

    name: str
    g: NDArray[np.float64] = field(repr=False)
    damper: MaxwellDamper


MAXWELL_ATTACHMENTS = {
    "yaw_damper": lambda n: n.startswith("antiyaw."),
    "secondary_lateral_damper": lambda n: n.startswith("secondary.") and n.endswith(".y"),
    "primary_vertical_damper": lambda n: n.startswith("primary.") and n.endswith(".z"),
}
"""Which linear elements' attachments each damper field uses (one element per match)."""


def maxwell_elements(car_assembly: Assembly, train: TrainParams) -> tuple[MaxwellElement, ...]:
    """The car's Maxwell elements (the train's dampers with a series stiffness), in the order of
    the train's damper fields, then of the assembly's elements."""
    out = []
    for field_name, damper in train.dampers().items():
        if damper.series_stiffness_Npm is None:
            continue
        match = MAXWELL_ATTACHMENTS[field_name]
        for e in car_assembly.elements:
            if match(e.name):
                g = np.ascontiguousarray(car_assembly.element_vector(e))
                out.append(MaxwellElement(f"{e.name}.maxwell", g, damper))
    return tuple(out)


def antiroll_stiffness(asm: Assembly, k_Nmprad: float) -> NDArray[np.float64]:
    """The anti-roll bars' stiffness matrix: a roll spring k between each bogie frame and the
    car body, K = k·Σ_b (e_φ,body − e_φ,bogie b)(…)ᵀ [N·m/rad]."""
    n = len(asm.dof_names)
    K = np.zeros((n, n))
    for b in (0, 1):
        g = np.zeros(n)
        g[asm.dof("body", "phi")] = 1.0
        g[asm.dof(f"bogie{b}", "phi")] = -1.0
        K += k_Nmprad * np.outer(g, g)
    return K


@dataclass(frozen=True)
class CarModel:
    """One CRH2 car (31 DOF), matrices in the DOF order of the module docstring.

    Attributes
    ----------
    M, C, K : (31, 31) float64
        Mass (diagonal), damping and stiffness matrices of the suspension [kg, kg·m², N·s/m,
        N/m, and mixed units for rotations].
    dof_names : tuple of str
        ``"body.y"``, ``"bogie0.z"``, ``"ws2.psi"``, ...
    wheelset_dofs : (4, 4) int
        Indices of [y, z, φ, ψ] of wheelsets 0..3 (front to rear).
    wheelset_x_m : (4,)
        Wheelset x offsets from the car centre (forward +): +(d2+d1), +(d2−d1), −(d2−d1), −(d2+d1).
    bogie_x_m : (2,)
        Bogie centre offsets, +d2 and −d2.
    gravity_N : (31,)
        Gravity load, −m·g on each z DOF [N].
    body_height_m, bogie_height_m, wheelset_height_m : float
        CG heights above the rail top [m]: r0 + h3 + h2 + h1, r0 + h3, r0.
    assembly : Assembly
        Bodies, elements and the assembler's bookkeeping (``assembly.dof(body, dof)``).
    K_gravity : (31, 31) float64
        The gravity (geometric) stiffness :func:`gravity_stiffness` included in ``K`` (zeros when
        ``train.gravity_stiffness`` is false); ``K − K_gravity`` is the suspension's stiffness.
    """

    M: NDArray[np.float64]
    C: NDArray[np.float64]
    K: NDArray[np.float64]
    dof_names: tuple[str, ...]
    wheelset_dofs: NDArray[np.int64]
    wheelset_x_m: NDArray[np.float64]
    bogie_x_m: NDArray[np.float64]
    gravity_N: NDArray[np.float64]
    body_height_m: float
    bogie_height_m: float
    wheelset_height_m: float
    assembly: Assembly = field(repr=False)
    K_gravity: NDArray[np.float64] | None = field(default=None, repr=False)
    maxwell: tuple[MaxwellElement, ...] = ()

    @property
    def n_dof(self) -> int:
        return len(self.dof_names)

    def index(self, name: str) -> int:
        """Index of a DOF by name, e.g. ``car.index("bogie1.psi")``."""
        return self.dof_names.index(name)

    @property
    def total_mass_kg(self) -> float:
        return float(sum(b.mass_kg for b in self.assembly.bodies))


def car_elements(train: TrainParams) -> list[Element]:
    """The suspension elements of one car (DESIGN.md §2.1 geometry).

    - primary, per axle box: bogie point (±d1, ±b1, −h3) → wheelset point (0, ±b1, 0), along x, y, z
      with (kpx, cpx), (kpy, cpy), (kpz, cpz);
    - secondary, per bogie side: bogie point (0, ±b2, +h2) → car-body point (±d2, ±b2, −h1), along
      x, y, z with (ksx, csx), (ksy, csy), (ksz, csz);
    - anti-yaw damper, per bogie side: bogie point (0, ±b_yaw, +h2) → car-body point
      (±d2, ±b_yaw, −h1), longitudinal, c_yaw.
    """
    t = train
    els: list[Element] = []
    prim = {
        "x": (t.kpx_Npm, t.cpx_Nspm),
        "y": (t.kpy_Npm, t.cpy_Nspm),
        "z": (t.kpz_Npm, t.cpz_Nspm),
    }
    sec = {"x": (t.ksx_Npm, t.csx_Nspm), "y": (t.ksy_Npm, t.csy_Nspm), "z": (t.ksz_Npm, t.csz_Nspm)}
    for bogie in (0, 1):
        xb = t.d2_m if bogie == 0 else -t.d2_m
        for k, sx in enumerate((+1.0, -1.0)):  # leading / trailing wheelset of this bogie
            w = 2 * bogie + k
            for side, sy in (("L", +1.0), ("R", -1.0)):
                for axis, (kk, cc) in prim.items():
                    els.append(
                        Element(
                            f"primary.ws{w}.{side}.{axis}",
                            axis,
                            f"bogie{bogie}",
                            (sx * t.d1_m, sy * t.b1_m, -t.h3_m),
                            f"ws{w}",
                            (0.0, sy * t.b1_m, 0.0),
                            kk,
                            cc,
                        )
                    )
        for side, sy in (("L", +1.0), ("R", -1.0)):
            for axis, (kk, cc) in sec.items():
                els.append(
                    Element(
                        f"secondary.bogie{bogie}.{side}.{axis}",
                        axis,
                        f"bogie{bogie}",
                        (0.0, sy * t.b2_m, t.h2_m),
                        "body",
                        (xb, sy * t.b2_m, -t.h1_m),
                        kk,
                        cc,
                    )
                )
            els.append(
                Element(
                    f"antiyaw.bogie{bogie}.{side}",
                    "x",
                    f"bogie{bogie}",
                    (0.0, sy * t.b_yaw_m, t.h2_m),
                    "body",
                    (xb, sy * t.b_yaw_m, -t.h1_m),
                    0.0,
                    t.c_yaw_Nspm,
                )
            )
    return els


def car_bodies(train: TrainParams) -> list[Body]:
    """Car body, two bogies and four wheelsets with their masses, inertias and positions."""
    t = train
    hw = t.wheel_radius_m
    ht = hw + t.h3_m
    hc = ht + t.h2_m + t.h1_m
    bodies = [
        Body("body", RIGID_BODY_DOFS, t.mc_kg, t.Icx_kgm2, t.Icy_kgm2, t.Icz_kgm2, 0.0, hc),
    ]
    for bogie, xb in ((0, t.d2_m), (1, -t.d2_m)):
        bodies.append(
            Body(
                f"bogie{bogie}",
                RIGID_BODY_DOFS,
                t.mt_kg,
                t.Itx_kgm2,
                t.Ity_kgm2,
                t.Itz_kgm2,
                xb,
                ht,
            )
        )
    for w, xw in enumerate(_wheelset_x(t)):
        bodies.append(Body(f"ws{w}", WHEELSET_DOFS, t.mw_kg, t.Iwx_kgm2, 0.0, t.Iwz_kgm2, xw, hw))
    return bodies


def _wheelset_x(t: TrainParams) -> NDArray[np.float64]:
    return np.array(
        [t.d2_m + t.d1_m, t.d2_m - t.d1_m, -(t.d2_m - t.d1_m), -(t.d2_m + t.d1_m)], dtype=np.float64
    )


def build_car(train: TrainParams) -> CarModel:
    """Assemble one CRH2 car (31 DOF) from the element geometry of :func:`car_elements`; with
    ``train.gravity_stiffness`` its K includes :func:`gravity_stiffness` of the static preloads
    (wheelsets on rigid rails)."""
    train.validate()
    elements = car_elements(train)
    # a damper without series stiffness (a linear law) is a dashpot in parallel with its
    # attachment's own: added to that element's damping, so that a linear element given as a
    # damper assembles C as the same coefficient given as c_yaw_Nspm (&c.) does, bit for bit
    for field_name, damper in train.dampers().items():
        if damper.series_stiffness_Npm is None:
            match = MAXWELL_ATTACHMENTS[field_name]
            c = damper.law.slopes_Nspm[0]
            elements = [
                dataclasses.replace(e, damping_Nspm=e.damping_Nspm + c) if match(e.name) else e
                for e in elements
            ]
    asm = assemble(car_bodies(train), elements)
    if asm.M.shape != (N_CAR_DOF, N_CAR_DOF):  # pragma: no cover - guards the layout
        raise RuntimeError(f"car has {asm.M.shape[0]} DOF, expected {N_CAR_DOF}")
    ws = np.array([[asm.dof(f"ws{w}", d) for d in WHEELSET_DOFS] for w in range(4)], dtype=np.int64)
    Kg = np.zeros_like(asm.K)
    if train.gravity_stiffness:
        Kg = gravity_stiffness(asm, static_preloads(asm, [f"ws{w}" for w in range(4)]))
    K = asm.K + Kg
    if train.antiroll_bar_Nmprad > 0:
        K = K + antiroll_stiffness(asm, train.antiroll_bar_Nmprad)
    return CarModel(
        M=asm.M,
        C=asm.C,
        K=K,
        dof_names=asm.dof_names,
        wheelset_dofs=ws,
        wheelset_x_m=_wheelset_x(train),
        bogie_x_m=np.array([train.d2_m, -train.d2_m]),
        gravity_N=asm.gravity_N,
        body_height_m=asm.body("body").height_m,
        bogie_height_m=asm.body("bogie0").height_m,
        wheelset_height_m=asm.body("ws0").height_m,
        assembly=asm,
        K_gravity=Kg,
        maxwell=maxwell_elements(asm, train),
    )


def secondary_lateral_vectors(car: CarModel) -> NDArray[np.float64]:
    """Rows g_b (one per bogie, front first) of the secondary lateral deflection δ_b = g_b·q:
    the car body's lateral displacement at the bogie's secondary-suspension point (±d2, ·, −h1)
    minus the bogie's at (0, ·, +h2) [m] (positive: the car body to the left of the bogie).

    The same point-displacement vector the assembler uses for the secondary lateral springs
    (``secondary.bogie<b>.L.y``; a lateral displacement does not depend on the point's y, so the
    left spring's vector is the centre line's). The bump stops of
    ``train.lateral_bumpstop_clearance_m`` act on δ_b (docs/model-vehicle.md)."""
    asm = car.assembly
    rows = []
    for b in (0, 1):
        (el,) = (e for e in asm.elements if e.name == f"secondary.bogie{b}.L.y")
        rows.append(asm.element_vector(el))
    return np.ascontiguousarray(np.vstack(rows), dtype=np.float64)


def bumpstop_force_N(deflection_m, clearance_m: float | None, stiffness_Npm: float):
    """Force of a secondary lateral bump stop at the deflection δ [m], in the sign of δ [N]:
    0 within ±clearance, k·(|δ| − clearance)·sign(δ) beyond (None: no stop, 0). It acts as
    −F on the car body and +F on the bogie (generalised forces −F·g_b)."""
    d = np.asarray(deflection_m, dtype=float)
    if clearance_m is None:
        return np.zeros_like(d)
    return stiffness_Npm * np.maximum(np.abs(d) - clearance_m, 0.0) * np.sign(d)


@dataclass(frozen=True)
class Formation:
    """n identical, mutually uncoupled cars.

    ``car_x_m[i]`` is car i's centre relative to the first (leading) car's centre: 0, −spacing,
    −2·spacing, ... (x forward, so trailing cars are behind). ``wheelset_x_m[i, w]`` =
    ``car_x_m[i] + car.wheelset_x_m[w]``.
    """

    n_cars: int
    car_spacing_m: float
    car_x_m: NDArray[np.float64]
    car: CarModel

    @property
    def wheelset_x_m(self) -> NDArray[np.float64]:
        return self.car_x_m[:, None] + self.car.wheelset_x_m[None, :]

    @property
    def n_dof(self) -> int:
        return self.n_cars * self.car.n_dof


def build_formation(train: TrainParams) -> Formation:
    """The train: ``train.cars`` identical cars at ``train.car_spacing_m``, the first leading."""
    car = build_car(train)
    x = -train.car_spacing_m * np.arange(train.cars, dtype=np.float64)
    return Formation(n_cars=train.cars, car_spacing_m=train.car_spacing_m, car_x_m=x, car=car)


# --------------------------------------------------------------------------------------------
# Static equilibrium on a rigid, smooth track
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class StaticState:
    """Static equilibrium of one car on rigid, smooth, level track.

    Attributes
    ----------
    q0 : (31,)
        Displacements from the unloaded configuration in which every wheel just touches its rail
        (z_w = 0) [m, rad]; z DOFs are negative (downward).
    wheel_load_N : (4, 2)
        Hertz vertical loads P [L, R] per wheelset [N].
    compression_m : (4, 2)
        Hertz compressions δ0 [L, R] [m].
    iterations : int
        Newton iterations used.
    residual_N : float
        Max |K q − gravity − wheel forces| at the solution [N].
    """

    q0: NDArray[np.float64]
    wheel_load_N: NDArray[np.float64]
    compression_m: NDArray[np.float64]
    iterations: int
    residual_N: float


def wheel_compressions(
    q: NDArray[np.float64], car: CarModel, contact: ContactParams
) -> NDArray[np.float64]:
    """Hertz compressions δ (4, 2) [L, R] on rails at 0: δ_L = −z − b0·φ + λ·y, δ_R = −z + b0·φ − λ·y."""
    b0 = contact.half_contact_distance_m
    lam = contact.conicity
    ws = car.wheelset_dofs
    y, z, phi = q[ws[:, 0]], q[ws[:, 1]], q[ws[:, 2]]
    return np.stack([-z - b0 * phi + lam * y, -z + b0 * phi - lam * y], axis=1)


def _compression_gradients(car: CarModel, contact: ContactParams) -> NDArray[np.float64]:
    """∂δ/∂q for each wheel: array (4, 2, 31)."""
    b0 = contact.half_contact_distance_m
    lam = contact.conicity
    D = np.zeros((4, 2, car.n_dof))
    for w in range(4):
        iy, iz, iphi, _ = car.wheelset_dofs[w]
        D[w, 0, iy], D[w, 0, iz], D[w, 0, iphi] = lam, -1.0, -b0
        D[w, 1, iy], D[w, 1, iz], D[w, 1, iphi] = -lam, -1.0, b0
    return D


def static_equilibrium(
    car: CarModel,
    train: TrainParams,
    contact: ContactParams,
    tol_N: float = 1e-6,
    max_iterations: int = 50,
) -> StaticState:
    """Solve K·q = gravity + wheel forces with Hertz wheels P = (δ/G)^1.5 on rails at rest.

    The wheel forces are the generalised forces of the normal loads, ``−Σ P_i ∂δ_i/∂q`` (vertical
    load at y = ±b0 and the cone's lateral component ∓λ·P). Newton's method from the linearised
    Hertz solution; converged when the residual is below ``tol_N`` [N] (or N·m).

    Raises
    ------
    RunFailure
        If Newton's method does not converge or a wheel lifts off.
    """
    G = contact.hertz_G(train.wheel_radius_m)
    D = _compression_gradients(car, contact).reshape(8, car.n_dof)
    P0 = train.static_wheel_load_N
    delta0 = G * P0 ** (2.0 / 3.0)
    k_lin = 1.5 * P0 / delta0
    # start from the Hertz law linearised at (δ0, P0): P_i ≈ P0 + k(δ_i − δ0), δ_i = D_i·q, so
    # (K + k·DᵀD)·q = gravity − (P0 − k·δ0)·Dᵀ1
    A = car.K + k_lin * D.T @ D
    b = car.gravity_N - (P0 - k_lin * delta0) * D.sum(axis=0)
    q = np.linalg.solve(A, b)
    for it in range(1, max_iterations + 1):
        d = D @ q
        if np.any(d <= 0):
            raise RunFailure("static equilibrium: a wheel lifted off (δ <= 0) during Newton")
        P = (d / G) ** 1.5
        dP = 1.5 * P / d
        r = car.K @ q - car.gravity_N + D.T @ P
        res = float(np.max(np.abs(r)))
        if res < tol_N:
            return StaticState(
                q0=q,
                wheel_load_N=P.reshape(4, 2),
                compression_m=d.reshape(4, 2),
                iterations=it,
                residual_N=res,
            )
        J = car.K + D.T @ (dP[:, None] * D)
        q = q - np.linalg.solve(J, r)
    raise RunFailure(f"static equilibrium: Newton did not converge in {max_iterations} iterations")
