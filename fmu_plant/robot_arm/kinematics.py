"""Kinematics: what the algorithms of :mod:`crba`, :mod:`rnea`, :mod:`aba` and :mod:`ltdl` take about
the bodies at q, in one of two choices of coordinates, as ``kinematics = (motion, inertia, steps)``:
per joint its motion subspace S (a 6-tuple), its body's inertia ``(m, h, J)`` (a 10-tuple), and the
transform from its body's frame to its parent's (the steps of :mod:`frames`), or ``steps`` None when
every quantity is in the base frame.

* :func:`base_frame_kinematics`: everything in the base frame (S and I depend on q; no transforms
  between bodies).  The runtime's, where no generated code applies.
* :func:`body_frame_kinematics`: each body in its own frame (S a constant unit vector, I constant,
  the transforms short chains of steps).  What codegen traces: the constants fold.
"""
import math

from fmu_common.traceable import choose
from fmu_plant.robot_arm.frames import exact

#: a joint's motion subspace in its own body's frame, whose z is the joint's axis
REVOLUTE_AXIS = (0.0, 0.0, 1.0, 0.0, 0.0, 0.0)
PRISMATIC_AXIS = (0.0, 0.0, 0.0, 0.0, 0.0, 1.0)


# Why two: run as plain Python, the algorithms take about a third of the time on these as on the body
# frames' (timeit, best of 9: the UR5's forward dynamics 55 us against 170, M and the bias 49 against
# 141), whose steps loop and fold nothing untraced; traced, the body frames' give about half the code
# (the UR5's forward dynamics by L^T D L: 976 operations against 1805 traced on these).
def base_frame_kinematics(model, q):
    """``(motion, inertia, None)``: per joint its motion subspace S(q) and its body's inertia I(q), both in
    the base frame at the base origin (S of Featherstone 2008, Table 4.1, and I of eq. 2.63, each body's
    pose composed along the tree), so that the algorithms need no transform between bodies."""
    n = model.n
    frames = [None] * n
    motion = [None] * n
    inertia = [None] * n
    cos, sin = math.cos, math.sin
    i = 0
    for (p, prismatic, e00, e01, e02, e10, e11, e12, e20, e21, e22, tx, ty, tz,
         m, cx, cy, cz, ixx, ixy, ixz, iyy, iyz, izz, rotational) in model.kinematic_tree:
        if p < 0:
            p00, p01, p02, p10, p11, p12, p20, p21, p22 = e00, e01, e02, e10, e11, e12, e20, e21, e22
            ox, oy, oz = tx, ty, tz
        else:
            r00, r01, r02, r10, r11, r12, r20, r21, r22, px, py, pz = frames[p]
            p00 = r00 * e00 + r01 * e10 + r02 * e20
            p01 = r00 * e01 + r01 * e11 + r02 * e21
            p02 = r00 * e02 + r01 * e12 + r02 * e22
            p10 = r10 * e00 + r11 * e10 + r12 * e20
            p11 = r10 * e01 + r11 * e11 + r12 * e21
            p12 = r10 * e02 + r11 * e12 + r12 * e22
            p20 = r20 * e00 + r21 * e10 + r22 * e20
            p21 = r20 * e01 + r21 * e11 + r22 * e21
            p22 = r20 * e02 + r21 * e12 + r22 * e22
            ox = px + r00 * tx + r01 * ty + r02 * tz
            oy = py + r10 * tx + r11 * ty + r12 * tz
            oz = pz + r20 * tx + r21 * ty + r22 * tz
        qi = q[i]
        if prismatic:
            r00, r01, r10, r11, r20, r21 = p00, p01, p10, p11, p20, p21
            ox += qi * p02
            oy += qi * p12
            oz += qi * p22
            motion[i] = (0.0, 0.0, 0.0, p02, p12, p22)
        else:
            c = cos(qi)
            s = sin(qi)
            r00 = c * p00 + s * p01
            r01 = c * p01 - s * p00
            r10 = c * p10 + s * p11
            r11 = c * p11 - s * p10
            r20 = c * p20 + s * p21
            r21 = c * p21 - s * p20
            motion[i] = (p02, p12, p22, oy * p22 - oz * p12, oz * p02 - ox * p22, ox * p12 - oy * p02)
        frames[i] = (r00, r01, p02, r10, r11, p12, r20, r21, p22, ox, oy, oz)
        gx = ox + r00 * cx + r01 * cy + p02 * cz
        gy = oy + r10 * cx + r11 * cy + p12 * cz
        gz = oz + r20 * cx + r21 * cy + p22 * cz
        hx = m * gx
        hy = m * gy
        hz = m * gz
        xx = hx * gx
        yy = hy * gy
        zz = hz * gz
        # a select, not an if: on a traced model (fmu_build.native) the flag is traced and an if would fork
        # the build once per body; on numbers exactly the branch the flag takes
        def turned():
            t00 = r00 * ixx + r01 * ixy + p02 * ixz
            t01 = r00 * ixy + r01 * iyy + p02 * iyz
            t02 = r00 * ixz + r01 * iyz + p02 * izz
            t10 = r10 * ixx + r11 * ixy + p12 * ixz
            t11 = r10 * ixy + r11 * iyy + p12 * iyz
            t12 = r10 * ixz + r11 * iyz + p12 * izz
            t20 = r20 * ixx + r21 * ixy + p22 * ixz
            t21 = r20 * ixy + r21 * iyy + p22 * iyz
            t22 = r20 * ixz + r21 * iyz + p22 * izz
            return (m, hx, hy, hz,
                    t00 * r00 + t01 * r01 + t02 * p02 + yy + zz,
                    t00 * r10 + t01 * r11 + t02 * p12 - hx * gy,
                    t00 * r20 + t01 * r21 + t02 * p22 - hx * gz,
                    t10 * r10 + t11 * r11 + t12 * p12 + xx + zz,
                    t10 * r20 + t11 * r21 + t12 * p22 - hy * gz,
                    t20 * r20 + t21 * r21 + t22 * p22 + xx + yy)

        def point():
            return (m, hx, hy, hz, yy + zz, -hx * gy, -hx * gz, xx + zz, -hy * gz, xx + yy)

        inertia[i] = choose(rotational, turned, point)
        i += 1
    return motion, inertia, None


def joint_steps(model, q, cos=math.cos, sin=math.sin):
    """Per joint, the transform from its body's frame to its parent's: the joint's by q, then its frame's
    (X_J and X_T of Featherstone 2008, section 4.2), as steps in order: ``(0, i, j, c, s)`` a rotation by
    (c, s) in the plane of axes i, j (x_i' = c x_i - s x_j, x_j' = s x_i + c x_j), ``(1, E)`` a rotation
    by a 3 x 3 E, ``(2, ox, oy, oz)`` a shift of the origin to o (in the current axes)."""
    steps = []
    for (p, prismatic, e00, e01, e02, e10, e11, e12, e20, e21, e22, tx, ty, tz), angles, qi in zip(
            model.joint_frames, model.joint_frame_angles, q):
        chain = []
        if angles is None:
            if prismatic:
                chain.append((2, 0.0, 0.0, qi))
            else:
                chain.append((0, 0, 1, cos(qi), sin(qi)))
            chain.append((1, (e00, e01, e02, e10, e11, e12, e20, e21, e22)))
        else:
            (ca, sa), (cal, sal), b = angles
            if prismatic:
                chain.append((2, 0.0, 0.0, qi))
                if b != 0.0:
                    chain.append((0, 0, 1, exact(cos(b)), exact(sin(b))))
            else:
                angle = qi + b if b != 0.0 else qi
                chain.append((0, 0, 1, cos(angle), sin(angle)))
            if not (cal == 1.0 and sal == 0.0):
                chain.append((0, 1, 2, cal, sal))
            if not (ca == 1.0 and sa == 0.0):
                chain.append((0, 0, 1, ca, sa))
        if tx != 0.0 or ty != 0.0 or tz != 0.0:
            chain.append((2, tx, ty, tz))
        steps.append(tuple(chain))
    return steps


def body_frame_kinematics(model, q, cos=math.cos, sin=math.sin):
    """``(motion, inertia, steps)`` in the bodies' own frames: each joint's constant axis, each body's
    constant inertia about its frame's origin, and each joint's :func:`joint_steps` (``cos`` and ``sin``
    of q: codegen passes symbolic ones)."""
    return (tuple(PRISMATIC_AXIS if frame[1] else REVOLUTE_AXIS for frame in model.joint_frames),
            model.body_inertias, joint_steps(model, q, cos, sin))
