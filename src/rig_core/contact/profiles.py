"""Wheel and roller profiles of the 1:4 rig, built from tangent-continuous lines and arcs.

The LW3 wheel drawing is not public. The wheel profile here is our own approximation of a
moderately worn freight wheel (in the spirit of the ANZR-1 base profile named by Australian
standards), defined at 1:4 scale:

* tread: concave (hollow-worn) arc of radius ``tread_radius`` (120 mm = 480 mm full scale),
  tangent at the tape circle to the nominal 1:20 cone (``tread_slope``), extended on the field
  side by the straight line tangent at u = ``field_u`` (-5 mm);
* flange root: concave arc of radius ``root_radius`` (4 mm = 16 mm full scale) from the end of
  the tread arc at u = ``root_u`` to the flange flank;
* flange flank: straight line at ``flank_angle`` (70 degrees, a common freight flange angle);
* flange tip: convex arc of radius ``tip_radius`` (3 mm = 12 mm full scale) up to the flange
  height ``flange_height`` (7.25 mm = 29 mm full scale) above the tape circle radius.

Profile coordinate u: lateral distance on the wheel from the tape circle, positive towards the
flange (the wheelset centre); h(u): wheel radius minus the tape circle radius r0.

The roller crown is a 1:4 approximation of a UIC60-like rail head: arcs of 75 mm (300 mm full
scale) at the top, 20 mm (80 mm) and a 3.25 mm (13 mm) gauge corner, symmetric about the crown
top. The 75 mm arc spans +-5 mm so that the nominal contact with the 1:20 tread (3.75 mm off the
top, the rollers are not inclined like a rail) lies on it; the head half width is 10.2 mm
(41 mm full scale, a little wider than a UIC60 head). Its drop d(s) below the crown top is a
function of the lateral offset s from the top, s > 0 towards the wheelset centre.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rig_core.plant import FloatArray

# Zones of the wheel profile used to label the contact points of the full model.
ZONE_TREAD = 0
ZONE_FLANGE_ROOT = 1
ZONE_FLANGE = 2


@dataclass(frozen=True, slots=True)
class WheelProfile:
    """Worn-freight-like wheel profile at 1:4 scale (lengths in m, angles in rad)."""

    tread_slope: float = 0.05
    tread_radius: float = 0.120
    field_u: float = -0.005
    root_u: float = 0.0068
    root_radius: float = 0.004
    flank_angle: float = math.radians(70.0)
    tip_radius: float = 0.003
    flange_height: float = 0.00725

    def __post_init__(self) -> None:
        if not (0.0 < self.tread_slope < 0.2):
            raise ValueError(f"tread_slope = {self.tread_slope!r} must be in (0, 0.2)")
        if not (self.tread_radius > 0.02):
            raise ValueError(f"tread_radius = {self.tread_radius!r} must be > 0.02 m")
        if not (-0.015 < self.field_u < 0.0 < self.root_u < 0.015):
            raise ValueError(
                f"need -0.015 < field_u ({self.field_u!r}) < 0 < root_u ({self.root_u!r}) < 0.015"
            )
        if not (math.radians(45.0) < self.flank_angle < math.radians(80.0)):
            raise ValueError(f"flank_angle = {self.flank_angle!r} must be in 45..80 degrees")
        if self.h_flank_end <= self.h_root_end:
            raise ValueError("flange_height too small for the root and tip radii")

    # --- derived break points ---------------------------------------------------------------
    @property
    def _s0(self) -> float:
        return math.sin(math.atan(self.tread_slope))

    def _tread_theta(self, u: float) -> float:
        return math.asin(self._s0 + u / self.tread_radius)

    def _tread_h(self, u: float) -> float:
        c0 = math.cos(math.asin(self._s0))
        return self.tread_radius * (c0 - math.cos(self._tread_theta(u)))

    @property
    def theta_root_start(self) -> float:
        return self._tread_theta(self.root_u)

    @property
    def h_root_start(self) -> float:
        return self._tread_h(self.root_u)

    @property
    def u_root_end(self) -> float:
        return self.root_u + self.root_radius * (
            math.sin(self.flank_angle) - math.sin(self.theta_root_start)
        )

    @property
    def h_root_end(self) -> float:
        return self.h_root_start + self.root_radius * (
            math.cos(self.theta_root_start) - math.cos(self.flank_angle)
        )

    @property
    def h_flank_end(self) -> float:
        return self.flange_height - self.tip_radius * (1.0 - math.cos(self.flank_angle))

    @property
    def u_flank_end(self) -> float:
        return self.u_root_end + (self.h_flank_end - self.h_root_end) / math.tan(self.flank_angle)

    @property
    def u_tip(self) -> float:
        """u of the flange top [m]."""
        return self.u_flank_end + self.tip_radius * math.sin(self.flank_angle)

    def zone(self, u: FloatArray) -> np.ndarray:
        """Zone index (ZONE_*) of profile coordinates u."""
        z = np.full(np.shape(u), ZONE_TREAD, dtype=np.int64)
        z[np.asarray(u) >= self.root_u] = ZONE_FLANGE_ROOT
        z[np.asarray(u) >= self.u_root_end] = ZONE_FLANGE
        return z

    def evaluate(self, u: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """(h, dh/du, curvature) at u; curvature convex-positive as seen from the roller [1/m].

        Beyond the flange top (u > u_tip) the profile is undefined: h = -inf there (no material
        below the flange top on the back side for our purposes).
        """
        u = np.asarray(u, dtype=np.float64)
        h = np.full(u.shape, -np.inf)
        dh = np.zeros(u.shape)
        kap = np.zeros(u.shape)
        s0 = self._s0
        c0 = math.sqrt(1.0 - s0 * s0)
        rt = self.tread_radius
        # field-side line
        sf = s0 + self.field_u / rt
        th_f = math.asin(sf)
        hf = rt * (c0 - math.cos(th_f))
        m = u < self.field_u
        h[m] = hf + math.tan(th_f) * (u[m] - self.field_u)
        dh[m] = math.tan(th_f)
        # tread arc (concave: curvature seen from the roller is -1/R)
        m = (u >= self.field_u) & (u < self.root_u)
        sn = s0 + u[m] / rt
        cs = np.sqrt(1.0 - sn * sn)
        h[m] = rt * (c0 - cs)
        dh[m] = sn / cs
        kap[m] = -1.0 / rt
        # flange root arc (concave)
        ta = self.theta_root_start
        m = (u >= self.root_u) & (u < self.u_root_end)
        sn = math.sin(ta) + (u[m] - self.root_u) / self.root_radius
        cs = np.sqrt(np.clip(1.0 - sn * sn, 1e-300, None))
        h[m] = self.h_root_start + self.root_radius * (math.cos(ta) - cs)
        dh[m] = sn / cs
        kap[m] = -1.0 / self.root_radius
        # flank line
        tf = math.tan(self.flank_angle)
        m = (u >= self.u_root_end) & (u < self.u_flank_end)
        h[m] = self.h_root_end + tf * (u[m] - self.u_root_end)
        dh[m] = tf
        # tip arc (convex): u = u_C + R (sin thF - sin th), h = h_C + R (cos th - cos thF)
        m = (u >= self.u_flank_end) & (u <= self.u_tip)
        sn = math.sin(self.flank_angle) - (u[m] - self.u_flank_end) / self.tip_radius
        cs = np.sqrt(np.clip(1.0 - sn * sn, 0.0, None))
        h[m] = self.h_flank_end + self.tip_radius * (cs - math.cos(self.flank_angle))
        dh[m] = sn / np.maximum(cs, 1e-300)
        kap[m] = 1.0 / self.tip_radius
        return h, dh, kap


@dataclass(frozen=True, slots=True)
class RollerProfile:
    """Rail-head-like roller crown: arcs R1 (top), R2, R3 (corner) symmetric about the top."""

    r1: float = 0.075
    r2: float = 0.020
    r3: float = 0.00325
    s1: float = 0.005  # lateral extent of the top arc from the crown top [m]
    phi2: float = 0.20  # end angle of the R2 arc [rad]
    phi3: float = math.radians(87.0)  # end angle of the corner arc [rad]
    face_depth: float = 0.012  # depth below the crown top down to which the side face runs [m]

    def __post_init__(self) -> None:
        if not (0.0 < self.s1 < self.r1):
            raise ValueError(f"s1 = {self.s1!r} must be in (0, r1 = {self.r1!r})")
        if not (self.phi1 < self.phi2 < self.phi3 < math.pi / 2.0):
            raise ValueError("need phi1 < phi2 < phi3 < pi/2")

    @property
    def phi1(self) -> float:
        return math.asin(self.s1 / self.r1)

    def _breaks(self) -> tuple[tuple[float, float, float, float, float], ...]:
        """(phi_start, phi_end, R, s_start, d_start) of the three arcs."""
        out = []
        s, d = 0.0, 0.0
        for p0, p1, rad in (
            (0.0, self.phi1, self.r1),
            (self.phi1, self.phi2, self.r2),
            (self.phi2, self.phi3, self.r3),
        ):
            out.append((p0, p1, rad, s, d))
            s += rad * (math.sin(p1) - math.sin(p0))
            d += rad * (math.cos(p0) - math.cos(p1))
        return tuple(out)

    @property
    def half_width(self) -> float:
        """Offset of the end of the corner arc from the crown top [m]."""
        p0, p1, rad, s, _ = self._breaks()[-1]
        return s + rad * (math.sin(p1) - math.sin(p0))

    @property
    def corner_end_drop(self) -> float:
        p0, p1, rad, _, d = self._breaks()[-1]
        return d + rad * (math.cos(p0) - math.cos(p1))

    @property
    def face_end(self) -> float:
        """Offset of the lower end of the side face (a line at phi3 below the corner) [m]."""
        return self.half_width + (self.face_depth - self.corner_end_drop) / math.tan(self.phi3)

    def by_angle(self, phi: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """(s, d, curvature) at surface angles phi in (-phi3, phi3); s has the sign of phi."""
        phi = np.asarray(phi, dtype=np.float64)
        a = np.abs(phi)
        s = np.zeros(a.shape)
        d = np.zeros(a.shape)
        kap = np.zeros(a.shape)
        for p0, p1, rad, s_st, d_st in self._breaks():
            m = (a >= p0) & (a <= p1)
            s[m] = s_st + rad * (np.sin(a[m]) - math.sin(p0))
            d[m] = d_st + rad * (math.cos(p0) - np.cos(a[m]))
            kap[m] = 1.0 / rad
        return np.sign(phi) * s, d, kap

    def by_offset(self, s: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """(d, dd/ds, curvature) at lateral offsets s from the crown top (inf outside)."""
        s = np.asarray(s, dtype=np.float64)
        a = np.abs(s)
        d = np.full(a.shape, np.inf)
        dd = np.zeros(a.shape)
        kap = np.zeros(a.shape)
        for p0, p1, rad, s_st, d_st in self._breaks():
            s_en = s_st + rad * (math.sin(p1) - math.sin(p0))
            m = (a >= s_st) & (a <= s_en)
            sn = math.sin(p0) + (a[m] - s_st) / rad
            cs = np.sqrt(1.0 - sn * sn)
            d[m] = d_st + rad * (math.cos(p0) - cs)
            dd[m] = np.sign(s[m]) * sn / cs
            kap[m] = 1.0 / rad
        # side face: straight line at phi3 below the corner arc
        m = (a > self.half_width) & (a <= self.face_end)
        t3 = math.tan(self.phi3)
        d[m] = self.corner_end_drop + t3 * (a[m] - self.half_width)
        dd[m] = np.sign(s[m]) * t3
        return d, dd, kap
