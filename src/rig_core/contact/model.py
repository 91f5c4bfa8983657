"""Typed facade of the wheel-roller contact: configuration -> arrays once, then kernel calls."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any, Literal

import numpy as np
import yaml

from rig_core.contact import kernels as kn
from rig_core.contact.errors import ContactConfigError
from rig_core.plant import MAX_POINTS_PER_WHEEL, N_CONTACT_FIELDS, FloatArray

DEFAULT_CONFIG_PATH = Path(__file__).resolve().parent.parent / "config" / "contact.yaml"

NPoints = Literal[1, 3]
Side = Literal["left", "right"]


@dataclass(frozen=True, slots=True)
class FrictionSet:
    """One named Polach (2005) friction parameter set.

    Attributes:
        name: set name as in the configuration.
        mu0: maximum friction coefficient [-].
        A: ratio of the friction coefficient at infinite slip velocity to mu0 [-], (0, 1].
        B: exponential decrease rate of friction with slip velocity [s/m], >= 0.
        k_a: reduction factor k_A of the creep slope in the adhesion area [-], (0, 1].
        k_s: reduction factor k_S in the slip area [-], 0 < k_S <= k_A.
        source: provenance text.
        fitted: False for first estimates awaiting calibration.
    """

    name: str
    mu0: float
    A: float
    B: float
    k_a: float
    k_s: float
    source: str = ""
    fitted: bool = True

    def __post_init__(self) -> None:
        _check(f"friction_sets.{self.name}.mu0", self.mu0, 0.0, 2.0, lo_open=True)
        _check(f"friction_sets.{self.name}.A", self.A, 0.0, 1.0, lo_open=True)
        _check(f"friction_sets.{self.name}.B", self.B, 0.0, 100.0)
        _check(f"friction_sets.{self.name}.k_A", self.k_a, 0.0, 1.0, lo_open=True)
        _check(f"friction_sets.{self.name}.k_S", self.k_s, 0.0, self.k_a, lo_open=True)

    def friction_coefficient(self, slip_velocity: float) -> float:
        """mu0 ((1 - A) exp(-B |w|) + A) at slip velocity w [m/s]."""
        return self.mu0 * ((1.0 - self.A) * math.exp(-self.B * abs(slip_velocity)) + self.A)


def _check(name: str, value: float, lo: float, hi: float, *, lo_open: bool = False) -> None:
    ok = math.isfinite(value) and (value > lo if lo_open else value >= lo) and value <= hi
    if not ok:
        lb = "(" if lo_open else "["
        raise ContactConfigError(f"{name} = {value!r} is outside the allowed range {lb}{lo}, {hi}]")


@dataclass(frozen=True, slots=True)
class ContactConfig:
    """Validated contact configuration (SI units), see ``config/contact.yaml``."""

    wheel_radius: float = 0.115
    contact_half_distance: float = 0.142
    roller_radius: float = 0.200
    roller_crown_radius: float = 0.075
    table_y_min: float = -0.012
    table_y_max: float = 0.012
    table_n_y: int = 481
    youngs_modulus: float = 2.1e11
    poisson_ratio: float = 0.28
    damping: float = 5000.0
    speed_floor: float = 0.01
    profile: Mapping[str, float] = field(default_factory=lambda: MappingProxyType({}))
    friction_sets: Mapping[str, FrictionSet] = field(default_factory=lambda: MappingProxyType({}))

    def __post_init__(self) -> None:
        _check("geometry.wheel_radius", self.wheel_radius, 0.01, 1.0)
        _check("geometry.contact_half_distance", self.contact_half_distance, 0.01, 2.0)
        _check("geometry.roller_radius", self.roller_radius, 0.01, 5.0)
        _check("geometry.roller_crown_radius", self.roller_crown_radius, 0.005, 10.0)
        _check("geometry.table_y_max", self.table_y_max, self.table_y_min, 0.1, lo_open=True)
        _check("geometry.table_y_min", self.table_y_min, -0.1, 0.0)
        _check("geometry.table_n_y", float(self.table_n_y), 3.0, 1e5)
        _check("material.youngs_modulus", self.youngs_modulus, 1e9, 1e13)
        _check("material.poisson_ratio", self.poisson_ratio, 0.0, 0.5)
        _check("normal_contact.damping", self.damping, 0.0, 1e8)
        _check("creepage.speed_floor", self.speed_floor, 0.0, 10.0, lo_open=True)

    @property
    def shear_modulus(self) -> float:
        """G = E / (2 (1 + nu)) [Pa]."""
        return self.youngs_modulus / (2.0 * (1.0 + self.poisson_ratio))


def _num(section: Mapping[str, Any], key: str, where: str) -> float:
    if key not in section:
        raise ContactConfigError(f"{where}.{key} is missing")
    val = section[key]
    if isinstance(val, bool) or not isinstance(val, int | float):
        raise ContactConfigError(f"{where}.{key} = {val!r} is not a number")
    return float(val)


def load_contact_config(path: Path | str | None = None) -> ContactConfig:
    """Read and validate the contact configuration (default ``rig_core/config/contact.yaml``)."""
    p = Path(path) if path is not None else DEFAULT_CONFIG_PATH
    with p.open(encoding="utf-8") as fh:
        raw = yaml.safe_load(fh)
    if not isinstance(raw, dict):
        raise ContactConfigError(f"{p}: top level must be a mapping")
    geo = raw.get("geometry", {})
    mat = raw.get("material", {})
    nor = raw.get("normal_contact", {})
    cre = raw.get("creepage", {})
    prof = raw.get("profile", {}) or {}
    fsets_raw = raw.get("friction_sets", {})
    if not isinstance(fsets_raw, dict) or not fsets_raw:
        raise ContactConfigError(f"{p}: friction_sets must be a non-empty mapping")
    fsets: dict[str, FrictionSet] = {}
    for name, fs in fsets_raw.items():
        where = f"friction_sets.{name}"
        if not isinstance(fs, dict):
            raise ContactConfigError(f"{where} must be a mapping")
        fsets[str(name)] = FrictionSet(
            name=str(name),
            mu0=_num(fs, "mu0", where),
            A=_num(fs, "A", where),
            B=_num(fs, "B", where),
            k_a=_num(fs, "k_A", where),
            k_s=_num(fs, "k_S", where),
            source=str(fs.get("source", "")),
            fitted=bool(fs.get("fitted", True)),
        )
    profile = {str(k): _num(prof, k, "profile") for k in prof}
    return ContactConfig(
        wheel_radius=_num(geo, "wheel_radius", "geometry"),
        contact_half_distance=_num(geo, "contact_half_distance", "geometry"),
        roller_radius=_num(geo, "roller_radius", "geometry"),
        roller_crown_radius=_num(geo, "roller_crown_radius", "geometry"),
        table_y_min=_num(geo, "table_y_min", "geometry"),
        table_y_max=_num(geo, "table_y_max", "geometry"),
        table_n_y=int(_num(geo, "table_n_y", "geometry")),
        youngs_modulus=_num(mat, "youngs_modulus", "material"),
        poisson_ratio=_num(mat, "poisson_ratio", "material"),
        damping=_num(nor, "damping", "normal_contact"),
        speed_floor=_num(cre, "speed_floor", "creepage"),
        profile=MappingProxyType(profile),
        friction_sets=MappingProxyType(fsets),
    )


@dataclass(frozen=True, slots=True)
class WheelsetState:
    """Wheelset kinematics in rig axes (see ``kernels.WS_*``), SI units."""

    y: float = 0.0
    z: float = 0.0
    roll: float = 0.0
    yaw: float = 0.0
    vx: float = 0.0
    vy: float = 0.0
    vz: float = 0.0
    roll_rate: float = 0.0
    yaw_rate: float = 0.0
    spin: float = 0.0

    def to_array(self) -> FloatArray:
        """float64[N_WS] in the kernel layout."""
        out = np.empty(kn.N_WS)
        out[kn.WS_Y] = self.y
        out[kn.WS_Z] = self.z
        out[kn.WS_ROLL] = self.roll
        out[kn.WS_YAW] = self.yaw
        out[kn.WS_VX] = self.vx
        out[kn.WS_VY] = self.vy
        out[kn.WS_VZ] = self.vz
        out[kn.WS_ROLL_RATE] = self.roll_rate
        out[kn.WS_YAW_RATE] = self.yaw_rate
        out[kn.WS_SPIN] = self.spin
        if not np.all(np.isfinite(out)):
            raise ContactConfigError(f"wheelset state must be finite, got {self!r}")
        return out


@dataclass(frozen=True, slots=True)
class ContactPointResult:
    """One contact point (all in the conventions of ``rig_core.plant.CONTACT_FIELDS``)."""

    active: bool
    normal_force: float
    creep_force_longitudinal: float
    creep_force_lateral: float
    spin_moment: float
    creepage_longitudinal: float
    creepage_lateral: float
    spin_creepage: float
    adhesion_coefficient: float
    friction_coefficient: float
    lateral_position: float
    contact_angle: float
    rolling_radius: float
    semi_axis_a: float
    semi_axis_b: float


@dataclass(frozen=True, slots=True)
class ContactResult:
    """Result of one wheel-roller evaluation.

    Attributes:
        load: (Fx, Fy, Fz, Mx, My, Mz) on the wheelset at its centre, rig axes [N, N m].
        roller_torque: torque on the roller about its spin axis [N m].
        points: the contact points evaluated (1 or 3), inactive ones included.
        contacts: the raw float64[3, N_CONTACT_FIELDS] array.
    """

    load: FloatArray
    roller_torque: float
    points: tuple[ContactPointResult, ...]
    contacts: FloatArray

    @property
    def adhesion_coefficient(self) -> float:
        """Resultant tangential creep force over total normal force of the wheel [-]."""
        n = self.contacts[:, kn.CF_N].sum()
        if n <= 0.0:
            return 0.0
        fx = self.contacts[:, kn.CF_FX].sum()
        fy = self.contacts[:, kn.CF_FY].sum()
        return float(math.hypot(fx, fy) / n)


def pack_params(config: ContactConfig, friction: FrictionSet) -> FloatArray:
    """Pack material, geometry and one friction set into float64[N_PRM]."""
    prm = np.zeros(kn.N_PRM)
    prm[kn.P_E] = config.youngs_modulus
    prm[kn.P_NU] = config.poisson_ratio
    prm[kn.P_G] = config.shear_modulus
    prm[kn.P_MU0] = friction.mu0
    prm[kn.P_A] = friction.A
    prm[kn.P_B] = friction.B
    prm[kn.P_KA] = friction.k_a
    prm[kn.P_KS] = friction.k_s
    prm[kn.P_R0] = config.wheel_radius
    prm[kn.P_B0] = config.contact_half_distance
    prm[kn.P_R_ROLLER] = config.roller_radius
    prm[kn.P_DAMP_N] = config.damping
    prm[kn.P_V_FLOOR] = config.speed_floor
    return prm


@dataclass(frozen=True)
class ContactModel:
    """Contact model built once from configuration; holds the arrays the kernel needs.

    Build with :meth:`from_config`. Attributes:
        config: the validated configuration.
        n_points: 1 (real-time model: one point per wheel) or 3 (full model).
        geom: float64[3, N_GEOM, n_y] geometry table of the left wheel (read-only).
        y_min, dy: lateral grid of ``geom`` [m].
        friction_set_names: names of the friction sets, rows of ``params``.
        params: float64[n_sets, N_PRM], one packed parameter row per friction set (read-only).
    """

    config: ContactConfig
    n_points: int
    geom: FloatArray
    y_min: float
    dy: float
    friction_set_names: tuple[str, ...]
    params: FloatArray

    @classmethod
    def from_config(
        cls, *, config: ContactConfig | None = None, n_points: NPoints = 1
    ) -> ContactModel:
        """Build the tables for ``n_points`` contact points per wheel (1 or 3)."""
        from rig_core.contact.geometry import build_geometry_table

        cfg = config if config is not None else load_contact_config()
        if n_points not in (1, 3):
            raise ContactConfigError(f"n_points = {n_points!r} must be 1 or 3")
        geom, y_min, dy = build_geometry_table(cfg, n_points=n_points)
        names = tuple(cfg.friction_sets)
        params = np.stack([pack_params(cfg, cfg.friction_sets[n]) for n in names])
        geom.setflags(write=False)
        params.setflags(write=False)
        return cls(
            config=cfg,
            n_points=int(n_points),
            geom=geom,
            y_min=y_min,
            dy=dy,
            friction_set_names=names,
            params=params,
        )

    def friction_set_index(self, name: str) -> int:
        """Row of ``params`` of the friction set ``name``."""
        try:
            return self.friction_set_names.index(name)
        except ValueError:
            known = ", ".join(self.friction_set_names)
            raise ContactConfigError(
                f"friction set {name!r} is unknown; known sets: {known}"
            ) from None

    def pack_params(self, friction_set_name: str) -> FloatArray:
        """A writable copy of the float64[N_PRM] row of ``friction_set_name``."""
        return np.array(self.params[self.friction_set_index(friction_set_name)])

    def evaluate(
        self,
        *,
        side: Side,
        wheelset: WheelsetState,
        roller_omega: float,
        friction_set: str,
    ) -> ContactResult:
        """Validated evaluation of one wheel on its roller (allocates; not for the hot loop)."""
        if side not in ("left", "right"):
            raise ContactConfigError(f"side = {side!r} must be 'left' or 'right'")
        if not math.isfinite(roller_omega):
            raise ContactConfigError(f"roller_omega = {roller_omega!r} must be finite")
        ws = wheelset.to_array()
        prm = self.params[self.friction_set_index(friction_set)]
        load = np.zeros(kn.N_LOAD)
        contacts = np.zeros((MAX_POINTS_PER_WHEEL, N_CONTACT_FIELDS))
        torque = kn.wheel_roller_coupling(
            self.geom,
            self.y_min,
            self.dy,
            0 if side == "left" else 1,
            self.n_points,
            ws,
            float(roller_omega),
            prm,
            load,
            contacts,
        )
        pts = tuple(
            ContactPointResult(
                active=bool(row[kn.CF_ACTIVE] > 0.5),
                normal_force=float(row[kn.CF_N]),
                creep_force_longitudinal=float(row[kn.CF_FX]),
                creep_force_lateral=float(row[kn.CF_FY]),
                spin_moment=float(row[kn.CF_MSPIN]),
                creepage_longitudinal=float(row[kn.CF_NUX]),
                creepage_lateral=float(row[kn.CF_NUY]),
                spin_creepage=float(row[kn.CF_PHI]),
                adhesion_coefficient=float(row[kn.CF_ADH]),
                friction_coefficient=float(row[kn.CF_MU]),
                lateral_position=float(row[kn.CF_YPROF]),
                contact_angle=float(row[kn.CF_GAMMA]),
                rolling_radius=float(row[kn.CF_RW]),
                semi_axis_a=float(row[kn.CF_A]),
                semi_axis_b=float(row[kn.CF_B]),
            )
            for row in contacts[: self.n_points]
        )
        return ContactResult(load=load, roller_torque=float(torque), points=pts, contacts=contacts)
