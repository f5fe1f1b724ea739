"""What every robot FMU (arm, controllers, trajectory) declares per joint, from the baked robot's
joint list alone: labels naming the URDF joints and the declared types of each quantity."""
from fmu_common.units import JOINT_QUANTITIES


class Joints:
    """The moving joints of a baked robot dict (``RobotModel.to_dict()``): ``name``, ``n``,
    ``joint_names``, ``joint_types`` -- what a model that needs no dynamics reads of it."""

    def __init__(self, robot):
        self.name = robot["name"]
        self.joint_names = tuple(joint["name"] for joint in robot["joints"])
        self.joint_types = tuple(joint["type"] for joint in robot["joints"])
        self.n = len(self.joint_names)


def joint_labels(model):
    """``'joint <i> (<URDF name>, <type>)'`` for each joint of ``model``."""
    return [f"joint {i} ({name}, {kind})" for i, (name, kind) in
            enumerate(zip(model.joint_names, model.joint_types), start=1)]


def joint_types_of(model, quantity):
    """The declared type of ``quantity`` (0 position, 1 velocity, 2 acceleration, 3 effort,
    4 damping, 5 armature) for each joint of ``model``."""
    return [JOINT_QUANTITIES[kind][quantity] for kind in model.joint_types]
