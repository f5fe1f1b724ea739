"""A fixed-base robot arm (a kinematic tree of rigid bodies) as data: :class:`RobotModel`, built from a
plain dict (or a URDF by :mod:`fmu_plant.robot_arm.urdf`) and validated, and :func:`with_parameters`.

The model precomputes what does not depend on the state: each joint's frame with its axis as z and
its body in that frame (``kinematic_tree``, for the base-frame kinematics), and the turned body frames
with each body's inertia about its own origin (``joint_frames``, ``joint_frame_angles``,
``body_inertias``, for the body-frame kinematics); see :mod:`fmu_plant.robot_arm.kinematics`.  SI
units.  Conventions: docs/robots.md ("The robot model in the code").  Standard library only.
"""
import copy
import math

from fmu_common.traceable import choose, traced

from fmu_plant.robot_arm.frames import (axis_frame, body_inertia, mat3_mul, mat3_t, mat3_vec, turned_body,
                                        turned_body_frames)

JOINT_TYPES = ("revolute", "continuous", "prismatic")
DEFAULT_GRAVITY = (0.0, 0.0, -9.81)
_ORTHONORMAL_TOLERANCE = 1e-9
_INERTIA_TOLERANCE = 1e-6      # relative, for positive semi-definiteness and the triangle inequality


def inertia_problem(inertia, tolerance=_INERTIA_TOLERANCE):
    """Why a 3x3 rotational inertia (about the COM) is physically impossible (a sentence), or None if
    it is fine: symmetric, positive semi-definite, triangle inequality, within ``tolerance`` relative."""
    from fmu_common.linalg import symmetric_eigenvalues

    flat = [x for row in inertia for x in row]
    if len(inertia) != 3 or any(len(row) != 3 for row in inertia):
        return "the inertia tensor is not 3 x 3"
    if not all((traced(x) or isinstance(x, (int, float))) and math.isfinite(x) for x in flat):
        return "the inertia tensor has an entry that is not a finite number"
    scale = max(abs(x) for x in flat)
    # a zero inertia is fine; so say the checks below, but an if on a traced scale would fork the build
    if not traced(scale) and scale == 0.0:
        return None
    for i in range(3):
        for j in range(i):
            if abs(inertia[i][j] - inertia[j][i]) > 1e-12 * scale:
                return "the inertia tensor is not symmetric"
    moments = symmetric_eigenvalues(inertia)
    tol = tolerance * max(abs(x) for x in moments)
    if moments[0] < -tol:
        return ("the inertia tensor is not positive semi-definite (principal moments "
                + ", ".join(f"{x:.6g}" for x in moments) + ")")
    if moments[0] + moments[1] < moments[2] - tol:
        return ("the principal moments " + ", ".join(f"{x:.6g}" for x in moments)
                + f" violate the triangle inequality ({moments[0]:.6g} + {moments[1]:.6g} < {moments[2]:.6g})")
    return None


def _number(value, where, minimum=None):
    # a traced value (fmu_build.native: a parameter) is a float; it is checked as one
    if not traced(value) and (isinstance(value, bool) or not isinstance(value, (int, float))) \
            or not math.isfinite(value):
        raise ValueError(f"{where}: expected a finite number, got {value!r}")
    value = value if traced(value) else float(value)
    if minimum is not None and value < minimum:
        raise ValueError(f"{where}: must be >= {minimum}, got {value!r}")
    return value


def _vector3(value, where):
    if not isinstance(value, (list, tuple)) or len(value) != 3:
        raise ValueError(f"{where}: expected 3 numbers, got {value!r}")
    return [_number(x, f"{where}[{k}]") for k, x in enumerate(value)]


def _matrix3(value, where):
    if not isinstance(value, (list, tuple)) or len(value) != 3:
        raise ValueError(f"{where}: expected a 3 x 3 matrix (3 rows of 3), got {value!r}")
    return [_vector3(row, f"{where}[{k}]") for k, row in enumerate(value)]


def _check_rotation(r, where):
    rtr = mat3_mul(mat3_t(r), r)
    error = max(abs(rtr[i][j] - (1.0 if i == j else 0.0)) for i in range(3) for j in range(3))
    det = (r[0][0] * (r[1][1] * r[2][2] - r[1][2] * r[2][1]) - r[0][1] * (r[1][0] * r[2][2] - r[1][2] * r[2][0])
           + r[0][2] * (r[1][0] * r[2][1] - r[1][1] * r[2][0]))
    if error > _ORTHONORMAL_TOLERANCE or det < 0.0:
        raise ValueError(f"{where}: not a rotation matrix (|R^T R - I| = {error:.3g}, det = {det:.6g})")


# --------------------------------------------------------------------------------------------
# The model

def base_subtree_roots(parents):
    """For each joint, the joint of its subtree that hangs from the fixed base (``parents``: each
    joint's parent, -1 the base, parents first).  Different subtrees do not interact."""
    roots = []
    for parent in parents:
        roots.append(len(roots) if parent < 0 else roots[parent])
    return roots


class RobotModel:
    """A fixed-base kinematic tree of rigid bodies, built from a plain dict.

    Build it with :meth:`from_dict` (or :func:`fmu_plant.robot_arm.urdf.load_urdf`); :meth:`to_dict`
    gives back the dict (docs/robots.md, "The model as data"), a Python literal once ``repr``'d.
    Attributes: ``name``; ``n`` (the length of q); ``joint_names``, ``joint_types``, ``body_names``,
    ``parents``, ``gravity``, ``armature``, ``damping``, ``friction``, ``masses``, ``limits`` (tuples).
    Precomputed for the algorithms (tuples, per joint): ``kinematic_tree``, ``(parent, prismatic, E (9),
    t (3), mass, com (3), inertia about the com (Ixx, Ixy, Ixz, Iyy, Iyz, Izz), rotational)`` with E, t
    the joint frame in its parent body's frame and the body in its own, every frame's z its joint's axis;
    ``joint_frames`` (the first 14 of those, the body frames turned, as
    :func:`fmu_plant.robot_arm.frames.turned_body_frames` gives them), ``joint_frame_angles``,
    ``body_inertias`` (each ``(m, h, J)`` about its turned frame's origin) and ``base_acceleration``
    (minus gravity, a spatial acceleration).
    """

    def __init__(self, data):
        if not isinstance(data, dict):
            raise ValueError(f"a robot model is a dict, got {type(data).__name__}")
        unknown = set(data) - {"name", "gravity", "joints"}
        if unknown:
            raise ValueError(f"robot model: unknown keys {sorted(unknown)}")
        name = data.get("name", "robot")
        if not isinstance(name, str):
            raise ValueError(f"name: expected a string, got {name!r}")
        gravity = _vector3(data.get("gravity", list(DEFAULT_GRAVITY)), "gravity")
        joints = data.get("joints")
        if not isinstance(joints, (list, tuple)) or not joints:
            raise ValueError("joints: expected a non-empty list of moving joints")
        clean = [self._check_joint(j, k, len(joints)) for k, j in enumerate(joints)]
        names = [j["name"] for j in clean]
        if len(set(names)) != len(names):
            dup = sorted({x for x in names if names.count(x) > 1})
            raise ValueError(f"joints: duplicate joint names {dup}")
        self._data = {"name": name, "gravity": gravity, "joints": clean}
        self._precompute()

    @staticmethod
    def _check_joint(joint, k, n):
        where = f"joints[{k}]"
        if not isinstance(joint, dict):
            raise ValueError(f"{where}: expected a dict, got {type(joint).__name__}")
        allowed = {"name", "type", "parent", "origin", "axis", "limits", "damping", "friction", "armature", "body"}
        unknown = set(joint) - allowed
        if unknown:
            raise ValueError(f"{where}: unknown keys {sorted(unknown)}")
        for key in ("name", "type", "parent", "origin", "axis", "body"):
            if key not in joint:
                raise ValueError(f"{where}: missing key {key!r}")
        name = joint["name"]
        if not isinstance(name, str) or not name:
            raise ValueError(f"{where}.name: expected a non-empty string, got {name!r}")
        where = f"joints[{k}] ({name!r})"
        jtype = joint["type"]
        if jtype not in JOINT_TYPES:
            raise ValueError(f"{where}.type: {jtype!r} is not one of {', '.join(JOINT_TYPES)}")
        parent = joint["parent"]
        if isinstance(parent, bool) or not isinstance(parent, int) or not -1 <= parent < k:
            raise ValueError(f"{where}.parent: expected -1 (the base) or the index of an earlier joint"
                             f" (0..{k - 1}), got {parent!r}")
        origin = joint["origin"]
        if not isinstance(origin, dict) or set(origin) != {"rotation", "translation"}:
            raise ValueError(f"{where}.origin: expected {{'rotation': 3x3, 'translation': 3}}, got {origin!r}")
        rotation = _matrix3(origin["rotation"], f"{where}.origin.rotation")
        _check_rotation(rotation, f"{where}.origin.rotation")
        translation = _vector3(origin["translation"], f"{where}.origin.translation")
        axis = _vector3(joint["axis"], f"{where}.axis")
        norm = math.sqrt(sum(x * x for x in axis))
        if norm < 1e-12:
            raise ValueError(f"{where}.axis: has zero length {axis!r}")
        axis = [x / norm for x in axis]
        limits = joint.get("limits")
        if limits is not None:
            if not isinstance(limits, dict) or set(limits) != {"lower", "upper", "effort", "velocity"}:
                raise ValueError(f"{where}.limits: expected None or a dict with lower, upper, effort, velocity;"
                                 f" got {limits!r}")
            limits = {key: (None if limits[key] is None else _number(limits[key], f"{where}.limits.{key}"))
                      for key in ("lower", "upper", "effort", "velocity")}
            if limits["lower"] is not None and limits["upper"] is not None and limits["lower"] > limits["upper"]:
                raise ValueError(f"{where}.limits: lower {limits['lower']!r} > upper {limits['upper']!r}")
        damping = _number(joint.get("damping", 0.0), f"{where}.damping", 0.0)
        friction = _number(joint.get("friction", 0.0), f"{where}.friction", 0.0)
        armature = _number(joint.get("armature", 0.0), f"{where}.armature", 0.0)
        body = joint["body"]
        if not isinstance(body, dict):
            raise ValueError(f"{where}.body: expected a dict, got {body!r}")
        unknown = set(body) - {"name", "links", "mass", "com", "inertia"}
        if unknown:
            raise ValueError(f"{where}.body: unknown keys {sorted(unknown)}")
        for key in ("mass", "com", "inertia"):
            if key not in body:
                raise ValueError(f"{where}.body: missing key {key!r}")
        body_name = body.get("name", name + "_body")
        if not isinstance(body_name, str):
            raise ValueError(f"{where}.body.name: expected a string, got {body_name!r}")
        links = body.get("links", [body_name])
        if not isinstance(links, (list, tuple)) or not all(isinstance(x, str) for x in links):
            raise ValueError(f"{where}.body.links: expected a list of link names, got {links!r}")
        mass = _number(body["mass"], f"{where}.body.mass", 0.0)
        com = _vector3(body["com"], f"{where}.body.com")
        inertia = _matrix3(body["inertia"], f"{where}.body.inertia")
        problem = inertia_problem(inertia)
        if problem:
            raise ValueError(f"{where}.body.inertia: {problem}")
        inertia = [[0.5 * (inertia[i][j] + inertia[j][i]) for j in range(3)] for i in range(3)]
        return {"name": name, "type": jtype, "parent": parent,
                "origin": {"rotation": rotation, "translation": translation}, "axis": axis, "limits": limits,
                "damping": damping, "friction": friction, "armature": armature,
                "body": {"name": body_name, "links": list(links), "mass": mass, "com": com, "inertia": inertia}}

    def _precompute(self):
        joints = self._data["joints"]
        self.name = self._data["name"]
        self.n = len(joints)
        self.joint_names = tuple(j["name"] for j in joints)
        self.joint_types = tuple(j["type"] for j in joints)
        self.body_names = tuple(j["body"]["name"] for j in joints)
        self.parents = tuple(j["parent"] for j in joints)
        self.gravity = tuple(self._data["gravity"])
        self.armature = tuple(j["armature"] for j in joints)
        self.damping = tuple(j["damping"] for j in joints)
        self.friction = tuple(j["friction"] for j in joints)
        self.masses = tuple(j["body"]["mass"] for j in joints)
        self.limits = tuple(None if j["limits"] is None else dict(j["limits"]) for j in joints)
        frames = [axis_frame(j["axis"]) for j in joints]
        kin = []
        for k, j in enumerate(joints):
            a_child = frames[k]
            a_parent_t = mat3_t(frames[j["parent"]]) if j["parent"] >= 0 else [[1.0, 0, 0], [0, 1.0, 0], [0, 0, 1.0]]
            # internal body frame = URDF body frame * a_child (its z is the joint axis)
            e = mat3_mul(mat3_mul(a_parent_t, j["origin"]["rotation"]), a_child)
            t = mat3_vec(a_parent_t, j["origin"]["translation"])
            body = j["body"]
            a_t = mat3_t(a_child)
            com = mat3_vec(a_t, body["com"])
            ibar = mat3_mul(mat3_mul(a_t, body["inertia"]), a_child)
            kin.append((j["parent"], j["type"] == "prismatic", *e[0], *e[1], *e[2], *t, body["mass"], *com,
                        ibar[0][0], ibar[0][1], ibar[0][2], ibar[1][1], ibar[1][2], ibar[2][2],
                        any(x != 0.0 for row in ibar for x in row)))
        self.kinematic_tree = tuple(kin)
        self.joint_frames, self.joint_frame_angles, turns = turned_body_frames(tuple(e[:14] for e in kin))
        self.body_inertias = tuple(body_inertia(e[14], *turned_body(e[15:24], turn)) for e, turn in zip(kin, turns))
        # the base accelerating against gravity stands for gravity (Featherstone 2008, section 5.3)
        self.base_acceleration = (0.0, 0.0, 0.0, -self.gravity[0], -self.gravity[1], -self.gravity[2])

    @classmethod
    def from_dict(cls, data):
        """Build a model from its dict (docs/robots.md); raises ValueError naming a bad entry."""
        return cls(data)

    def to_dict(self):
        """The model as a plain dict (a deep copy): lists, floats, strings and None only."""
        return copy.deepcopy(self._data)

    def joint_index(self, name):
        """Index in q of the joint called ``name``."""
        try:
            return self.joint_names.index(name)
        except ValueError:
            raise ValueError(f"robot {self.name!r} has no moving joint {name!r};"
                             f" its joints are {', '.join(self.joint_names)}") from None

    def __eq__(self, other):
        return isinstance(other, RobotModel) and self._data == other._data

    def __repr__(self):
        return f"RobotModel({self.name!r}, n={self.n}, joints={list(self.joint_names)!r})"


def with_parameters(model, masses=None, mass_scale=None, armature=None, gravity=None, damping=None,
                    friction=None):
    """A copy of ``model`` with some parameters changed (the original is untouched).

    ``masses`` [kg]: a sequence of n (None keeps a mass) or {joint or body name: mass}; a body's
    inertia scales with its mass, its centre of mass stays (docs/robots.md).  ``mass_scale``
    multiplies every mass after that (0.8: the paper's nominal model), not the armature.
    ``armature``, ``damping``, ``friction`` per joint, ``gravity`` [m/s^2] in the base frame.
    """
    data = model.to_dict()
    joints = data["joints"]
    n = len(joints)

    def per_joint(values, what):
        if len(values) != n:
            raise ValueError(f"{what}: expected {n} values (one per joint), got {len(values)}")
        return list(values)

    def set_mass(body, new):
        new = _number(new, f"mass of body {body['name']!r}", 0.0)
        old, inertia = body["mass"], body["inertia"]
        # a select, not an if: a traced mass (fmu_build.native) scales alike; new / old only where old > 0
        body["inertia"] = [[choose(old > 0.0, lambda x=x: x * (new / old), lambda x=x: x) for x in row]
                           for row in inertia]
        body["mass"] = new

    if masses is not None:
        if isinstance(masses, dict):
            lookup = {}
            for k, j in enumerate(joints):
                lookup[j["name"]] = k
                lookup.setdefault(j["body"]["name"], k)
            for key, value in masses.items():
                if key not in lookup:
                    raise ValueError(f"masses: {key!r} is neither a moving joint nor a body of {model.name!r}")
                set_mass(joints[lookup[key]]["body"], value)
        else:
            for j, value in zip(joints, per_joint(masses, "masses")):
                if value is not None:
                    set_mass(j["body"], value)
    if mass_scale is not None:
        scale = _number(mass_scale, "mass_scale", 0.0)
        for j in joints:
            set_mass(j["body"], j["body"]["mass"] * scale)
    for key, values in (("armature", armature), ("damping", damping), ("friction", friction)):
        if values is not None:
            for j, value in zip(joints, per_joint(values, key)):
                j[key] = value
    if gravity is not None:
        data["gravity"] = list(gravity)
    return RobotModel(data)


def check_length(model, values, what):
    """Raise ValueError unless ``values`` (q, dq, ...) has one entry per joint of ``model``."""
    if len(values) != model.n:
        raise ValueError(f"{what} has {len(values)} entries but robot {model.name!r} has {model.n} joints")
