"""The joint-space inertia matrix M(q) by the composite rigid body algorithm (Featherstone 2008,
Table 6.2), in the coordinates of :mod:`fmu_plant.robot_arm.kinematics`."""
from fmu_common.traceable import subroutine
from fmu_plant.robot_arm.frames import force_to_parent, rigid_inertia_to_parent
from fmu_plant.robot_arm.kinematics import base_frame_kinematics
from fmu_plant.robot_arm.model import check_length
from fmu_plant.robot_arm.rnea import recursive_newton_euler


def mass_matrix(model, q):
    """``M(q)`` [kg m^2, kg m or kg], n x n, exactly symmetric, armature on the diagonal; ``q`` of length
    ``model.n`` [rad or m]."""
    check_length(model, q, "q")
    return composite_rigid_body_algorithm(model, base_frame_kinematics(model, q))


@subroutine
def mass_matrix_and_bias(model, q, dq):
    """``(M(q), C(q, q') q' + G(q))`` from one pass of kinematics, as :func:`mass_matrix` and
    :func:`fmu_plant.robot_arm.rnea.bias_forces`."""
    check_length(model, q, "q")
    check_length(model, dq, "dq")
    kinematics = base_frame_kinematics(model, q)
    return composite_rigid_body_algorithm(model, kinematics), recursive_newton_euler(model, kinematics, dq)


def composite_rigid_body_algorithm(model, kinematics):
    """M(q), leaves to root: each body's composite inertia Ic_i (its subtree's), F = Ic_i S_i carried up
    the path to the base, M_ij = S_j^T F for each joint j on it (no checks of lengths)."""
    motion, inertia, steps = kinematics
    n = model.n
    par = model.parents
    arm = model.armature
    composite = list(inertia)
    out = [[0.0] * n for _ in range(n)]
    for i in range(n - 1, -1, -1):
        m, hx, hy, hz, jxx, jxy, jxz, jyy, jyz, jzz = composite[i]
        s0, s1, s2, s3, s4, s5 = motion[i]
        # F = Ic S
        f0 = jxx * s0 + jxy * s1 + jxz * s2 + hy * s5 - hz * s4
        f1 = jxy * s0 + jyy * s1 + jyz * s2 + hz * s3 - hx * s5
        f2 = jxz * s0 + jyz * s1 + jzz * s2 + hx * s4 - hy * s3
        f3 = m * s3 - hy * s2 + hz * s1
        f4 = m * s4 - hz * s0 + hx * s2
        f5 = m * s5 - hx * s1 + hy * s0
        row = out[i]
        row[i] = s0 * f0 + s1 * f1 + s2 * f2 + s3 * f3 + s4 * f4 + s5 * f5 + arm[i]
        k = i
        j = par[i]
        while j >= 0:
            if steps is not None:
                f0, f1, f2, f3, f4, f5 = force_to_parent(steps[k], (f0, f1, f2, f3, f4, f5))
            t0, t1, t2, t3, t4, t5 = motion[j]
            x = t0 * f0 + t1 * f1 + t2 * f2 + t3 * f3 + t4 * f4 + t5 * f5
            row[j] = x
            out[j][i] = x
            k = j
            j = par[j]
        p = par[i]
        if p >= 0:
            if steps is not None:
                m, hx, hy, hz, jxx, jxy, jxz, jyy, jyz, jzz = rigid_inertia_to_parent(steps[i], composite[i])
            a = composite[p]
            composite[p] = (a[0] + m, a[1] + hx, a[2] + hy, a[3] + hz, a[4] + jxx, a[5] + jxy, a[6] + jxz,
                            a[7] + jyy, a[8] + jyz, a[9] + jzz)
    return out
