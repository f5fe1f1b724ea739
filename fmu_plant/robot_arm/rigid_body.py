"""Rigid-body dynamics of a fixed-base robot arm (a kinematic tree), standard library only.

``M(q) q'' + C(q, q') q' + G(q) = tau`` for any tree of revolute, continuous and prismatic joints
by Featherstone's algorithms (2008, chs. 5-7), in base coordinates as pinocchio's; friction is
apart (:func:`friction_torque`).  SI units; q in rad or m, tau in N m or N.  Conventions and
the algorithms: docs/robots.md ("The robot model in the code"), docs/mathematics.md section 6.
"""
import copy
import math

__all__ = ["RobotModel", "mass_matrix", "bias_forces", "inverse_dynamics", "forward_dynamics",
           "mass_matrix_and_bias", "friction_torque", "with_parameters", "inertia_problem", "JOINT_TYPES",
           "DEFAULT_GRAVITY"]

JOINT_TYPES = ("revolute", "continuous", "prismatic")
DEFAULT_GRAVITY = (0.0, 0.0, -9.81)
_ORTHONORMAL_TOLERANCE = 1e-9
_INERTIA_TOLERANCE = 1e-6      # relative, for positive semi-definiteness and the triangle inequality


# --------------------------------------------------------------------------------------------
# 3 x 3 helpers for building a model (not on the hot path)

def _mat3_mul(a, b):
    return [[sum(a[i][k] * b[k][j] for k in range(3)) for j in range(3)] for i in range(3)]


def _mat3_t(a):
    return [[a[j][i] for j in range(3)] for i in range(3)]


def _mat3_vec(a, v):
    return [a[i][0] * v[0] + a[i][1] * v[1] + a[i][2] * v[2] for i in range(3)]


def _cross(a, b):
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def _axis_frame(axis):
    """A rotation whose third column is the unit vector ``axis`` (exact for the coordinate axes)."""
    z = axis
    helper = (0.0, 1.0, 0.0) if abs(z[0]) >= 0.9 else (1.0, 0.0, 0.0)
    d = sum(h * c for h, c in zip(helper, z))
    x = [h - d * c for h, c in zip(helper, z)]
    norm = math.sqrt(sum(c * c for c in x))
    x = [c / norm for c in x]
    y = _cross(z, x)
    return [[x[i], y[i], z[i]] for i in range(3)]


def inertia_problem(inertia, tolerance=_INERTIA_TOLERANCE):
    """Why a 3x3 rotational inertia (about the COM) is physically impossible (a sentence), or None if
    it is fine: symmetric, positive semi-definite, triangle inequality, within ``tolerance`` relative."""
    from fmu_common.linalg import symmetric_eigenvalues

    flat = [x for row in inertia for x in row]
    if len(inertia) != 3 or any(len(row) != 3 for row in inertia):
        return "the inertia tensor is not 3 x 3"
    if not all(isinstance(x, (int, float)) and math.isfinite(x) for x in flat):
        return "the inertia tensor has an entry that is not a finite number"
    scale = max(abs(x) for x in flat)
    if scale == 0.0:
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
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ValueError(f"{where}: expected a finite number, got {value!r}")
    value = float(value)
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
    rtr = _mat3_mul(_mat3_t(r), r)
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
        frames = [_axis_frame(j["axis"]) for j in joints]
        kin = []
        for k, j in enumerate(joints):
            a_child = frames[k]
            a_parent_t = _mat3_t(frames[j["parent"]]) if j["parent"] >= 0 else [[1.0, 0, 0], [0, 1.0, 0], [0, 0, 1.0]]
            # internal body frame = URDF body frame * a_child (its z is the joint axis)
            e = _mat3_mul(_mat3_mul(a_parent_t, j["origin"]["rotation"]), a_child)
            t = _mat3_vec(a_parent_t, j["origin"]["translation"])
            body = j["body"]
            a_t = _mat3_t(a_child)
            com = _mat3_vec(a_t, body["com"])
            ibar = _mat3_mul(_mat3_mul(a_t, body["inertia"]), a_child)
            kin.append((j["parent"], j["type"] == "prismatic", *e[0], *e[1], *e[2], *t, body["mass"], *com,
                        ibar[0][0], ibar[0][1], ibar[0][2], ibar[1][1], ibar[1][2], ibar[2][2],
                        any(x != 0.0 for row in ibar for x in row)))
        self._kin = tuple(kin)
        self._joint_frames, self._joint_angles, turns = _body_frames(tuple(e[:14] for e in kin))
        self._local = tuple(_local_inertia(e[14], *_turned_body(e[15:24], turn)) for e, turn in zip(kin, turns))
        self._parents = self.parents
        self._armature = self.armature
        self._neg_gravity = (0.0, 0.0, 0.0, -self.gravity[0], -self.gravity[1], -self.gravity[2])
        self._damping = self.damping
        self._friction = self.friction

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
        old = body["mass"]
        if old > 0.0:
            ratio = new / old
            body["inertia"] = [[x * ratio for x in row] for row in body["inertia"]]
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


# --------------------------------------------------------------------------------------------
# Kinematics: joint motion subspaces and body inertias in base coordinates

def _check_length(model, values, what):
    if len(values) != model.n:
        raise ValueError(f"{what} has {len(values)} entries but robot {model.name!r} has {model.n} joints")


def _kinematics(model, q):
    """Per joint: the motion subspace S (6-tuple) and the body's inertia at the base origin (10-tuple).

    Plucker coordinates in the base frame at the base origin, angular first; an inertia is
    ``(m, h, J)``, ``h = m c``, ``J = (Jxx, Jxy, Jxz, Jyy, Jyz, Jzz)`` about the base origin.
    """
    n = model.n
    frames = [None] * n
    motion = [None] * n
    inertia = [None] * n
    cos, sin = math.cos, math.sin
    i = 0
    for (p, prismatic, e00, e01, e02, e10, e11, e12, e20, e21, e22, tx, ty, tz,
         m, cx, cy, cz, ixx, ixy, ixz, iyy, iyz, izz, rotational) in model._kin:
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
        if rotational:
            t00 = r00 * ixx + r01 * ixy + p02 * ixz
            t01 = r00 * ixy + r01 * iyy + p02 * iyz
            t02 = r00 * ixz + r01 * iyz + p02 * izz
            t10 = r10 * ixx + r11 * ixy + p12 * ixz
            t11 = r10 * ixy + r11 * iyy + p12 * iyz
            t12 = r10 * ixz + r11 * iyz + p12 * izz
            t20 = r20 * ixx + r21 * ixy + p22 * ixz
            t21 = r20 * ixy + r21 * iyy + p22 * iyz
            t22 = r20 * ixz + r21 * iyz + p22 * izz
            inertia[i] = (m, hx, hy, hz,
                          t00 * r00 + t01 * r01 + t02 * p02 + yy + zz,
                          t00 * r10 + t01 * r11 + t02 * p12 - hx * gy,
                          t00 * r20 + t01 * r21 + t02 * p22 - hx * gz,
                          t10 * r10 + t11 * r11 + t12 * p12 + xx + zz,
                          t10 * r20 + t11 * r21 + t12 * p22 - hy * gz,
                          t20 * r20 + t21 * r21 + t22 * p22 + xx + yy)
        else:
            inertia[i] = (m, hx, hy, hz, yy + zz, -hx * gy, -hx * gz, xx + zz, -hy * gz, xx + yy)
        i += 1
    return motion, inertia


# --------------------------------------------------------------------------------------------
# Composite rigid body algorithm (Featherstone ch. 6)

def _crba(model, motion, inertia):
    n = model.n
    par = model._parents
    arm = model._armature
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
        p = par[i]
        j = p
        while j >= 0:
            t0, t1, t2, t3, t4, t5 = motion[j]
            x = t0 * f0 + t1 * f1 + t2 * f2 + t3 * f3 + t4 * f4 + t5 * f5
            row[j] = x
            out[j][i] = x
            j = par[j]
        if p >= 0:
            a = composite[p]
            composite[p] = (a[0] + m, a[1] + hx, a[2] + hy, a[3] + hz, a[4] + jxx, a[5] + jxy, a[6] + jxz,
                            a[7] + jyy, a[8] + jyz, a[9] + jzz)
    return out


# --------------------------------------------------------------------------------------------
# Recursive Newton-Euler (Featherstone ch. 5)

def _rnea(model, motion, inertia, dq, ddq):
    n = model.n
    par = model._parents
    velocity = [None] * n
    accel = [None] * n
    force = [None] * n
    g0, g1, g2, g3, g4, g5 = model._neg_gravity
    for i in range(n):
        s0, s1, s2, s3, s4, s5 = motion[i]
        qd = dq[i]
        b0 = s0 * qd
        b1 = s1 * qd
        b2 = s2 * qd
        b3 = s3 * qd
        b4 = s4 * qd
        b5 = s5 * qd
        qa = ddq[i] if ddq is not None else 0.0
        p = par[i]
        if p < 0:
            w0, w1, w2, u0, u1, u2 = b0, b1, b2, b3, b4, b5
            a0 = g0 + s0 * qa
            a1 = g1 + s1 * qa
            a2 = g2 + s2 * qa
            a3 = g3 + s3 * qa
            a4 = g4 + s4 * qa
            a5 = g5 + s5 * qa
        else:
            v0, v1, v2, v3, v4, v5 = velocity[p]
            w0 = v0 + b0
            w1 = v1 + b1
            w2 = v2 + b2
            u0 = v3 + b3
            u1 = v4 + b4
            u2 = v5 + b5
            a0, a1, a2, a3, a4, a5 = accel[p]
            # a = a_parent + S qdd + v_parent x (S qd)
            a0 += s0 * qa + v1 * b2 - v2 * b1
            a1 += s1 * qa + v2 * b0 - v0 * b2
            a2 += s2 * qa + v0 * b1 - v1 * b0
            a3 += s3 * qa + v1 * b5 - v2 * b4 + v4 * b2 - v5 * b1
            a4 += s4 * qa + v2 * b3 - v0 * b5 + v5 * b0 - v3 * b2
            a5 += s5 * qa + v0 * b4 - v1 * b3 + v3 * b1 - v4 * b0
        velocity[i] = (w0, w1, w2, u0, u1, u2)
        accel[i] = (a0, a1, a2, a3, a4, a5)
        m, hx, hy, hz, jxx, jxy, jxz, jyy, jyz, jzz = inertia[i]
        # k = I v (momentum), f = I a + v x* k
        k0 = jxx * w0 + jxy * w1 + jxz * w2 + hy * u2 - hz * u1
        k1 = jxy * w0 + jyy * w1 + jyz * w2 + hz * u0 - hx * u2
        k2 = jxz * w0 + jyz * w1 + jzz * w2 + hx * u1 - hy * u0
        k3 = m * u0 - hy * w2 + hz * w1
        k4 = m * u1 - hz * w0 + hx * w2
        k5 = m * u2 - hx * w1 + hy * w0
        force[i] = (jxx * a0 + jxy * a1 + jxz * a2 + hy * a5 - hz * a4 + w1 * k2 - w2 * k1 + u1 * k5 - u2 * k4,
                    jxy * a0 + jyy * a1 + jyz * a2 + hz * a3 - hx * a5 + w2 * k0 - w0 * k2 + u2 * k3 - u0 * k5,
                    jxz * a0 + jyz * a1 + jzz * a2 + hx * a4 - hy * a3 + w0 * k1 - w1 * k0 + u0 * k4 - u1 * k3,
                    m * a3 - hy * a2 + hz * a1 + w1 * k5 - w2 * k4,
                    m * a4 - hz * a0 + hx * a2 + w2 * k3 - w0 * k5,
                    m * a5 - hx * a1 + hy * a0 + w0 * k4 - w1 * k3)
    tau = [0.0] * n
    for i in range(n - 1, -1, -1):
        f0, f1, f2, f3, f4, f5 = force[i]
        s0, s1, s2, s3, s4, s5 = motion[i]
        tau[i] = s0 * f0 + s1 * f1 + s2 * f2 + s3 * f3 + s4 * f4 + s5 * f5
        p = par[i]
        if p >= 0:
            e0, e1, e2, e3, e4, e5 = force[p]
            force[p] = (e0 + f0, e1 + f1, e2 + f2, e3 + f3, e4 + f4, e5 + f5)
    return tau


# --------------------------------------------------------------------------------------------
# Public functions

def mass_matrix(model, q):
    """``M(q)`` [kg m^2, kg m or kg], n x n, exactly symmetric, armature on the diagonal: the composite
    rigid body algorithm (Featherstone ch. 6); ``q`` of length ``model.n`` [rad or m]."""
    _check_length(model, q, "q")
    motion, inertia = _kinematics(model, q)
    return _crba(model, motion, inertia)


def bias_forces(model, q, dq):
    """``C(q, q') q' + G(q)`` [N m or N], the torques that hold zero acceleration: recursive
    Newton-Euler with ``q'' = 0`` (Featherstone ch. 5)."""
    _check_length(model, q, "q")
    _check_length(model, dq, "dq")
    motion, inertia = _kinematics(model, q)
    return _rnea(model, motion, inertia, dq, None)


def inverse_dynamics(model, q, dq, ddq):
    """``M(q) q'' + C(q, q') q' + G(q)`` [N m or N] by recursive Newton-Euler (armature included)."""
    _check_length(model, q, "q")
    _check_length(model, dq, "dq")
    _check_length(model, ddq, "ddq")
    motion, inertia = _kinematics(model, q)
    tau = _rnea(model, motion, inertia, dq, ddq)
    arm = model._armature
    return [t + a * x for t, a, x in zip(tau, arm, ddq)]


def mass_matrix_and_bias(model, q, dq):
    """``(M(q), C(q, q') q' + G(q))`` from one pass of kinematics, as :func:`mass_matrix` and :func:`bias_forces`."""
    _check_length(model, q, "q")
    _check_length(model, dq, "dq")
    motion, inertia = _kinematics(model, q)
    return _crba(model, motion, inertia), _rnea(model, motion, inertia, dq, None)


def forward_dynamics(model, q, dq, tau):
    """``q''`` [rad/s^2 or m/s^2] from ``M(q) q'' = tau - C q' - G`` by the articulated body algorithm
    (Featherstone ch. 7), O(n), armature included, friction not (add :func:`friction_torque` to
    ``tau``).  Raises ValueError if a joint's articulated inertia is not positive (M(q) singular:
    a joint that moves no mass or inertia and has no armature).
    """
    _check_length(model, q, "q")
    _check_length(model, dq, "dq")
    _check_length(model, tau, "tau")
    motion, inertia = _kinematics(model, q)
    bias_acc, art, art_bias = _aba_velocities(model, motion, inertia, dq)
    gain, pivot, drive = _aba_articulated(model, motion, bias_acc, art, art_bias, tau)
    return _aba_accelerations(model, motion, bias_acc, gain, pivot, drive)


def _pivot_error(model, i, pivot):
    """The error of joint i's articulated inertia ``pivot`` that is not positive: OverflowError when it is
    not a number (a state or torque too large to compute with), else ValueError (M(q) singular)."""
    if pivot != pivot or pivot == math.inf:
        return OverflowError(f"forward_dynamics: joint {model.joint_names[i]!r}: articulated inertia {pivot!r}")
    return ValueError(f"forward_dynamics: joint {model.joint_names[i]!r} has articulated inertia {pivot!r}:"
                      " it moves no mass or inertia and has no armature, so M(q) is singular")


def _aba_velocities(model, motion, inertia, dq):
    """ABA pass 1, root to leaves: the bodies' velocities, velocity-product accelerations, rigid-body
    inertias and bias forces; returns ``(bias_acc, art, art_bias)``."""
    n = model.n
    par = model._parents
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
            v0, v1, v2, v3, v4, v5 = velocity[p]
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
        k0 = jxx * w0 + jxy * w1 + jxz * w2 + hy * u2 - hz * u1
        k1 = jxy * w0 + jyy * w1 + jyz * w2 + hz * u0 - hx * u2
        k2 = jxz * w0 + jyz * w1 + jzz * w2 + hx * u1 - hy * u0
        k3 = m * u0 - hy * w2 + hz * w1
        k4 = m * u1 - hz * w0 + hx * w2
        k5 = m * u2 - hx * w1 + hy * w0
        art_bias[i] = (w1 * k2 - w2 * k1 + u1 * k5 - u2 * k4, w2 * k0 - w0 * k2 + u2 * k3 - u0 * k5,
                       w0 * k1 - w1 * k0 + u0 * k4 - u1 * k3, w1 * k5 - w2 * k4, w2 * k3 - w0 * k5,
                       w0 * k4 - w1 * k3)
        # 6x6 inertia [[A, B], [B^T, C]]: A = J (6 entries), B = hx (9, row-major), C = m 1 (6 entries)
        art[i] = (jxx, jxy, jxz, jyy, jyz, jzz, 0.0, -hz, hy, hz, 0.0, -hx, -hy, hx, 0.0, m, 0.0, 0.0, m, 0.0, m)
    return bias_acc, art, art_bias


def _aba_articulated(model, motion, bias_acc, art, art_bias, tau):
    """ABA pass 2, leaves to root: articulated inertias and bias forces (``art``, ``art_bias`` are
    updated in place); returns ``(gain, pivot, drive)`` of each joint: U, D, u."""
    n = model.n
    par = model._parents
    arm = model._armature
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
            raise _pivot_error(model, i, D)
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
        x0, x1, x2, x3, x4, x5, x6, x7, x8, x9, x10, x11, x12, x13, x14, x15, x16, x17, x18, x19, x20 = art[p]
        art[p] = (x0 + A00, x1 + A01, x2 + A02, x3 + A11, x4 + A12, x5 + A22, x6 + B00, x7 + B01, x8 + B02,
                  x9 + B10, x10 + B11, x11 + B12, x12 + B20, x13 + B21, x14 + B22, x15 + C00, x16 + C01,
                  x17 + C02, x18 + C11, x19 + C12, x20 + C22)
        y0, y1, y2, y3, y4, y5 = art_bias[p]
        art_bias[p] = (
            y0 + p0 + A00 * c0 + A01 * c1 + A02 * c2 + B00 * c3 + B01 * c4 + B02 * c5 + W0 * u,
            y1 + p1 + A01 * c0 + A11 * c1 + A12 * c2 + B10 * c3 + B11 * c4 + B12 * c5 + W1 * u,
            y2 + p2 + A02 * c0 + A12 * c1 + A22 * c2 + B20 * c3 + B21 * c4 + B22 * c5 + W2 * u,
            y3 + p3 + B00 * c0 + B10 * c1 + B20 * c2 + C00 * c3 + C01 * c4 + C02 * c5 + W3 * u,
            y4 + p4 + B01 * c0 + B11 * c1 + B21 * c2 + C01 * c3 + C11 * c4 + C12 * c5 + W4 * u,
            y5 + p5 + B02 * c0 + B12 * c1 + B22 * c2 + C02 * c3 + C12 * c4 + C22 * c5 + W5 * u)
    return gain, pivot, drive


def _aba_accelerations(model, motion, bias_acc, gain, pivot, drive):
    """ABA pass 3, root to leaves (the base accelerates against gravity): the joint accelerations."""
    n = model.n
    par = model._parents
    accel = [None] * n
    ddq = [0.0] * n
    g0, g1, g2, g3, g4, g5 = model._neg_gravity
    for i in range(n):
        p = par[i]
        if p < 0:
            a0, a1, a2, a3, a4, a5 = g0, g1, g2, g3, g4, g5
        else:
            a0, a1, a2, a3, a4, a5 = accel[p]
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


# --------------------------------------------------------------------------------------------
# The articulated body algorithm in body coordinates (Featherstone 2008, Table 7.1)
#
# Each body's quantities in its own frame at its own origin (the joint frame moved by the joint, its
# z the joint axis): the motion subspace is a constant unit vector (z angular, or z linear for a
# prismatic joint), the body's inertia is constant (``model._local``), and the transform from the
# child's frame to the parent's is a short chain of steps (:func:`_joint_steps`): plane rotations
# about a coordinate axis (the joint's, by q, and the constant ones of the joint's frame E = Rz(a)
# Rx(alpha) Rz(b)) and shifts of the origin.  The same Plucker conventions as above.

_EXACT = 1e-15      # a rotation's cosine or sine within this of 0 or +-1 is taken as exact


def _exact(x):
    for value in (0.0, 1.0, -1.0):
        if abs(x - value) <= _EXACT:
            return value
    return x


def _local_inertia(m, cx, cy, cz, ixx, ixy, ixz, iyy, iyz, izz):
    """A body's inertia ``(m, h, J)`` about its frame's origin, ``h = m c``, from its mass, centre of mass
    and inertia about the centre of mass (``ixx .. izz``), all in the body's frame."""
    hx = m * cx
    hy = m * cy
    hz = m * cz
    return (m, hx, hy, hz, ixx + hy * cy + hz * cz, ixy - hx * cy, ixz - hx * cz, iyy + hx * cx + hz * cz,
            iyz - hy * cz, izz + hx * cx + hy * cy)


def _frame_angles(e00, e01, e02, e10, e11, e12, e20, e21, e22):
    """A joint frame's rotation E as ``((ca, sa), (calpha, salpha), b)`` with E = Rz(a) Rx(alpha) Rz(b)
    (cosines and sines of a and alpha, the angle b), or None where that does not give E back to 1e-15."""
    r = math.hypot(e20, e21)
    if r == 0.0:                       # E = Rz(a) Rx(0 or pi)
        ca, sa, cal, sal, b = e00, e10, e22, 0.0, 0.0
    else:
        sal = math.copysign(r, e21 if e21 != 0.0 else e20)      # b within (-pi/2, pi/2]
        cal = e22
        b = math.atan2(e20 / sal, e21 / sal)
        ca, sa = -e12 / sal, e02 / sal
        norm = math.hypot(ca, sa)
        ca, sa = ca / norm, sa / norm
    ca, sa, cal, sal = _exact(ca), _exact(sa), _exact(cal), _exact(sal)
    cb, sb = math.cos(b), math.sin(b)
    rz_a = ((ca, -sa, 0.0), (sa, ca, 0.0), (0.0, 0.0, 1.0))
    rx = ((1.0, 0.0, 0.0), (0.0, cal, -sal), (0.0, sal, cal))
    rz_b = ((cb, -sb, 0.0), (sb, cb, 0.0), (0.0, 0.0, 1.0))
    product = _mat3_mul(_mat3_mul(rz_a, rx), rz_b)
    e = ((e00, e01, e02), (e10, e11, e12), (e20, e21, e22))
    if max(abs(product[i][j] - e[i][j]) for i in range(3) for j in range(3)) > 1e-15:
        return None
    return (ca, sa), (cal, sal), b


def _body_frames(frames):
    """For the body-frame algorithms: ``(joint frames, their _frame_angles, turns)`` from the joint
    frames ``(parent, prismatic, E (9), t (3))``.  Each body's frame is turned about its joint's axis
    by the angle a of its first child's E = Rz(a) Rx(alpha) Rz(b) (its turn; 0 without such a child,
    or where a is a quarter turn), which takes that Rz(a) out of the child's transform: the frames
    become Rz(-turn of the parent) E Rz(turn), Rz(-turn of the parent) t; q is unchanged."""
    turns = [0.0] * len(frames)
    first = set()
    for e in frames:
        p = e[0]
        if p >= 0 and p not in first:
            first.add(p)
            angles = _frame_angles(*e[2:11])
            if angles is not None and not _exact_pair(*angles[0]):
                turns[p] = math.atan2(angles[0][1], angles[0][0])
    turned = []
    for (p, prismatic, e00, e01, e02, e10, e11, e12, e20, e21, e22, tx, ty, tz), turn in zip(frames, turns):
        e = ((e00, e01, e02), (e10, e11, e12), (e20, e21, e22))
        t = (tx, ty, tz)
        parent_turn = turns[p] if p >= 0 else 0.0
        if parent_turn != 0.0:
            c, s = math.cos(parent_turn), math.sin(parent_turn)
            back = ((c, s, 0.0), (-s, c, 0.0), (0.0, 0.0, 1.0))
            e = _mat3_mul(back, e)
            t = _mat3_vec(back, t)
        if turn != 0.0:
            c, s = math.cos(turn), math.sin(turn)
            e = _mat3_mul(e, ((c, -s, 0.0), (s, c, 0.0), (0.0, 0.0, 1.0)))
        turned.append((p, prismatic, *(_exact(x) for row in e for x in row), *t))
    turned = tuple(turned)
    return turned, tuple(_frame_angles(*e[2:11]) for e in turned), tuple(turns)


def _turned_body(body, turn):
    """A body's centre of mass and inertia about it ``(cx, cy, cz, ixx, ixy, ixz, iyy, iyz, izz)`` in its
    frame turned by ``turn`` about z (:func:`_body_frames`)."""
    if turn == 0.0:
        return tuple(body)
    cx, cy, cz, ixx, ixy, ixz, iyy, iyz, izz = body
    c, s = math.cos(turn), math.sin(turn)
    back = ((c, s, 0.0), (-s, c, 0.0), (0.0, 0.0, 1.0))
    com = _mat3_vec(back, (cx, cy, cz))
    inertia = _mat3_mul(_mat3_mul(back, ((ixx, ixy, ixz), (ixy, iyy, iyz), (ixz, iyz, izz))), _mat3_t(back))
    return (*com, inertia[0][0], inertia[0][1], inertia[0][2], inertia[1][1], inertia[1][2], inertia[2][2])


def _joint_steps(model, q):
    """Per joint, the steps from its body's frame to its parent's, in order: ``(0, i, j, c, s)`` a
    rotation by (c, s) in the plane of axes i, j (x_i' = c x_i - s x_j, x_j' = s x_i + c x_j), ``(1, E)``
    a rotation by a 3 x 3 E, ``(2, ox, oy, oz)`` a shift of the origin to o (in the current axes)."""
    cos, sin = math.cos, math.sin
    steps = []
    for (p, prismatic, e00, e01, e02, e10, e11, e12, e20, e21, e22, tx, ty, tz), angles, qi in zip(
            model._joint_frames, model._joint_angles, q):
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
                    chain.append((0, 0, 1, _exact(cos(b)), _exact(sin(b))))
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


def _exact_pair(c, s):
    return isinstance(c, float) and isinstance(s, float) and c in (0.0, 1.0, -1.0) and s in (0.0, 1.0, -1.0)


def _motion_to_child(steps, w, u):
    """A motion vector (angular w, linear u: lists, changed in place) from the parent's frame into the
    child's: the steps undone, last first."""
    for step in reversed(steps):
        kind = step[0]
        if kind == 2:
            _, ox, oy, oz = step
            u[0] = u[0] + (w[1] * oz - w[2] * oy)
            u[1] = u[1] + (w[2] * ox - w[0] * oz)
            u[2] = u[2] + (w[0] * oy - w[1] * ox)
        elif kind == 0:
            _, i, j, c, s = step
            for v in (w, u):
                vi, vj = v[i], v[j]
                v[i] = c * vi + s * vj
                v[j] = c * vj - s * vi
        else:
            e = step[1]
            for v in (w, u):
                v0, v1, v2 = v
                v[0] = e[0] * v0 + e[3] * v1 + e[6] * v2
                v[1] = e[1] * v0 + e[4] * v1 + e[7] * v2
                v[2] = e[2] * v0 + e[5] * v1 + e[8] * v2


def _turn(m, i, j, c, s, symmetric):
    """R m R^T for a 3 x 3 list ``m`` (in place), R the rotation by (c, s) in the plane of axes i, j."""
    k = 3 - i - j
    if _exact_pair(c, s):       # a quarter or half turn: entries move (the trace folds the products)
        rows = [None] * 3
        rows[k] = list(m[k])
        rows[i] = [c * m[i][l] - s * m[j][l] for l in range(3)]
        rows[j] = [s * m[i][l] + c * m[j][l] for l in range(3)]
        for row in rows:
            ri, rj = row[i], row[j]
            row[i] = c * ri - s * rj
            row[j] = s * ri + c * rj
        for l in range(3):
            m[l][:] = rows[l]
        return
    ss = s * s
    cs = c * s
    h = 0.0 if m[i][i] is m[j][j] else m[i][i] - m[j][j]       # (m 1 of a rigid body: the same value)
    sigma = m[i][j] + m[i][j] if symmetric else m[i][j] + m[j][i]
    e = h * ss + sigma * cs
    g = h * cs - sigma * ss
    mii = m[i][i] - e
    mjj = m[j][j] + e
    mij = m[i][j] + g
    mji = mij if symmetric else m[j][i] + g
    mik = c * m[i][k] - s * m[j][k]
    mjk = s * m[i][k] + c * m[j][k]
    if symmetric:
        mki, mkj = mik, mjk
    else:
        mki = c * m[k][i] - s * m[k][j]
        mkj = s * m[k][i] + c * m[k][j]
    m[i][i], m[j][j], m[i][j], m[j][i] = mii, mjj, mij, mji
    m[i][k], m[j][k], m[k][i], m[k][j] = mik, mjk, mki, mkj


def _inertia_to_parent(steps, a, b, c, n, f):
    """An articulated inertia [[a, b], [b^T, c]] (3 x 3 lists) and a force (n, f) from the child's frame
    into the parent's (in place), step by step."""
    for step in steps:
        kind = step[0]
        if kind == 0:
            _, i, j, co, si = step
            _turn(a, i, j, co, si, True)
            _turn(b, i, j, co, si, False)
            _turn(c, i, j, co, si, True)
            for v in (n, f):
                vi, vj = v[i], v[j]
                v[i] = co * vi - si * vj
                v[j] = si * vi + co * vj
        elif kind == 1:
            e = step[1]
            r = ((e[0], e[1], e[2]), (e[3], e[4], e[5]), (e[6], e[7], e[8]))
            for m in (a, b, c):
                t = [[r[x][0] * m[0][y] + r[x][1] * m[1][y] + r[x][2] * m[2][y] for y in range(3)] for x in range(3)]
                for x in range(3):
                    for y in range(3):
                        if m is b or y >= x:
                            m[x][y] = t[x][0] * r[y][0] + t[x][1] * r[y][1] + t[x][2] * r[y][2]
                    if m is not b:
                        for y in range(x):
                            m[x][y] = m[y][x]
            for v in (n, f):
                v0, v1, v2 = v
                v[0] = r[0][0] * v0 + r[0][1] * v1 + r[0][2] * v2
                v[1] = r[1][0] * v0 + r[1][1] * v1 + r[1][2] * v2
                v[2] = r[2][0] * v0 + r[2][1] * v1 + r[2][2] * v2
        else:
            # the origin to the parent's, this one at o: [[1, ox], [0, 1]] X [[1, 0], [-ox, 1]]:
            # a - Y - Y^T - K ox, b + K, c with K = ox c, Y = b ox; n + o x f
            _, ox, oy, oz = step
            k = [[oy * c[2][l] - oz * c[1][l] for l in range(3)], [oz * c[0][l] - ox * c[2][l] for l in range(3)],
                 [ox * c[1][l] - oy * c[0][l] for l in range(3)]]
            y = [[row[1] * oz - row[2] * oy, row[2] * ox - row[0] * oz, row[0] * oy - row[1] * ox] for row in b]
            z = [[row[1] * oz - row[2] * oy, row[2] * ox - row[0] * oz, row[0] * oy - row[1] * ox] for row in k]
            for x in range(3):
                for l in range(x, 3):
                    a[x][l] = a[x][l] - (y[x][l] + y[l][x]) - z[x][l]
                for l in range(x):
                    a[x][l] = a[l][x]
                for l in range(3):
                    b[x][l] = b[x][l] + k[x][l]
            n0, n1, n2 = n
            n[0] = n0 + (oy * f[2] - oz * f[1])
            n[1] = n1 + (oz * f[0] - ox * f[2])
            n[2] = n2 + (ox * f[1] - oy * f[0])


def _local_velocities(model, q, dq):
    """Body-frame ABA pass 1, root to leaves: each joint's steps (:func:`_joint_steps`), the bodies'
    velocities, velocity-product accelerations, rigid-body inertias and bias forces; returns
    ``(steps, bias_acc, art, art_bias)``."""
    n = model.n
    par = model._parents
    steps = _joint_steps(model, q)
    velocity = [None] * n
    bias_acc = [None] * n
    art = [None] * n
    art_bias = [None] * n
    for i in range(n):
        p = par[i]
        prismatic = model._joint_frames[i][1]
        qd = dq[i]
        if p < 0:
            w0 = w1 = w2 = u0 = u1 = u2 = 0.0
        else:
            # the parent's velocity at this body's origin, in this body's axes
            v0, v1, v2, v3, v4, v5 = velocity[p]
            w, u = [v0, v1, v2], [v3, v4, v5]
            _motion_to_child(steps[i], w, u)
            w0, w1, w2 = w
            u0, u1, u2 = u
            # c = v x (S q'), S q' along z
            if prismatic:
                bias_acc[i] = (0.0, 0.0, 0.0, w1 * qd, -(w0 * qd), 0.0)
            else:
                bias_acc[i] = (w1 * qd, -(w0 * qd), 0.0, u1 * qd, -(u0 * qd), 0.0)
        if prismatic:
            u2 = u2 + qd
        else:
            w2 = w2 + qd
        velocity[i] = (w0, w1, w2, u0, u1, u2)
        m, hx, hy, hz, jxx, jxy, jxz, jyy, jyz, jzz = model._local[i]
        k0 = jxx * w0 + jxy * w1 + jxz * w2 + hy * u2 - hz * u1
        k1 = jxy * w0 + jyy * w1 + jyz * w2 + hz * u0 - hx * u2
        k2 = jxz * w0 + jyz * w1 + jzz * w2 + hx * u1 - hy * u0
        k3 = m * u0 - hy * w2 + hz * w1
        k4 = m * u1 - hz * w0 + hx * w2
        k5 = m * u2 - hx * w1 + hy * w0
        art_bias[i] = (w1 * k2 - w2 * k1 + u1 * k5 - u2 * k4, w2 * k0 - w0 * k2 + u2 * k3 - u0 * k5,
                       w0 * k1 - w1 * k0 + u0 * k4 - u1 * k3, w1 * k5 - w2 * k4, w2 * k3 - w0 * k5,
                       w0 * k4 - w1 * k3)
        art[i] = (jxx, jxy, jxz, jyy, jyz, jzz, 0.0, -hz, hy, hz, 0.0, -hx, -hy, hx, 0.0, m, 0.0, 0.0, m, 0.0, m)
    return steps, bias_acc, art, art_bias


def _local_articulated(model, steps, bias_acc, art, art_bias, tau):
    """Body-frame ABA pass 2, leaves to root: articulated inertias and bias forces, each carried into its
    parent's frame (``art``, ``art_bias`` are updated in place); returns ``(gain, pivot, drive)``: U, D, u."""
    n = model.n
    par = model._parents
    arm = model._armature
    gain = [None] * n
    pivot = [0.0] * n
    drive = [0.0] * n
    for i in range(n - 1, -1, -1):
        (A00, A01, A02, A11, A12, A22, B00, B01, B02, B10, B11, B12, B20, B21, B22,
         C00, C01, C02, C11, C12, C22) = art[i]
        p0, p1, p2, p3, p4, p5 = art_bias[i]
        if model._joint_frames[i][1]:        # prismatic: S = (0, 0, 0, 0, 0, 1)
            U0, U1, U2, U3, U4, U5 = B02, B12, B22, C02, C12, C22
            D = C22 + arm[i]
            u = tau[i] - p5
        else:                                # revolute: S = (0, 0, 1, 0, 0, 0)
            U0, U1, U2, U3, U4, U5 = A02, A12, A22, B20, B21, B22
            D = A22 + arm[i]
            u = tau[i] - p2
        if not D > 0.0:
            raise _pivot_error(model, i, D)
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
        # the articulated bias force p + I^a c + U u / D, in this body's frame
        force_n = [p0 + A00 * c0 + A01 * c1 + A02 * c2 + B00 * c3 + B01 * c4 + B02 * c5 + W0 * u,
                   p1 + A01 * c0 + A11 * c1 + A12 * c2 + B10 * c3 + B11 * c4 + B12 * c5 + W1 * u,
                   p2 + A02 * c0 + A12 * c1 + A22 * c2 + B20 * c3 + B21 * c4 + B22 * c5 + W2 * u]
        force_f = [p3 + B00 * c0 + B10 * c1 + B20 * c2 + C00 * c3 + C01 * c4 + C02 * c5 + W3 * u,
                   p4 + B01 * c0 + B11 * c1 + B21 * c2 + C01 * c3 + C11 * c4 + C12 * c5 + W4 * u,
                   p5 + B02 * c0 + B12 * c1 + B22 * c2 + C02 * c3 + C12 * c4 + C22 * c5 + W5 * u]
        a = [[A00, A01, A02], [A01, A11, A12], [A02, A12, A22]]
        b = [[B00, B01, B02], [B10, B11, B12], [B20, B21, B22]]
        c = [[C00, C01, C02], [C01, C11, C12], [C02, C12, C22]]
        _inertia_to_parent(steps[i], a, b, c, force_n, force_f)
        x = art[p]
        art[p] = (x[0] + a[0][0], x[1] + a[0][1], x[2] + a[0][2], x[3] + a[1][1], x[4] + a[1][2], x[5] + a[2][2],
                  x[6] + b[0][0], x[7] + b[0][1], x[8] + b[0][2], x[9] + b[1][0], x[10] + b[1][1],
                  x[11] + b[1][2], x[12] + b[2][0], x[13] + b[2][1], x[14] + b[2][2],
                  x[15] + c[0][0], x[16] + c[0][1], x[17] + c[0][2], x[18] + c[1][1], x[19] + c[1][2],
                  x[20] + c[2][2])
        y = art_bias[p]
        art_bias[p] = (y[0] + force_n[0], y[1] + force_n[1], y[2] + force_n[2],
                       y[3] + force_f[0], y[4] + force_f[1], y[5] + force_f[2])
    return gain, pivot, drive


def _local_accelerations(model, steps, bias_acc, gain, pivot, drive):
    """Body-frame ABA pass 3, root to leaves (the base accelerates against gravity): the joint
    accelerations."""
    n = model.n
    par = model._parents
    accel = [None] * n
    ddq = [0.0] * n
    for i in range(n):
        p = par[i]
        v0, v1, v2, v3, v4, v5 = model._neg_gravity if p < 0 else accel[p]
        # the parent's acceleration at this body's origin, in this body's axes
        w, l = [v0, v1, v2], [v3, v4, v5]
        _motion_to_child(steps[i], w, l)
        a0, a1, a2 = w
        a3, a4, a5 = l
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
        if model._joint_frames[i][1]:
            a5 += x
        else:
            a2 += x
        accel[i] = (a0, a1, a2, a3, a4, a5)
    return ddq


def _local_forward_dynamics(model, q, dq, tau):
    """:func:`forward_dynamics` by the body-frame articulated body algorithm (no checks of lengths)."""
    steps, bias_acc, art, art_bias = _local_velocities(model, q, dq)
    gain, pivot, drive = _local_articulated(model, steps, bias_acc, art, art_bias, tau)
    return _local_accelerations(model, steps, bias_acc, gain, pivot, drive)


def _force_to_parent(steps, n, f):
    """A force (moment n about this body's origin, force f: lists, changed in place) from the child's
    frame into the parent's, step by step."""
    for step in steps:
        kind = step[0]
        if kind == 0:
            _, i, j, co, si = step
            for v in (n, f):
                vi, vj = v[i], v[j]
                v[i] = co * vi - si * vj
                v[j] = si * vi + co * vj
        elif kind == 1:
            e = step[1]
            for v in (n, f):
                v0, v1, v2 = v
                v[0] = e[0] * v0 + e[1] * v1 + e[2] * v2
                v[1] = e[3] * v0 + e[4] * v1 + e[5] * v2
                v[2] = e[6] * v0 + e[7] * v1 + e[8] * v2
        else:
            _, ox, oy, oz = step
            n0, n1, n2 = n
            n[0] = n0 + (oy * f[2] - oz * f[1])
            n[1] = n1 + (oz * f[0] - ox * f[2])
            n[2] = n2 + (ox * f[1] - oy * f[0])


def _rigid_to_parent(steps, m, h, j):
    """A rigid body's inertia (mass m, ``h = m c`` and J about this body's origin: lists, changed in
    place) from the child's frame into the parent's, step by step."""
    for step in steps:
        kind = step[0]
        if kind == 0:
            _, a, b, co, si = step
            _turn(j, a, b, co, si, True)
            ha, hb = h[a], h[b]
            h[a] = co * ha - si * hb
            h[b] = si * ha + co * hb
        elif kind == 1:
            e = step[1]
            r = ((e[0], e[1], e[2]), (e[3], e[4], e[5]), (e[6], e[7], e[8]))
            t = [[r[x][0] * j[0][y] + r[x][1] * j[1][y] + r[x][2] * j[2][y] for y in range(3)] for x in range(3)]
            for x in range(3):
                for y in range(x, 3):
                    j[x][y] = t[x][0] * r[y][0] + t[x][1] * r[y][1] + t[x][2] * r[y][2]
                for y in range(x):
                    j[x][y] = j[y][x]
            h0, h1, h2 = h
            h[0] = r[0][0] * h0 + r[0][1] * h1 + r[0][2] * h2
            h[1] = r[1][0] * h0 + r[1][1] * h1 + r[1][2] * h2
            h[2] = r[2][0] * h0 + r[2][1] * h1 + r[2][2] * h2
        else:
            # about the parent's origin, this one at o: J + m (|o|^2 1 - o o^T) + 2 (h.o) 1 - h o^T - o h^T
            o = step[1:]
            for x in range(3):
                others = [h[k] * o[k] for k in range(3) if k != x]
                j[x][x] = j[x][x] + (m * (o[(x + 1) % 3] * o[(x + 1) % 3] + o[(x + 2) % 3] * o[(x + 2) % 3])
                                     + 2.0 * (others[0] + others[1]))
                for y in range(x + 1, 3):
                    j[x][y] = j[x][y] - (m * (o[x] * o[y]) + (h[x] * o[y] + o[x] * h[y]))
                    j[y][x] = j[x][y]
            for x in range(3):
                h[x] = h[x] + m * o[x]


def _local_crba(model, steps):
    """M(q) by the composite rigid body algorithm in body coordinates (armature on the diagonal)."""
    n = model.n
    par = model._parents
    arm = model._armature
    composite = [None] * n
    for i, (m, hx, hy, hz, jxx, jxy, jxz, jyy, jyz, jzz) in enumerate(model._local):
        composite[i] = [m, [hx, hy, hz], [[jxx, jxy, jxz], [jxy, jyy, jyz], [jxz, jyz, jzz]]]
    out = [[0.0] * n for _ in range(n)]
    for i in range(n - 1, -1, -1):
        m, h, j = composite[i]
        # F = Ic S, S along z
        if model._joint_frames[i][1]:
            moment, force = [h[1], -h[0], 0.0], [0.0, 0.0, m]
            out[i][i] = m + arm[i]
        else:
            moment, force = [j[0][2], j[1][2], j[2][2]], [-h[1], h[0], 0.0]
            out[i][i] = j[2][2] + arm[i]
        k = i
        while par[k] >= 0:
            _force_to_parent(steps[k], moment, force)
            k = par[k]
            x = force[2] if model._joint_frames[k][1] else moment[2]
            out[i][k] = x
            out[k][i] = x
        p = par[i]
        if p >= 0:
            _rigid_to_parent(steps[i], m, h, j)
            a = composite[p]
            a[0] = a[0] + m
            a[1] = [a[1][x] + h[x] for x in range(3)]
            a[2] = [[a[2][x][y] + j[x][y] for y in range(3)] for x in range(3)]
    return out


def _local_rnea(model, steps, dq):
    """C(q, q') q' + G(q) by recursive Newton-Euler in body coordinates (q'' = 0)."""
    n = model.n
    par = model._parents
    velocity = [None] * n
    accel = [None] * n
    moment = [None] * n
    force = [None] * n
    for i in range(n):
        p = par[i]
        prismatic = model._joint_frames[i][1]
        qd = dq[i]
        v0, v1, v2, v3, v4, v5 = (0.0,) * 6 if p < 0 else velocity[p]
        g0, g1, g2, g3, g4, g5 = model._neg_gravity if p < 0 else accel[p]
        w, u = [v0, v1, v2], [v3, v4, v5]
        al, ll = [g0, g1, g2], [g3, g4, g5]
        _motion_to_child(steps[i], w, u)
        _motion_to_child(steps[i], al, ll)
        w0, w1, w2 = w
        u0, u1, u2 = u
        a0, a1, a2 = al
        a3, a4, a5 = ll
        if p >= 0:     # + v x (S q'), S q' along z
            if prismatic:
                a3 = a3 + w1 * qd
                a4 = a4 - w0 * qd
            else:
                a0 = a0 + w1 * qd
                a1 = a1 - w0 * qd
                a3 = a3 + u1 * qd
                a4 = a4 - u0 * qd
        if prismatic:
            u2 = u2 + qd
        else:
            w2 = w2 + qd
        velocity[i] = (w0, w1, w2, u0, u1, u2)
        accel[i] = (a0, a1, a2, a3, a4, a5)
        m, hx, hy, hz, jxx, jxy, jxz, jyy, jyz, jzz = model._local[i]
        # k = I v (momentum), f = I a + v x* k
        k0 = jxx * w0 + jxy * w1 + jxz * w2 + hy * u2 - hz * u1
        k1 = jxy * w0 + jyy * w1 + jyz * w2 + hz * u0 - hx * u2
        k2 = jxz * w0 + jyz * w1 + jzz * w2 + hx * u1 - hy * u0
        k3 = m * u0 - hy * w2 + hz * w1
        k4 = m * u1 - hz * w0 + hx * w2
        k5 = m * u2 - hx * w1 + hy * w0
        moment[i] = [jxx * a0 + jxy * a1 + jxz * a2 + hy * a5 - hz * a4 + w1 * k2 - w2 * k1 + u1 * k5 - u2 * k4,
                     jxy * a0 + jyy * a1 + jyz * a2 + hz * a3 - hx * a5 + w2 * k0 - w0 * k2 + u2 * k3 - u0 * k5,
                     jxz * a0 + jyz * a1 + jzz * a2 + hx * a4 - hy * a3 + w0 * k1 - w1 * k0 + u0 * k4 - u1 * k3]
        force[i] = [m * a3 - hy * a2 + hz * a1 + w1 * k5 - w2 * k4,
                    m * a4 - hz * a0 + hx * a2 + w2 * k3 - w0 * k5,
                    m * a5 - hx * a1 + hy * a0 + w0 * k4 - w1 * k3]
    tau = [0.0] * n
    for i in range(n - 1, -1, -1):
        nn, ff = moment[i], force[i]
        tau[i] = ff[2] if model._joint_frames[i][1] else nn[2]
        p = par[i]
        if p >= 0:
            _force_to_parent(steps[i], nn, ff)
            np_, fp = moment[p], force[p]
            moment[p] = [np_[x] + nn[x] for x in range(3)]
            force[p] = [fp[x] + ff[x] for x in range(3)]
    return tau


def _local_mass_matrix_and_bias(model, q, dq):
    """:func:`mass_matrix_and_bias` by the body-frame algorithms (no checks of lengths)."""
    steps = _joint_steps(model, q)
    return _local_crba(model, steps), _local_rnea(model, steps, dq)


def _ltdl_solve(model, matrix, rhs):
    """x with M x = rhs by M = L^T D L in the tree's order, which fills in nothing (Featherstone 2008,
    section 6.5); ``matrix`` is changed in place.  D's entries, the pivots, are the joints' articulated
    inertias: one not positive raises forward_dynamics' error."""
    n = model.n
    par = model._parents
    h = matrix
    for k in range(n - 1, -1, -1):
        d = h[k][k]
        if not d > 0.0:
            raise _pivot_error(model, k, d)
        r = 1.0 / d
        i = par[k]
        while i >= 0:
            a = h[k][i] * r
            j = i
            while j >= 0:
                h[i][j] = h[i][j] - h[k][j] * a
                j = par[j]
            h[k][i] = a
            i = par[i]
    x = list(rhs)
    for i in range(n - 1, -1, -1):        # L^T z = rhs
        j = par[i]
        while j >= 0:
            x[j] = x[j] - h[i][j] * x[i]
            j = par[j]
    for i in range(n):                    # D, then L x = z
        x[i] = x[i] / h[i][i]
    for i in range(n):
        j = par[i]
        while j >= 0:
            x[i] = x[i] - h[i][j] * x[j]
            j = par[j]
    return x


def _ltdl_forward_dynamics(model, q, dq, tau):
    """:func:`forward_dynamics` as M(q)^-1 (tau - C q' - G) by the body-frame algorithms and
    :func:`_ltdl_solve` (no checks of lengths)."""
    steps = _joint_steps(model, q)
    matrix = _local_crba(model, steps)
    bias = _local_rnea(model, steps, dq)
    return _ltdl_solve(model, matrix, [t - b for t, b in zip(tau, bias)])



def friction_torque(model, dq):
    """The joints' friction torque on the arm [N m or N]: ``-damping * q' - friction * sign(q')``,
    ``sign(0) = 0``; a plant adds it to the drive torque (zero by default)."""
    _check_length(model, dq, "dq")
    return [-d * v - (f if v > 0.0 else -f if v < 0.0 else 0.0)
            for d, f, v in zip(model._damping, model._friction, dq)]
