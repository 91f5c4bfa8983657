"""Numba kernels of the multibody model: right-hand side, integrators, frame stepping.

Everything here works on flat float64 arrays in SI units, allocates nothing and raises
nothing; :class:`rig_core.model.rig_model.RigModel` builds and validates the arrays once.
Arrays that always travel together are grouped in six NamedTuples (defined below):
``ModelData`` (scalar parameters, masses, state index maps), ``Couplings`` (coupling element
tables), ``Contact`` (contact tables and each wheel's friction set), ``Work`` (work arrays of a
force evaluation, also holding the frame outputs aux and ccont), ``HeldJacobian`` (the block
Jacobian kept between refreshes, its LU factors and the RK4 substep count) and ``Scratch``
(integrator stage vectors and other scratch).

Kinematics (see :mod:`rig_core.model.layout`): each body has a 6-vector of small
displacements/rotations (x, y, z, roll, pitch, yaw) about its nominal CG position; a point at
nominal offset p from the CG moves by u + theta x p; a force F at that point gives the moment
p x F. The mass matrix is constant and diagonal, so accelerations are forces / masses.

Coupling elements, all between a body ``a`` and a body ``b`` (b = -1: the rig frame):

* bushing: 3 translational + 3 rotational spring/dampers in rig axes plus a preload force;
  force on a = f0 + K d + C d', d = displacement of b's point minus a's point (rig axes);
* bumpstop: along one axis, zero inside the clearance +-gap, linear spring beyond;
* friction wedge (three-piece bogie, full model only): vertical control spring force
  F_s = f_s0 + k_s d_z (>= 0), wedge face normal force N = F_s / tan(alpha), regularized Coulomb
  friction mu N against the relative y-z sliding velocity (v / sqrt(|v|^2 + v_eps^2)).

Integrators (fixed step h, ``n_steps`` per output frame):

* ``frame_heun_li`` (real-time variant): Heun's method made linearly implicit in the stiff
  wheel-roller block. It is the 2-stage Rosenbrock-W method ROS2 (Verwer, Spee, Blom,
  Hundsdorfer, SIAM J. Sci. Comput. 20 (1999) 1456-1480), with gamma = 1 + 1/sqrt(2):
  W k1 = f(y), W k2 = f(y + h k1) - 2 k1, y+ = y + 3/2 h k1 + 1/2 h k2, W = I - gamma h J.
  It is second order for ANY matrix J, and for J = 0 it is exactly Heun's method. J is the
  Jacobian of the contact-coupled block of each wheelset (z, roll, the rates vx, vy, vz,
  roll, yaw, spin, both roller spins, and y: on a flange contact at 60-70 degrees the Hertz
  stiffness acts mostly laterally, tan^2(gamma) = 3 to 7.5 times its vertical part), taken by
  finite differences of the contact kernel at the start of a frame and held (refreshed every
  ``jacobian_interval`` frames, and at once when a wheel lands on or lifts off its roller:
  ``contact_set_changed``).
* ``frame_rk4`` (full variant): classical Runge-Kutta 4 with ``n_sub`` equal substeps per step,
  where n_sub is chosen from the spectral radius of the same Jacobian so that
  h/n_sub * rho <= rho_target (RK4 is stable on the negative real axis to 2.78); n_sub = 1
  above about 2.5 m/s roller speed with the default parameters.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import numpy.typing as npt
from numba import njit

from rig_core.contact import kernels as ck
from rig_core.model.clock import mono_ns
from rig_core.model.layout import DRIVE0, N_Q, ROLLER0, SPIN0, V0

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]

# --- scalar model parameters mp[] -------------------------------------------------------------
M_G = 0  #: gravity [m/s^2]
M_I_SPIN = 1  #: wheelset spin inertia [kg m^2]
M_I_ROLLER = 2  #: roller spin inertia [kg m^2]
M_C_ROLLER = 3  #: roller bearing damping [N m s/rad]
M_KP = 4  #: drive proportional gain [N m s/rad]
M_KI = 5  #: drive integral gain [N m/rad]
M_TMAX = 6  #: drive torque limit [N m]
M_BRAKE_REG = 7  #: brake regularisation spin rate [rad/s]
M_R_ROLLER = 8  #: roller radius [m]
M_R0 = 9  #: nominal wheel rolling radius [m]
M_B0 = 10  #: nominal contact half distance [m]
M_GAMMA = 11  #: ROS2 gamma
M_MAXPEN = 12  #: fault: max penetration [m]
M_MAXDISP = 13  #: fault: max body translation [m]
M_MAXROT = 14  #: fault: max body rotation [rad]
M_CONTACT_ON = 15  #: 1 with contact, 0 without (energy tests)
M_N_POINTS = 16  #: contact points per wheel (1 or 3)
M_RHO_TARGET = 17  #: RK4 substep bound on h * spectral radius
M_DRIVE_ON = 18  #: 1: rollers driven by the PI drive; 0: free rollers
N_MP = 19

# --- per-frame inputs inp[] -------------------------------------------------------------------
I_BRAKE = 0  #: brake torque magnitude per wheelset [N m] (2)
I_OMEGA_SET = 2  #: roller spin rate set point [rad/s]
I_EXT = 3  #: external force on body b, component k at I_EXT + 3 b + k [N] (6 x 3)
I_ACT_K = 21  #: actuator stiffness [N/m or N m/rad]
I_ACT_C = 22  #: actuator damping
I_ACT_SET = 23  #: actuator set point [m or rad]
I_ACT_IDX = 24  #: actuated position index in q (as float), < 0: none
N_INP = 25

# --- auxiliary outputs aux[] ------------------------------------------------------------------
A_BRAKE = 0  #: applied brake torque per wheelset [N m] (2), > 0 opposing forward spin
A_DRIVE = 2  #: drive torque per roller [N m] (4)
A_MY = 6  #: contact torque on each wheelset spin [N m] (2)
N_AUX = 8

# --- timing phases (rig_core.plant.TIMING_PHASES order) ---------------------------------------
PH_CONTACT = 0
PH_COUPLINGS = 1
PH_MASS = 2
PH_INTEGRATOR = 3
PH_OUTPUT = 4
N_PHASES = 5

#: Size of the linearly implicit block per wheelset: z, roll, the rates of x, y, z, roll, yaw,
#: spin, the two roller spin rates, and y (block row/column 10).
N_FAST = 11

FAULT_NONE = 0
FAULT_NAN = 1
FAULT_PENETRATION = 2
FAULT_DISPLACEMENT = 3
FAULT_ROTATION = 4


# --- array containers -------------------------------------------------------------------------
# Inside the compiled code a NamedTuple of arrays is a struct of array descriptors; reading a
# field is free. At the Python boundary the dispatcher types a plain tuple in C but a namedtuple
# in Python (measured: 0.13 us more per array), so run_frames, called every frame, takes plain
# tuples of the fields (``tuple(container)``, in field order) and rebuilds the NamedTuples.
# Other kernels take the NamedTuples themselves (rhs and fast_jacobian are called from Python
# only outside the frame loop).


class ModelData(NamedTuple):
    """Constant description of the model: scalar parameters, masses and the state index maps."""

    mp: FloatArray  #: scalar model parameters, float64[N_MP] (indices M_*)
    mass6: FloatArray  #: generalized mass per body and coordinate, float64[N_BODIES, 6]
    pmap: IntArray  #: position index in x of body b's coordinate g (-1: none), int64[N_BODIES, 6]
    qbody: IntArray  #: body of position i, int64[N_Q]
    qgen: IntArray  #: coordinate (0..5: x, y, z, roll, pitch, yaw) of position i, int64[N_Q]
    qkind: IntArray  #: 0 for a translation, 1 for a rotation, int64[N_Q]
    fidx: IntArray  #: state indices of each wheelset's block (see N_FAST), int64[2, N_FAST]


class Couplings(NamedTuple):
    """Coupling element tables (:class:`rig_core.model.couplings.CouplingArrays` without cg and
    names), one row per element e.

    Each element acts between body ``ab[e, 0]`` (a) and body ``ab[e, 1]`` (b; -1: the rig
    frame) at the points ``pa[e]`` on a and ``pb[e]`` on b (offsets from the nominal CGs, rig
    axes) [m].
    """

    bu_ab: IntArray  #: bushings: bodies, int64[n_bu, 2]
    bu_pa: FloatArray  #: float64[n_bu, 3]
    bu_pb: FloatArray  #: float64[n_bu, 3]
    bu_k: FloatArray  #: stiffness x, y, z, roll, pitch, yaw, float64[n_bu, 6]
    bu_c: FloatArray  #: damping, float64[n_bu, 6]
    bu_f0: FloatArray  #: preload force on a, float64[n_bu, 3] [N]
    bs_ab: IntArray  #: bumpstops: bodies, int64[n_bs, 2]
    bs_pa: FloatArray  #: float64[n_bs, 3]
    bs_pb: FloatArray  #: float64[n_bs, 3]
    bs_axis: IntArray  #: axis 0, 1, 2 (x, y, z), int64[n_bs]
    bs_gap: FloatArray  #: clearance +-gap, float64[n_bs] [m]
    bs_k: FloatArray  #: stiffness beyond the gap, float64[n_bs] [N/m]
    we_ab: IntArray  #: friction wedges: bodies, int64[n_we, 2]
    we_pa: FloatArray  #: float64[n_we, 3]
    we_pb: FloatArray  #: float64[n_we, 3]
    we_prm: FloatArray  #: f_s0, k_s, tan(alpha), mu, v_eps, float64[n_we, 5]


class Contact(NamedTuple):
    """Wheel-roller contact tables (see :class:`rig_core.contact.ContactModel`) and the friction
    set each wheel uses."""

    geom: FloatArray  #: geometry table of the left wheel, float64[3, N_GEOM, n_y] (read-only)
    y_min: float  #: first lateral grid node of geom [m]
    dy: float  #: lateral grid spacing of geom [m]
    prm_tab: FloatArray  #: packed contact parameters per friction set, float64[n_sets, N_PRM]
    wrow: IntArray  #: row of prm_tab used by each wheel in the current frame, int64[4]


class Work(NamedTuple):
    """Work arrays of one evaluation of the forces (rhs and fast_jacobian overwrite them).

    After the output evaluation of a frame, aux and ccont hold the frame's outputs.
    """

    P6: FloatArray  #: displacement 6-vector of each body, float64[N_BODIES, 6]
    V6: FloatArray  #: velocity 6-vector of each body, float64[N_BODIES, 6]
    F6: FloatArray  #: generalized force on each body, float64[N_BODIES, 6]
    ws: FloatArray  #: wheelset kinematics for the contact kernel, float64[ck.N_WS]
    cload: FloatArray  #: contact load of each wheel on its wheelset, float64[4, ck.N_LOAD]
    ccont: FloatArray  #: per-point contact table, float64[4, 3 (points per wheel), ck.N_CF]
    troll: FloatArray  #: contact torque on each roller's spin, float64[4] [N m]
    aux: FloatArray  #: auxiliary outputs, float64[N_AUX] (indices A_*)
    ma: FloatArray  #: displacement and velocity of a coupling's point on body a, float64[6]
    mb: FloatArray  #: the same on body b, float64[6]


class HeldJacobian(NamedTuple):
    """The contact-block Jacobian held between refreshes and what the integrators derive from it."""

    jac: FloatArray  #: Jacobian of each wheelset's block, float64[2, N_FAST, N_FAST]
    jsig: FloatArray  #: contact set it was taken in (see fast_jacobian; -1: none), float64[4]
    lu: FloatArray  #: LU factors of W = I - gamma h J (W-method), float64[2, N_FAST, N_FAST]
    piv: IntArray  #: their row pivots, int64[2, N_FAST]
    nsub: IntArray  #: RK4 substeps per step, int64[1]


class Scratch(NamedTuple):
    """Scratch vectors of the integrators and of the frame loop."""

    xs: FloatArray  #: stage state, float64[N_STATE]
    f1: FloatArray  #: stage derivatives, float64[N_STATE] (f1 - f4)
    f2: FloatArray
    f3: FloatArray
    f4: FloatArray
    k1: FloatArray  #: W-method stage increments, float64[N_STATE] (k1, k2)
    k2: FloatArray
    xd: FloatArray  #: derivative of the output evaluation, float64[N_STATE]
    xb: FloatArray  #: state at the start of the frame (restored at a fault), float64[N_STATE]
    blk0: FloatArray  #: block-sized vectors, float64[N_FAST] (blk0, blk1)
    blk1: FloatArray
    jbuf0: FloatArray  #: side contributions of fast_jacobian, float64[N_JBUF] (jbuf0, jbuf1)
    jbuf1: FloatArray
    summ: FloatArray  #: per-wheel contact summary of a frame, float64[4, N_WHEEL_SUMMARY]


@njit(cache=True, error_model="numpy", _nrt=False)
def body_kinematics(x, pmap, P6, V6):  # type: ignore[no-untyped-def]
    """Scatter the state into per-body 6-vectors of displacement P6 and velocity V6."""
    nb = pmap.shape[0]
    for b in range(nb):
        for g in range(6):
            i = pmap[b, g]
            if i >= 0:
                P6[b, g] = x[i]
                V6[b, g] = x[V0 + i]
            else:
                P6[b, g] = 0.0
                V6[b, g] = 0.0


@njit(cache=True, error_model="numpy", _nrt=False)
def _point_disp_vel(P6, V6, b, pts, e, out):  # type: ignore[no-untyped-def]
    """Displacement out[0:3] and velocity out[3:6] of point pts[e] (offset) on body b."""
    if b < 0:
        for k in range(6):
            out[k] = 0.0
        return
    px = pts[e, 0]
    py = pts[e, 1]
    pz = pts[e, 2]
    tx = P6[b, 3]
    ty = P6[b, 4]
    tz = P6[b, 5]
    wx = V6[b, 3]
    wy = V6[b, 4]
    wz = V6[b, 5]
    out[0] = P6[b, 0] + ty * pz - tz * py
    out[1] = P6[b, 1] + tz * px - tx * pz
    out[2] = P6[b, 2] + tx * py - ty * px
    out[3] = V6[b, 0] + wy * pz - wz * py
    out[4] = V6[b, 1] + wz * px - wx * pz
    out[5] = V6[b, 2] + wx * py - wy * px


@njit(cache=True, error_model="numpy", _nrt=False)
def _point_disp_axis(P6, b, pts, e, ax):  # type: ignore[no-untyped-def]
    """Component ax of the displacement of point pts[e] on body b (as _point_disp_vel)."""
    if b < 0:
        return 0.0
    px = pts[e, 0]
    py = pts[e, 1]
    pz = pts[e, 2]
    if ax == 0:
        return P6[b, 0] + P6[b, 4] * pz - P6[b, 5] * py
    if ax == 1:
        return P6[b, 1] + P6[b, 5] * px - P6[b, 3] * pz
    return P6[b, 2] + P6[b, 3] * py - P6[b, 4] * px


@njit(cache=True, error_model="numpy", _nrt=False)
def _apply_at(F6, b, pts, e, fx, fy, fz, sign):  # type: ignore[no-untyped-def]
    """Add sign * (force at offset pts[e]) to body b's generalized force."""
    if b < 0:
        return
    px = pts[e, 0]
    py = pts[e, 1]
    pz = pts[e, 2]
    F6[b, 0] += sign * fx
    F6[b, 1] += sign * fy
    F6[b, 2] += sign * fz
    F6[b, 3] += sign * (py * fz - pz * fy)
    F6[b, 4] += sign * (pz * fx - px * fz)
    F6[b, 5] += sign * (px * fy - py * fx)


@njit(cache=True, error_model="numpy", _nrt=False)
def coupling_forces(cp, work):  # type: ignore[no-untyped-def]
    """Add the forces of all coupling elements to work.F6 (from work.P6, work.V6)."""
    P6, V6, F6, ma, mb = work.P6, work.V6, work.F6, work.ma, work.mb
    for e in range(cp.bu_ab.shape[0]):
        a = cp.bu_ab[e, 0]
        b = cp.bu_ab[e, 1]
        _point_disp_vel(P6, V6, a, cp.bu_pa, e, ma)
        _point_disp_vel(P6, V6, b, cp.bu_pb, e, mb)
        fx = cp.bu_f0[e, 0] + cp.bu_k[e, 0] * (mb[0] - ma[0]) + cp.bu_c[e, 0] * (mb[3] - ma[3])
        fy = cp.bu_f0[e, 1] + cp.bu_k[e, 1] * (mb[1] - ma[1]) + cp.bu_c[e, 1] * (mb[4] - ma[4])
        fz = cp.bu_f0[e, 2] + cp.bu_k[e, 2] * (mb[2] - ma[2]) + cp.bu_c[e, 2] * (mb[5] - ma[5])
        _apply_at(F6, a, cp.bu_pa, e, fx, fy, fz, 1.0)
        _apply_at(F6, b, cp.bu_pb, e, fx, fy, fz, -1.0)
        for g in range(3):
            kr = cp.bu_k[e, 3 + g]
            cr = cp.bu_c[e, 3 + g]
            if kr != 0.0 or cr != 0.0:
                th_a = P6[a, 3 + g] if a >= 0 else 0.0
                th_b = P6[b, 3 + g] if b >= 0 else 0.0
                w_a = V6[a, 3 + g] if a >= 0 else 0.0
                w_b = V6[b, 3 + g] if b >= 0 else 0.0
                m = kr * (th_b - th_a) + cr * (w_b - w_a)
                if a >= 0:
                    F6[a, 3 + g] += m
                if b >= 0:
                    F6[b, 3 + g] -= m
    for e in range(cp.bs_ab.shape[0]):
        a = cp.bs_ab[e, 0]
        b = cp.bs_ab[e, 1]
        ax = cp.bs_axis[e]
        d = _point_disp_axis(P6, b, cp.bs_pb, e, ax) - _point_disp_axis(P6, a, cp.bs_pa, e, ax)
        gap = cp.bs_gap[e]
        f = 0.0
        if d > gap:
            f = cp.bs_k[e] * (d - gap)
        elif d < -gap:
            f = cp.bs_k[e] * (d + gap)
        if f != 0.0:
            fx = f if ax == 0 else 0.0
            fy = f if ax == 1 else 0.0
            fz = f if ax == 2 else 0.0
            _apply_at(F6, a, cp.bs_pa, e, fx, fy, fz, 1.0)
            _apply_at(F6, b, cp.bs_pb, e, fx, fy, fz, -1.0)
    for e in range(cp.we_ab.shape[0]):
        a = cp.we_ab[e, 0]
        b = cp.we_ab[e, 1]
        _point_disp_vel(P6, V6, a, cp.we_pa, e, ma)
        _point_disp_vel(P6, V6, b, cp.we_pb, e, mb)
        fs = cp.we_prm[e, 0] + cp.we_prm[e, 1] * (mb[2] - ma[2])
        fs = max(fs, 0.0)
        normal = fs / cp.we_prm[e, 2]
        dvy = mb[4] - ma[4]
        dvz = mb[5] - ma[5]
        veps = cp.we_prm[e, 4]
        scale = cp.we_prm[e, 3] * normal / math.sqrt(dvy * dvy + dvz * dvz + veps * veps)
        _apply_at(F6, a, cp.we_pa, e, 0.0, scale * dvy, fs + scale * dvz, 1.0)
        _apply_at(F6, b, cp.we_pb, e, 0.0, scale * dvy, fs + scale * dvz, -1.0)


@njit(cache=True, error_model="numpy", _nrt=False)
def _fill_ws(P6, V6, x, w, ws):  # type: ignore[no-untyped-def]
    b = 4 + w
    ws[ck.WS_Y] = P6[b, 1]
    ws[ck.WS_Z] = P6[b, 2]
    ws[ck.WS_ROLL] = P6[b, 3]
    ws[ck.WS_YAW] = P6[b, 5]
    ws[ck.WS_VX] = V6[b, 0]
    ws[ck.WS_VY] = V6[b, 1]
    ws[ck.WS_VZ] = V6[b, 2]
    ws[ck.WS_ROLL_RATE] = V6[b, 3]
    ws[ck.WS_YAW_RATE] = V6[b, 5]
    ws[ck.WS_SPIN] = x[SPIN0 + w]


@njit(cache=True, error_model="numpy", _nrt=False)
def contact_forces(x, mp, contact, work, write):  # type: ignore[no-untyped-def]
    """Evaluate the four wheel-roller contacts; add their loads to work.F6 (wheelsets).

    Also sets work.cload, work.troll and aux[A_MY]; write: also fill the per-point contact
    table work.ccont (output evaluations only).
    """
    P6, V6, F6, ws = work.P6, work.V6, work.F6, work.ws
    cload, ccont, troll, aux = work.cload, work.ccont, work.troll, work.aux
    for k in range(4):
        troll[k] = 0.0
    aux[A_MY] = 0.0
    aux[A_MY + 1] = 0.0
    if mp[M_CONTACT_ON] < 0.5:
        for k in range(4):
            for j in range(6):
                cload[k, j] = 0.0
            if write:
                for p in range(ccont.shape[1]):
                    for j in range(ccont.shape[2]):
                        ccont[k, p, j] = 0.0
        return
    npts = int(mp[M_N_POINTS])
    lever = 1.0 / (mp[M_R0] + mp[M_R_ROLLER])
    for w in range(2):
        _fill_ws(P6, V6, x, w, ws)
        b = 4 + w
        for s in range(2):
            k = 2 * w + s
            troll[k] = ck.wheel_roller_load(
                contact.geom,
                contact.y_min,
                contact.dy,
                s,
                npts,
                ws,
                x[ROLLER0 + k],
                contact.prm_tab[contact.wrow[k]],
                cload[k],
                ccont[k],
                write,
            )
            # wheel on top of a roller: the normal leans forward when the wheelset moves
            # forward by x, giving the (destabilising) longitudinal force N x / (r0 + R).
            F6[b, 0] += cload[k, ck.L_FX] + cload[k, ck.L_FZ] * P6[b, 0] * lever
            F6[b, 1] += cload[k, ck.L_FY]
            F6[b, 2] += cload[k, ck.L_FZ]
            F6[b, 3] += cload[k, ck.L_MX]
            F6[b, 5] += cload[k, ck.L_MZ]
            aux[A_MY + w] += cload[k, ck.L_MY]


@njit(cache=True, error_model="numpy", _nrt=False)
def accelerations(x, xd, inp, model, work):  # type: ignore[no-untyped-def]
    """Mass and constraint phase: state derivative from the generalized forces."""
    mp, mass6, qbody, qgen = model.mp, model.mass6, model.qbody, model.qgen
    F6, troll, aux = work.F6, work.troll, work.aux
    g = mp[M_G]
    for i in range(N_Q):
        b = qbody[i]
        c = qgen[i]
        f = F6[b, c]
        if c == 2:
            f -= mass6[b, 2] * g
        if c < 3:
            f += inp[I_EXT + 3 * b + c]
        xd[i] = x[V0 + i]
        xd[V0 + i] = f / mass6[b, c]
    ia = int(inp[I_ACT_IDX])
    if ia >= 0:
        fa = inp[I_ACT_K] * (inp[I_ACT_SET] - x[ia]) - inp[I_ACT_C] * x[V0 + ia]
        xd[V0 + ia] += fa / mass6[qbody[ia], qgen[ia]]
    reg = mp[M_BRAKE_REG]
    for w in range(2):
        om = x[SPIN0 + w]
        sat = om / reg
        if sat > 1.0:
            sat = 1.0
        elif sat < -1.0:
            sat = -1.0
        tb = inp[I_BRAKE + w] * sat
        aux[A_BRAKE + w] = tb
        xd[SPIN0 + w] = (aux[A_MY + w] - tb) / mp[M_I_SPIN]
    om_set = inp[I_OMEGA_SET]
    tmax = mp[M_TMAX]
    for k in range(4):
        om = x[ROLLER0 + k]
        t_drive = 0.0
        dint = 0.0
        if mp[M_DRIVE_ON] > 0.5:
            e = om_set - om
            tu = mp[M_KP] * e + mp[M_KI] * x[DRIVE0 + k]
            t_drive = tu
            dint = e
            if tu > tmax:
                t_drive = tmax
                if e > 0.0:
                    dint = 0.0
            elif tu < -tmax:
                t_drive = -tmax
                if e < 0.0:
                    dint = 0.0
        aux[A_DRIVE + k] = t_drive
        xd[DRIVE0 + k] = dint
        xd[ROLLER0 + k] = (troll[k] + t_drive - mp[M_C_ROLLER] * om) / mp[M_I_ROLLER]


@njit(cache=True, error_model="numpy", _nrt=False)
def rhs(x, xd, inp, model, couplings, contact, work, tacc, timing, output):  # type: ignore[no-untyped-def]
    """State derivative xd = f(x) for inputs inp; phase times added to tacc when timing.

    output: evaluation for the frame output: also fills the contact table work.ccont. It
    leaves all forces in work (F6, troll, aux), which the first stage of the next frame reuses
    when the friction rows are unchanged (see frame_step's reuse).
    """
    t0 = 0
    if timing:
        t0 = mono_ns()
    F6 = work.F6
    body_kinematics(x, model.pmap, work.P6, work.V6)
    for b in range(F6.shape[0]):
        for c in range(6):
            F6[b, c] = 0.0
    contact_forces(x, model.mp, contact, work, output)
    if timing:
        t1 = mono_ns()
        tacc[PH_CONTACT] += t1 - t0
        t0 = t1
    coupling_forces(couplings, work)
    if timing:
        t1 = mono_ns()
        tacc[PH_COUPLINGS] += t1 - t0
        t0 = t1
    accelerations(x, xd, inp, model, work)
    if timing:
        tacc[PH_MASS] += mono_ns() - t0


#: Finite-difference step of the z and y columns of fast_jacobian [m] (roll: this / b0).
_POS_STEP = 1.0e-8
#: Length of the per-side contribution buffers of fast_jacobian (2 sides x 7 rows, padded).
N_JBUF = 16
#: ws entry perturbed by block column j (j < 8); columns 8, 9 are the roller spin rates,
#: column 10 is ws[WS_Y] (the lateral position).
_JAC_WS = (
    ck.WS_Z,
    ck.WS_ROLL,
    ck.WS_VX,
    ck.WS_VY,
    ck.WS_VZ,
    ck.WS_ROLL_RATE,
    ck.WS_YAW_RATE,
    ck.WS_SPIN,
)


@njit(cache=True, error_model="numpy", _nrt=False)
def _side_block_acc(w, s, roller_omega, model, contact, work, out):  # type: ignore[no-untyped-def]
    """Contact-only acceleration contributions of wheel k = 2 w + s to the fast block.

    out[7 s + 0 .. 7 s + 5]: rows 2..7 (x, y, z, roll, yaw rates and spin); out[7 s + 6]: the
    roller row 8 + s. Zero without contact.
    """
    mp, mass6 = model.mp, model.mass6
    ws, cload, ccont = work.ws, work.cload, work.ccont
    o = 7 * s
    if mp[M_CONTACT_ON] < 0.5:
        for r in range(7):
            out[o + r] = 0.0
        return
    k = 2 * w + s
    b = 4 + w
    tr = ck.wheel_roller_load(
        contact.geom,
        contact.y_min,
        contact.dy,
        s,
        int(mp[M_N_POINTS]),
        ws,
        roller_omega,
        contact.prm_tab[contact.wrow[k]],
        cload[k],
        ccont[k],
        False,
    )
    out[o + 0] = cload[k, ck.L_FX] / mass6[b, 0]
    out[o + 1] = cload[k, ck.L_FY] / mass6[b, 1]
    out[o + 2] = cload[k, ck.L_FZ] / mass6[b, 2]
    out[o + 3] = cload[k, ck.L_MX] / mass6[b, 3]
    out[o + 4] = cload[k, ck.L_MZ] / mass6[b, 5]
    out[o + 5] = cload[k, ck.L_MY] / mp[M_I_SPIN]
    out[o + 6] = tr / mp[M_I_ROLLER]


@njit(cache=True, error_model="numpy", _nrt=False)
def _assemble_block_acc(ws, c, acc):  # type: ignore[no-untyped-def]
    """Block accelerations from the two sides' contributions c (see _side_block_acc)."""
    acc[0] = ws[ck.WS_VZ]
    acc[1] = ws[ck.WS_ROLL_RATE]
    for r in range(6):
        acc[2 + r] = (0.0 + c[r]) + c[7 + r]
    acc[8] = c[6]
    acc[9] = c[13]
    acc[10] = ws[ck.WS_VY]


@njit(cache=True, error_model="numpy", _nrt=False)
def _wheel_in_contact(cload, k):  # type: ignore[no-untyped-def]
    """1.0 when wheel k has at least one active contact point in its load cload[k], else 0.0.

    The contact kernel zeroes the load and adds only active points (normal force > 0, whose
    lateral and vertical components cannot both vanish), so the test is exact.
    """
    return 1.0 if cload[k, ck.L_FY] != 0.0 or cload[k, ck.L_FZ] != 0.0 else 0.0


@njit(cache=True, error_model="numpy", _nrt=False)
def contact_set_changed(cload, jsig):  # type: ignore[no-untyped-def]
    """True when the loads cload (of the current state) have another contact set than jsig.

    A wheel that lifts off or lands switches its Hertz stiffness (about 2e8 N/m) off or on.
    The held block Jacobian then misses (or keeps) that stiff mode: after a landing the
    W-method degenerates to explicit Heun on the undamped-like contact oscillation
    (h omega about 1 to 1.5 at 0.25 ms, where Heun amplifies by 1.02 to 1.16 per step), which
    launched a landing wheelset in the 850 N runs. The frame kernel refreshes the Jacobian at
    such an event instead of waiting for the next jacobian_interval frame.
    """
    changed = False
    for k in range(4):  # a loop, not any(<generator>): compiled without NRT
        changed = changed or _wheel_in_contact(cload, k) != jsig[k]
    return changed


@njit(cache=True, error_model="numpy", _nrt=False)
def _y_difference_sign(y, sgn, y_min, dy, step):  # type: ignore[no-untyped-def]
    """Direction (+1.0 or -1.0) of the lateral column's difference for one wheel.

    The contact kernel interpolates the geometry table linearly in y but takes the gap slope
    (the -slope * vy part of the normal penetration rate) per table cell, so the normal
    damping force jumps at every table node by P_DAMP_N * (slope change) * vy * cos(gamma)
    (the slope changes by 0.02 to 0.3 per node on the flange). A one-sided difference whose
    step straddles a node divides that jump by the step. Measured in the run-down's hunting
    limit cycle (vy about 0.2 m/s), 0.2 nm below a node at y = 2.15 mm: 1.7e7 instead of
    -6.5e5 1/s^2 in the lateral row, -3.5e8 instead of 1.05e7 in the roll row, and the block
    had a real eigenvalue of 3.3e3 1/s (2.3e3 to 6.5e3 in the other blow-ups), at or beyond
    the W-method's pole 1 / (gamma h) = 2343 1/s: W singular or indefinite, the step
    amplified hundreds of times. So the step is taken away from a node closer than two
    steps, and the perturbed position stays in the table cell of y (a cell is 5000 steps
    wide): the difference is then the derivative of the branch the state is on.

    y: wheelset lateral displacement; sgn: +1 left wheel, -1 right wheel (mirrored table:
    the wheel sees sgn * y); step: the perturbation of y (> 0).
    """
    xi = (sgn * y - y_min) / dy
    t = xi - math.floor(xi)
    margin = 2.0 * step / dy
    if sgn > 0.0:
        # +step moves the wheel's coordinate up: away from the upper node if it is close
        return -1.0 if t > 1.0 - margin else 1.0
    # the right wheel's coordinate moves down with +step
    return -1.0 if t < margin else 1.0


@njit(cache=True, error_model="numpy", _nrt=False)
def fast_jacobian(x, model, contact, work, held, scratch):  # type: ignore[no-untyped-def]
    """Finite-difference Jacobian jac[w] (11 x 11) of the contact-coupled block of wheelset w.

    Block order: z, roll, the rates of x, y, z, roll, yaw, spin, roller left, roller right, y.
    One-sided differences; each column perturbs one entry of the wheelset kinematics ws (or
    one roller's spin rate, which only its own wheel sees, so the other wheel is not
    re-evaluated). The y column is differenced per wheel forwards, or backwards where a
    forward step would leave the wheel's geometry-table cell (see _y_difference_sign). The
    drive and brake contributions to the diagonal are added analytically.
    Writes held.jac and held.jsig, the contact set the Jacobian was taken in (per wheel 1.0 in
    contact, 0.0 not; see contact_set_changed). Scratch: jbuf0, jbuf1 (the side contributions
    c0, c1) and blk0, blk1 (the block accelerations acc0, acc1).
    """
    jac, jsig = held.jac, held.jsig
    c0, c1, acc0, acc1 = scratch.jbuf0, scratch.jbuf1, scratch.blk0, scratch.blk1
    mp = model.mp
    P6, V6, ws, cload = work.P6, work.V6, work.ws, work.cload
    r0 = mp[M_R0]
    rr = mp[M_R_ROLLER]
    b0 = mp[M_B0]
    body_kinematics(x, model.pmap, P6, V6)
    for w in range(2):
        _fill_ws(P6, V6, x, w, ws)
        om_l = x[ROLLER0 + 2 * w]
        om_r = x[ROLLER0 + 2 * w + 1]
        vref = abs(om_l * rr)
        vref = max(vref, 1.0)
        dv = 1.0e-6 * vref
        # direction of the y column's difference for the left and the right wheel
        ysg0 = _y_difference_sign(ws[ck.WS_Y], 1.0, contact.y_min, contact.dy, _POS_STEP)
        ysg1 = _y_difference_sign(ws[ck.WS_Y], -1.0, contact.y_min, contact.dy, _POS_STEP)
        # jj = 0: unperturbed evaluation into c0/acc0; jj = j + 1: column j into c1/acc1.
        # One call site of the contact kernel keeps the compiled code (and compile time) small.
        for jj in range(N_FAST + 1):
            j = jj - 1
            step = 0.0
            if j in (0, 10):
                step = _POS_STEP
            elif j == 1:
                step = _POS_STEP / b0
            elif j in (5, 6):
                step = dv / b0
            elif j == 7:
                step = dv / r0
            elif j in (8, 9):
                step = dv / rr
            elif j > 0:
                step = dv
            c = c0 if j < 0 else c1
            iw = _JAC_WS[j] if 0 <= j < 8 else (ck.WS_Y if j == 10 else -1)
            orig = 0.0
            if iw >= 0:
                orig = ws[iw]
                ws[iw] = orig + step
            for s in range(2):
                if j in (8, 9) and s != j - 8:
                    # a roller spin rate is seen by its own wheel only: reuse the other side
                    for r in range(7):
                        c1[7 * s + r] = c0[7 * s + r]
                    continue
                om = om_l if s == 0 else om_r
                if j == 8 + s:
                    om = om + step
                ysg = ysg0 if s == 0 else ysg1
                if j == 10:
                    ws[iw] = orig + ysg * step
                _side_block_acc(w, s, om, model, contact, work, c)
                if j == 10 and ysg < 0.0:
                    # backward difference, stored as its forward mirror image
                    for r in range(7):
                        c1[7 * s + r] = 2.0 * c0[7 * s + r] - c1[7 * s + r]
            if j < 0:
                _assemble_block_acc(ws, c0, acc0)
                for sd in range(2):
                    jsig[2 * w + sd] = _wheel_in_contact(cload, 2 * w + sd)
                continue
            _assemble_block_acc(ws, c1, acc1)
            if iw >= 0:
                ws[iw] = orig
            inv = 1.0 / step
            for r in range(N_FAST):
                jac[w, r, j] = (acc1[r] - acc0[r]) * inv
        # drive P gain (analytic diagonal term; the brake stick band is not stiff)
        if mp[M_DRIVE_ON] > 0.5:
            jac[w, 8, 8] -= mp[M_KP] / mp[M_I_ROLLER]
            jac[w, 9, 9] -= mp[M_KP] / mp[M_I_ROLLER]


@njit(cache=True, error_model="numpy", _nrt=False)
def lu_factor_blocks(jac, gamma_h, lu, piv):  # type: ignore[no-untyped-def]
    """LU factors (partial pivoting) of W = I - gamma_h * J for each block."""
    n = N_FAST
    for w in range(jac.shape[0]):
        for r in range(n):
            for c in range(n):
                lu[w, r, c] = (1.0 if r == c else 0.0) - gamma_h * jac[w, r, c]
        for c in range(n):
            p = c
            big = abs(lu[w, c, c])
            for r in range(c + 1, n):
                if abs(lu[w, r, c]) > big:
                    big = abs(lu[w, r, c])
                    p = r
            piv[w, c] = p
            if p != c:
                for k in range(n):
                    tmp = lu[w, c, k]
                    lu[w, c, k] = lu[w, p, k]
                    lu[w, p, k] = tmp
            d = lu[w, c, c]
            for r in range(c + 1, n):
                lu[w, r, c] /= d
                f = lu[w, r, c]
                for k in range(c + 1, n):
                    lu[w, r, k] -= f * lu[w, c, k]


@njit(cache=True, error_model="numpy", _nrt=False)
def solve_blocks(vec, fidx, lu, piv, tmp):  # type: ignore[no-untyped-def]
    """In place: vec[fidx[w]] <- W_w^-1 vec[fidx[w]] for both wheelset blocks."""
    n = N_FAST
    for w in range(lu.shape[0]):
        for j in range(n):
            tmp[j] = vec[fidx[w, j]]
        for c in range(n):
            p = piv[w, c]
            if p != c:
                t = tmp[c]
                tmp[c] = tmp[p]
                tmp[p] = t
        for r in range(1, n):
            s = tmp[r]
            for k in range(r):
                s -= lu[w, r, k] * tmp[k]
            tmp[r] = s
        for r in range(n - 1, -1, -1):
            s = tmp[r]
            for k in range(r + 1, n):
                s -= lu[w, r, k] * tmp[k]
            tmp[r] = s / lu[w, r, r]
        for j in range(n):
            vec[fidx[w, j]] = tmp[j]


@njit(cache=True, error_model="numpy", _nrt=False)
def spectral_radius(jac, vec, tmp):  # type: ignore[no-untyped-def]
    """Spectral radius estimate over the blocks: Gelfand's formula rho = lim ||J^m v||^(1/m).

    The geometric mean of the growth over m = 60 normalised sweeps converges for complex pairs
    and non-normal blocks too (it over-estimates by at most C^(1/m) for a transient constant C,
    which only adds substeps).
    """
    n = N_FAST
    m = 60
    rho = 0.0
    for w in range(jac.shape[0]):
        for j in range(n):
            vec[j] = 1.0 + 0.1 * j
        nrm = 0.0
        for r in range(n):
            nrm += vec[r] * vec[r]
        nrm = math.sqrt(nrm)
        for r in range(n):
            vec[r] /= nrm
        logsum = 0.0
        for _ in range(m):
            nrm = 0.0
            for r in range(n):
                acc = 0.0
                for c in range(n):
                    acc += jac[w, r, c] * vec[c]
                tmp[r] = acc
                nrm += acc * acc
            nrm = math.sqrt(nrm)
            if nrm == 0.0:
                logsum = -1.0e300
                break
            logsum += math.log(nrm)
            for r in range(n):
                vec[r] = tmp[r] / nrm
        est = math.exp(logsum / m) if logsum > -1.0e299 else 0.0
        rho = max(rho, est)
    return rho


@njit(cache=True, error_model="numpy", _nrt=False)
def check_fault(x, model):  # type: ignore[no-untyped-def]
    """Fault code of state x (FAULT_*): non-finite, or beyond a fault limit of mp."""
    mp, qkind, fidx = model.mp, model.qkind, model.fidx
    for i in range(x.shape[0]):
        if not math.isfinite(x[i]):
            return FAULT_NAN
    for i in range(N_Q):
        if qkind[i] == 0:
            if abs(x[i]) > mp[M_MAXDISP]:
                return FAULT_DISPLACEMENT
        elif abs(x[i]) > mp[M_MAXROT]:
            return FAULT_ROTATION
    b0 = mp[M_B0]
    for w in range(2):
        z = x[fidx[w, 0]]
        roll = x[fidx[w, 1]]
        if -(z + b0 * roll) > mp[M_MAXPEN] or -(z - b0 * roll) > mp[M_MAXPEN]:
            return FAULT_PENETRATION
    return FAULT_NONE


@njit(cache=True, error_model="numpy", _nrt=False)
def _mass_phase(x, xd, inp, model, work, tacc, timing):  # type: ignore[no-untyped-def]
    """accelerations() with the mass-phase timing of rhs."""
    t0 = 0
    if timing:
        t0 = mono_ns()
    accelerations(x, xd, inp, model, work)
    if timing:
        tacc[PH_MASS] += mono_ns() - t0


@njit(cache=True, error_model="numpy", _nrt=False)
def frame_step(  # type: ignore[no-untyped-def]
    method,
    x,
    n_steps,
    h,
    refresh,
    timing,
    reuse,
    inp,
    model,
    couplings,
    contact,
    work,
    held,
    scratch,
    tacc,
):
    """Advance x in place by one output frame of n_steps steps of size h.

    method 0: linearly implicit Heun (ROS2 W-method, real-time variant);
    method 1: RK4 with held.nsub[0] substeps per step (full variant).
    refresh: recompute the block Jacobian (and the LU factors / substep count) first.
    held.jsig: contact set of the held Jacobian (fast_jacobian). Method 0 also refreshes the
    Jacobian before a step whose start state has another contact set (contact_set_changed): a
    wheel landing within the frame does not wait for the next frame (method 1 keeps the
    schedule).
    reuse: work.F6, work.troll and work.aux[A_MY] already hold the contact and coupling forces
    of x with the current friction rows (the previous frame's output evaluation): the first
    stage only redoes the input-dependent mass phase (bitwise the same derivative).
    Phase times [ns] are added to tacc when timing.
    """
    jac, jsig, lu, piv, nsub = held.jac, held.jsig, held.lu, held.piv, held.nsub
    xs, f1, f2, f3, f4 = scratch.xs, scratch.f1, scratch.f2, scratch.f3, scratch.f4
    k1, k2 = scratch.k1, scratch.k2
    t_frame = 0
    acc_before = 0
    if timing:
        t_frame = mono_ns()
        acc_before = tacc[PH_CONTACT] + tacc[PH_COUPLINGS] + tacc[PH_MASS]
    if refresh:
        tj = 0
        if timing:
            tj = mono_ns()
        fast_jacobian(x, model, contact, work, held, scratch)
        if timing:
            tacc[PH_CONTACT] += mono_ns() - tj
        if method == 0:
            lu_factor_blocks(jac, model.mp[M_GAMMA] * h, lu, piv)
        else:
            rho = spectral_radius(jac, scratch.blk0, scratch.blk1)
            n = math.ceil(h * rho / model.mp[M_RHO_TARGET])
            nsub[0] = n if n > 1 else 1
    n_state = x.shape[0]
    if method == 0:
        for st in range(n_steps):
            if st == 0 and reuse:
                _mass_phase(x, f1, inp, model, work, tacc, timing)
            else:
                rhs(x, f1, inp, model, couplings, contact, work, tacc, timing, False)
            # cload holds the loads of x here (from rhs; with reuse from the previous output
            # evaluation, already checked by run_frames): a wheel that landed or lifted off
            # since the Jacobian was taken gets a fresh one before this step's solve
            if not (st == 0 and (refresh or reuse)) and contact_set_changed(work.cload, jsig):
                tj = 0
                if timing:
                    tj = mono_ns()
                fast_jacobian(x, model, contact, work, held, scratch)
                lu_factor_blocks(jac, model.mp[M_GAMMA] * h, lu, piv)
                if timing:
                    tacc[PH_CONTACT] += mono_ns() - tj
            for i in range(n_state):
                k1[i] = f1[i]
            solve_blocks(k1, model.fidx, lu, piv, scratch.blk0)
            for i in range(n_state):
                xs[i] = x[i] + h * k1[i]
            rhs(xs, f2, inp, model, couplings, contact, work, tacc, timing, False)
            for i in range(n_state):
                k2[i] = f2[i] - 2.0 * k1[i]
            solve_blocks(k2, model.fidx, lu, piv, scratch.blk0)
            for i in range(n_state):
                x[i] += h * (1.5 * k1[i] + 0.5 * k2[i])
    else:
        ns = nsub[0]
        hs = h / ns
        for st in range(n_steps * ns):
            if st == 0 and reuse:
                _mass_phase(x, f1, inp, model, work, tacc, timing)
            else:
                rhs(x, f1, inp, model, couplings, contact, work, tacc, timing, False)
            for i in range(n_state):
                xs[i] = x[i] + 0.5 * hs * f1[i]
            rhs(xs, f2, inp, model, couplings, contact, work, tacc, timing, False)
            for i in range(n_state):
                xs[i] = x[i] + 0.5 * hs * f2[i]
            rhs(xs, f3, inp, model, couplings, contact, work, tacc, timing, False)
            for i in range(n_state):
                xs[i] = x[i] + hs * f3[i]
            rhs(xs, f4, inp, model, couplings, contact, work, tacc, timing, False)
            c6 = hs / 6.0
            for i in range(n_state):
                x[i] += c6 * (f1[i] + 2.0 * f2[i] + 2.0 * f3[i] + f4[i])
    if timing:
        total = mono_ns() - t_frame
        inner = tacc[PH_CONTACT] + tacc[PH_COUPLINGS] + tacc[PH_MASS] - acc_before
        tacc[PH_INTEGRATOR] += total - inner


#: Columns of the per-frame record of run_frames: time, state, aux, per-wheel contact summary.
N_WHEEL_SUMMARY = 5  #: normal force, Fx, Fy (sums over points), adhesion, longitudinal creepage
WS_SUM_N = 0
WS_SUM_FX = 1
WS_SUM_FY = 2
WS_SUM_ADH = 3
WS_SUM_NUX = 4


@njit(cache=True, error_model="numpy", _nrt=False)
def wheel_summary(ccont, out):  # type: ignore[no-untyped-def]
    """Per-wheel sums over contact points: out[k, WS_SUM_*]."""
    for k in range(4):
        n = 0.0
        fx = 0.0
        fy = 0.0
        nux = 0.0
        for p in range(ccont.shape[1]):
            if ccont[k, p, ck.CF_ACTIVE] > 0.5:
                n += ccont[k, p, ck.CF_N]
                fx += ccont[k, p, ck.CF_FX]
                fy += ccont[k, p, ck.CF_FY]
                if p == 0:
                    nux = ccont[k, p, ck.CF_NUX]
        out[k, WS_SUM_N] = n
        out[k, WS_SUM_FX] = fx
        out[k, WS_SUM_FY] = fy
        out[k, WS_SUM_ADH] = math.sqrt(fx * fx + fy * fy) / n if n > 0.0 else 0.0
        out[k, WS_SUM_NUX] = nux


@njit(cache=True, error_model="numpy", _nrt=False)
def run_frames(  # type: ignore[no-untyped-def]
    method,
    x,
    n_frames,
    frame0,
    jac_interval,
    timing_interval,
    n_steps,
    h,
    inp_seq,
    wrow_seq,
    rec,
    model_fields,
    couplings_fields,
    contact_fields,
    work_fields,
    held_fields,
    scratch_fields,
    tacc,
):
    """Run n_frames output frames with per-frame inputs; record each frame.

    inp_seq: float64[n_frames, N_INP]; wrow_seq: int64[n_frames, 4] friction rows;
    rec: float64[n_frames, 1 + N_STATE + N_AUX + 4 * N_WHEEL_SUMMARY] (filled when its first
    dimension is >= n_frames, else not written). frame0: index of the first frame (sets the
    Jacobian refresh and timing sample schedule). Returns (frames done, fault code); stops at
    the first fault with x holding the last good state.
    model_fields, couplings_fields, contact_fields, work_fields, held_fields, scratch_fields: a
    ModelData, a Couplings, a Contact, a Work, a HeldJacobian and a Scratch, or plain tuples of
    their fields (the fast way to call from Python, see the array containers).
    """
    model = ModelData(*model_fields)
    couplings = Couplings(*couplings_fields)
    contact = Contact(*contact_fields)
    work = Work(*work_fields)
    held = HeldJacobian(*held_fields)
    scratch = Scratch(*scratch_fields)
    xd, xb = scratch.xd, scratch.xb
    n_state = x.shape[0]
    record = rec.shape[0] >= n_frames
    code = check_fault(x, model)
    if code != FAULT_NONE:
        return 0, code
    for f in range(n_frames):
        frame = frame0 + f
        for k in range(4):
            contact.wrow[k] = wrow_seq[f, k]
        inp = inp_seq[f]
        # scheduled refresh, or (W-method only) a wheel landed / lifted off during the previous
        # frame: its output evaluation left the loads of x in cload. RK4 takes only its substep
        # count from the Jacobian; checking there would make run(n) differ from n calls of
        # run(1), whose first frame has no such loads (frame_step's per-step check covers
        # that for the W-method)
        refresh = frame % jac_interval == 0 or (
            method == 0 and f > 0 and contact_set_changed(work.cload, held.jsig)
        )
        timing = frame % timing_interval == 0
        # the previous frame's output evaluation holds the forces of x (same friction rows)
        reuse = f > 0
        for k in range(4):
            if wrow_seq[f, k] != wrow_seq[f - 1 if f > 0 else 0, k]:
                reuse = False
        for i in range(n_state):
            xb[i] = x[i]
        frame_step(
            method,
            x,
            n_steps,
            h,
            refresh,
            timing,
            reuse,
            inp,
            model,
            couplings,
            contact,
            work,
            held,
            scratch,
            tacc,
        )
        t0 = 0
        if timing:
            t0 = mono_ns()
        code = check_fault(x, model)
        if code != FAULT_NONE:
            for i in range(n_state):
                x[i] = xb[i]
            return f, code
        rhs(x, xd, inp, model, couplings, contact, work, tacc, False, True)
        if record:
            rec[f, 0] = (frame + 1) * n_steps * h
            for i in range(n_state):
                rec[f, 1 + i] = x[i]
            for i in range(N_AUX):
                rec[f, 1 + n_state + i] = work.aux[i]
            wheel_summary(work.ccont, scratch.summ)
            c = 1 + n_state + N_AUX
            for k in range(4):
                for j in range(N_WHEEL_SUMMARY):
                    rec[f, c + N_WHEEL_SUMMARY * k + j] = scratch.summ[k, j]
        if timing:
            tacc[PH_OUTPUT] += mono_ns() - t0
    return n_frames, FAULT_NONE
