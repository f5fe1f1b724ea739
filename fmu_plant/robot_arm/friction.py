"""The joints' friction, apart from the rigid-body dynamics (a plant adds it to the drive torque)."""
from fmu_common.traceable import select
from fmu_plant.robot_arm.model import check_length


def friction_torque(model, dq):
    """The joints' friction torque on the arm [N m or N]: ``-damping * q' - friction * sign(q')``,
    ``sign(0) = 0``; a plant adds it to the drive torque (zero by default)."""
    check_length(model, dq, "dq")
    # selects, not ifs: the native build follows them in the arm's sub-step loop
    return [-d * v - select(v > 0.0, f, select(v < 0.0, -f, 0.0))
            for d, f, v in zip(model.damping, model.friction, dq)]
