"""Forward dynamics by the articulated body algorithm (Featherstone 2008, Table 7.1), O(n).

The three passes take the ``kinematics`` of :mod:`fmu_plant.robot_arm.kinematics`: in the base
frame (the runtime's, :func:`forward_dynamics`) or in the bodies' own frames (what codegen traces),
where a quantity goes from a body to its parent along the joint's steps.  Spatial vectors angular
first; an articulated inertia ``[[A, B], [B^T, C]]`` is the 21-tuple of A (6 entries), B (9,
row-major) and C (6).
"""
import math

from fmu_common.traceable import select, subroutine
from fmu_plant.robot_arm.frames import articulated_inertia_to_parent, motion_to_child
from fmu_plant.robot_arm.kinematics import base_frame_kinematics
from fmu_plant.robot_arm.model import check_length


@subroutine
def forward_dynamics(model, q, dq, tau):
    """``q''`` [rad/s^2 or m/s^2] from ``M(q) q'' = tau - C q' - G`` by the articulated body algorithm,
    armature included, friction not (add :func:`fmu_plant.robot_arm.friction.friction_torque` to
    ``tau``).  Raises ValueError if a joint's articulated inertia is not positive (M(q) singular: a
    joint that moves no mass or inertia and has no armature: :class:`SingularMassMatrix`), OverflowError if it
    is not a number.
    """
    check_length(model, q, "q")
    check_length(model, dq, "dq")
    check_length(model, tau, "tau")
    return articulated_body_algorithm(model, base_frame_kinematics(model, q), dq, tau)


def articulated_body_algorithm(model, kinematics, dq, tau):
    """q'' by the three passes, in the coordinates of ``kinematics`` (no checks of lengths)."""
    bias_acc, art, art_bias = bias_terms(model, kinematics, dq)
    gain, pivot, drive = articulated_inertias(model, kinematics, bias_acc, art, art_bias, tau)
    return joint_accelerations(model, kinematics, bias_acc, gain, pivot, drive)


class SingularMassMatrix(ValueError):
    """M(q) is singular: a joint's articulated inertia is not positive."""


def pivot_error(model, i, pivot):
    """The error of joint i's articulated inertia ``pivot`` that is not positive: OverflowError when it is
    not a number (a state or torque too large to compute with), else SingularMassMatrix (a ValueError)."""
    if select(pivot != pivot, True, pivot == math.inf):   # one test, not two: one fork of the native build
        return OverflowError(f"forward_dynamics: joint {model.joint_names[i]!r}: articulated inertia {pivot!r}")
    return SingularMassMatrix(f"forward_dynamics: joint {model.joint_names[i]!r} has articulated inertia {pivot!r}:"
                      " it moves no mass or inertia and has no armature, so M(q) is singular")


def bias_terms(model, kinematics, dq):
    """Pass 1, root to leaves: the velocities v_i = v_parent + S_i q'_i, the velocity-product
    accelerations c_i = v_parent x S_i q'_i, the rigid-body inertias and bias forces v_i x* I_i v_i;
    returns ``(bias_acc, art, art_bias)`` (c, I^A and p^A to start pass 2 from)."""
    motion, inertia, steps = kinematics
    n = model.n
    par = model.parents
    velocity = [None] * n
    bias_acc = [None] * n
    art = [None] * n
    art_bias = [None] * n
    for i in range(n):
        s0, s1, s2, s3, s4, s5 = motion[i]
        qd = dq[i]
        b0 = s0 * qd
        b1 = s1 * qd
        b2 = s2 * qd
        b3 = s3 * qd
        b4 = s4 * qd
        b5 = s5 * qd
        p = par[i]
        if p < 0:
            w0, w1, w2, u0, u1, u2 = b0, b1, b2, b3, b4, b5
        else:
            v0, v1, v2, v3, v4, v5 = velocity[p] if steps is None else motion_to_child(steps[i], velocity[p])
            w0 = v0 + b0
            w1 = v1 + b1
            w2 = v2 + b2
            u0 = v3 + b3
            u1 = v4 + b4
            u2 = v5 + b5
            bias_acc[i] = (v1 * b2 - v2 * b1, v2 * b0 - v0 * b2, v0 * b1 - v1 * b0,
                           v1 * b5 - v2 * b4 + v4 * b2 - v5 * b1, v2 * b3 - v0 * b5 + v5 * b0 - v3 * b2,
                           v0 * b4 - v1 * b3 + v3 * b1 - v4 * b0)
        velocity[i] = (w0, w1, w2, u0, u1, u2)
        m, hx, hy, hz, jxx, jxy, jxz, jyy, jyz, jzz = inertia[i]
        # k = I v (momentum), p = v x* k
        k0 = jxx * w0 + jxy * w1 + jxz * w2 + hy * u2 - hz * u1
        k1 = jxy * w0 + jyy * w1 + jyz * w2 + hz * u0 - hx * u2
        k2 = jxz * w0 + jyz * w1 + jzz * w2 + hx * u1 - hy * u0
        k3 = m * u0 - hy * w2 + hz * w1
        k4 = m * u1 - hz * w0 + hx * w2
        k5 = m * u2 - hx * w1 + hy * w0
        art_bias[i] = (w1 * k2 - w2 * k1 + u1 * k5 - u2 * k4, w2 * k0 - w0 * k2 + u2 * k3 - u0 * k5,
                       w0 * k1 - w1 * k0 + u0 * k4 - u1 * k3, w1 * k5 - w2 * k4, w2 * k3 - w0 * k5,
                       w0 * k4 - w1 * k3)
        # the rigid body's 6x6 inertia: A = J, B = h x, C = m 1
        art[i] = (jxx, jxy, jxz, jyy, jyz, jzz, 0.0, -hz, hy, hz, 0.0, -hx, -hy, hx, 0.0, m, 0.0, 0.0, m, 0.0, m)
    return bias_acc, art, art_bias


def articulated_inertias(model, kinematics, bias_acc, art, art_bias, tau):
    """Pass 2, leaves to root: U_i = I^A_i S_i, D_i = S_i^T U_i (+ armature), u_i = tau_i - S_i^T p^A_i,
    and each joint's I^A - U U^T / D and p^A + I^A c + U u / D added into its parent's (``art``,
    ``art_bias`` are updated in place); returns ``(gain, pivot, drive)`` of each joint: U, D, u."""
    motion, _, steps = kinematics
    n = model.n
    par = model.parents
    arm = model.armature
    gain = [None] * n
    pivot = [0.0] * n
    drive = [0.0] * n
    for i in range(n - 1, -1, -1):
        (A00, A01, A02, A11, A12, A22, B00, B01, B02, B10, B11, B12, B20, B21, B22,
         C00, C01, C02, C11, C12, C22) = art[i]
        s0, s1, s2, s3, s4, s5 = motion[i]
        U0 = A00 * s0 + A01 * s1 + A02 * s2 + B00 * s3 + B01 * s4 + B02 * s5
        U1 = A01 * s0 + A11 * s1 + A12 * s2 + B10 * s3 + B11 * s4 + B12 * s5
        U2 = A02 * s0 + A12 * s1 + A22 * s2 + B20 * s3 + B21 * s4 + B22 * s5
        U3 = B00 * s0 + B10 * s1 + B20 * s2 + C00 * s3 + C01 * s4 + C02 * s5
        U4 = B01 * s0 + B11 * s1 + B21 * s2 + C01 * s3 + C11 * s4 + C12 * s5
        U5 = B02 * s0 + B12 * s1 + B22 * s2 + C02 * s3 + C12 * s4 + C22 * s5
        D = s0 * U0 + s1 * U1 + s2 * U2 + s3 * U3 + s4 * U4 + s5 * U5 + arm[i]
        if not D > 0.0:
            raise pivot_error(model, i, D)
        p0, p1, p2, p3, p4, p5 = art_bias[i]
        u = tau[i] - (s0 * p0 + s1 * p1 + s2 * p2 + s3 * p3 + s4 * p4 + s5 * p5)
        gain[i] = (U0, U1, U2, U3, U4, U5)
        pivot[i] = D
        drive[i] = u
        p = par[i]
        if p < 0:
            continue
        r = 1.0 / D
        W0 = U0 * r
        W1 = U1 * r
        W2 = U2 * r
        W3 = U3 * r
        W4 = U4 * r
        W5 = U5 * r
        A00 -= W0 * U0
        A01 -= W0 * U1
        A02 -= W0 * U2
        A11 -= W1 * U1
        A12 -= W1 * U2
        A22 -= W2 * U2
        B00 -= W0 * U3
        B01 -= W0 * U4
        B02 -= W0 * U5
        B10 -= W1 * U3
        B11 -= W1 * U4
        B12 -= W1 * U5
        B20 -= W2 * U3
        B21 -= W2 * U4
        B22 -= W2 * U5
        C00 -= W3 * U3
        C01 -= W3 * U4
        C02 -= W3 * U5
        C11 -= W4 * U4
        C12 -= W4 * U5
        C22 -= W5 * U5
        c0, c1, c2, c3, c4, c5 = bias_acc[i]
        f0 = p0 + A00 * c0 + A01 * c1 + A02 * c2 + B00 * c3 + B01 * c4 + B02 * c5 + W0 * u
        f1 = p1 + A01 * c0 + A11 * c1 + A12 * c2 + B10 * c3 + B11 * c4 + B12 * c5 + W1 * u
        f2 = p2 + A02 * c0 + A12 * c1 + A22 * c2 + B20 * c3 + B21 * c4 + B22 * c5 + W2 * u
        f3 = p3 + B00 * c0 + B10 * c1 + B20 * c2 + C00 * c3 + C01 * c4 + C02 * c5 + W3 * u
        f4 = p4 + B01 * c0 + B11 * c1 + B21 * c2 + C01 * c3 + C11 * c4 + C12 * c5 + W4 * u
        f5 = p5 + B02 * c0 + B12 * c1 + B22 * c2 + C02 * c3 + C12 * c4 + C22 * c5 + W5 * u
        if steps is not None:
            ((A00, A01, A02, A11, A12, A22, B00, B01, B02, B10, B11, B12, B20, B21, B22, C00, C01, C02, C11, C12, C22),
             (f0, f1, f2, f3, f4, f5)) = articulated_inertia_to_parent(
                steps[i], (A00, A01, A02, A11, A12, A22, B00, B01, B02, B10, B11, B12, B20, B21, B22,
                           C00, C01, C02, C11, C12, C22), (f0, f1, f2, f3, f4, f5))
        x0, x1, x2, x3, x4, x5, x6, x7, x8, x9, x10, x11, x12, x13, x14, x15, x16, x17, x18, x19, x20 = art[p]
        art[p] = (x0 + A00, x1 + A01, x2 + A02, x3 + A11, x4 + A12, x5 + A22, x6 + B00, x7 + B01, x8 + B02,
                  x9 + B10, x10 + B11, x11 + B12, x12 + B20, x13 + B21, x14 + B22, x15 + C00, x16 + C01,
                  x17 + C02, x18 + C11, x19 + C12, x20 + C22)
        y0, y1, y2, y3, y4, y5 = art_bias[p]
        art_bias[p] = (y0 + f0, y1 + f1, y2 + f2, y3 + f3, y4 + f4, y5 + f5)
    return gain, pivot, drive


def joint_accelerations(model, kinematics, bias_acc, gain, pivot, drive):
    """Pass 3, root to leaves, the base accelerating against gravity: a' = a_parent + c_i,
    q''_i = (u_i - U_i^T a') / D_i, a_i = a' + S_i q''_i; returns q''."""
    motion, _, steps = kinematics
    n = model.n
    par = model.parents
    accel = [None] * n
    ddq = [0.0] * n
    for i in range(n):
        p = par[i]
        a = model.base_acceleration if p < 0 else accel[p]
        a0, a1, a2, a3, a4, a5 = a if steps is None else motion_to_child(steps[i], a)
        if p >= 0:
            c0, c1, c2, c3, c4, c5 = bias_acc[i]
            a0 += c0
            a1 += c1
            a2 += c2
            a3 += c3
            a4 += c4
            a5 += c5
        U0, U1, U2, U3, U4, U5 = gain[i]
        x = (drive[i] - (U0 * a0 + U1 * a1 + U2 * a2 + U3 * a3 + U4 * a4 + U5 * a5)) / pivot[i]
        ddq[i] = x
        s0, s1, s2, s3, s4, s5 = motion[i]
        accel[i] = (a0 + s0 * x, a1 + s1 * x, a2 + s2 * x, a3 + s3 * x, a4 + s4 * x, a5 + s5 * x)
    return ddq
