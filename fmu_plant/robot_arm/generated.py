"""A robot's generated dynamics (fmu_plant/robot_arm/codegen.py) bound to a RobotModel: its parameters
as the tuple ``p`` the generated functions take, and a check that the model is the one generated for."""
from fmu_common.traceable import select, subroutine
from fmu_plant.robot_arm import aba
from fmu_plant.robot_arm.frames import body_inertia, turned_body, turned_body_frames

SNAP = 1e-15
_INERTIA = ("xx", "xy", "xz", "yy", "yz", "zz")


def snap(x):
    """``x``, or 0, 1 or -1 when it is within :data:`SNAP` of one (a frame entry such as cos(pi/2))."""
    for exact in (0.0, 1.0, -1.0):
        if abs(x - exact) <= SNAP:
            return exact
    return x


def structure(model):
    """What the generated code folds in: per joint its parent, type, frame, centre of mass and which
    inertia entries are zero."""
    return tuple((e[0], e[1], tuple(snap(x) for x in e[2:14]), tuple(e[15:18]),
                  tuple(x != 0.0 for x in e[18:24]), e[24]) for e in model.kinematic_tree)


def turns(model):
    """Each body's turn of its frame for the body-frame kinematics (frames.turned_body_frames) from the
    geometry the generated code folds (snapped)."""
    return turned_body_frames(tuple((e[0], e[1], *(snap(x) for x in e[2:14])) for e in model.kinematic_tree))[2]


def local_entries(entry, turn):
    """Which entries of a body's inertia about its own frame's origin (frames.body_inertia:
    ``h = m c`` and ``J`` about the origin, 3 + 6), in its frame turned by ``turn``, may be non-zero for
    some mass and inertia of its structure; ``entry`` is the body's entry of ``model.kinematic_tree``."""
    return _local_entries(entry[15:18], tuple(x != 0.0 for x in entry[18:24]), turn)


def _local_entries(com, inertia_nonzero, turn):
    """:func:`local_entries` of a body with centre of mass ``com`` and these non-zero inertia entries."""
    c = [x != 0.0 for x in com]
    i = list(inertia_nonzero)
    if turn != 0.0:        # x and y mix
        c[0] = c[1] = c[0] or c[1]
        i[0] = i[1] = i[3] = i[0] or i[1] or i[3]
        i[2] = i[4] = i[2] or i[4]
    return (c[0], c[1], c[2], i[0] or c[1] or c[2], i[1] or (c[0] and c[1]), i[2] or (c[0] and c[2]),
            i[3] or c[0] or c[2], i[4] or (c[1] and c[2]), i[5] or c[0] or c[1])


def parameter_names(model):
    """The names of the generated functions' parameters ``p``: per body its mass and non-zero inertia
    entries, then each joint's armature, then minus gravity, then (derived, for the body-frame
    algorithm) per body its non-zero entries of ``h = m c`` and of its inertia ``J`` about its frame's
    origin."""
    names = []
    for i, e in enumerate(model.kinematic_tree):
        names.append(f"m{i}")
        names.extend(f"I{i}{axes}" for axes, x in zip(_INERTIA, e[18:24]) if x != 0.0)
    names += [f"arm{i}" for i in range(model.n)] + ["ngx", "ngy", "ngz"]
    for i, (e, turn) in enumerate(zip(model.kinematic_tree, turns(model))):
        names.extend(name for name, used in zip(_local_names(i), local_entries(e, turn)) if used)
    return names


def _local_names(i):
    return (f"h{i}x", f"h{i}y", f"h{i}z") + tuple(f"J{i}{axes}" for axes in _INERTIA)


def parameter_values(model, shape=None):
    """``p`` for ``model``, in the order of :func:`parameter_names` (computed once, when bound);
    ``shape``: its :func:`structure` (known equal: the entries it says are zero are left out
    without looking at them, so a traced model's ``p`` is straight-line code)."""
    shape = structure(model) if shape is None else shape
    values = []
    for e, s in zip(model.kinematic_tree, shape):
        values.append(e[14])
        values.extend(x for x, used in zip(e[18:24], s[4]) if used)
    values += list(model.armature) + list(model.base_acceleration[3:])
    for e, s, turn in zip(model.kinematic_tree, shape, turns(model)):
        local = body_inertia(e[14], *turned_body(e[15:24], turn))
        values.extend(x for x, used in zip(local[1:], _local_entries(s[3], s[4], turn)) if used)
    return tuple(values)


def same_structure(model, shape):
    """``structure(model) == shape`` as one conjunction of its entries (on a traced model, one fork
    of the native build, not one per entry)."""
    def flat(entries):
        return [x for e in entries for x in (e[0], e[1], *e[2], *e[3], *e[4], e[5])]
    mine, theirs = flat(structure(model)), flat(shape)
    return len(mine) == len(theirs) and all(a == b for a, b in zip(mine, theirs))


def checked_forward(model, generated):
    """``(forward, applies)``: ``forward(q, dq, tau)`` gives ``(ok, q'')`` by the generated code
    ``generated = (STRUCTURE, forward_dynamics, mass_matrix_and_bias)`` with ``model``'s parameters,
    ``ok`` false where it gives up (a pivot not positive, a q or q'' that is not finite: the generic
    algorithm says what is wrong); ``applies``: whether the code was generated for ``model``'s
    structure.  Both are truth values, not forks, so that the native build follows them in a loop."""
    shape, generated_forward, _ = generated
    applies = same_structure(model, shape)
    p = parameter_values(model, shape)

    @subroutine
    def forward(q, dq, tau):
        finite = all(x - x == 0.0 for x in q)
        if finite is not True:    # traced, or not finite: cos of an infinite angle raises, so not taken
            q = [select(finite, x, 0.0) for x in q]
        ok, ddq = generated_forward(q, dq, tau, p)
        total = 0.0
        for x in ddq:   # a left fold (Python >= 3.12's sum() is compensated, the C's is not)
            total = total + x
        return select(finite, select(ok, total * 0.0 == 0.0, False), False), ddq

    return forward, applies


def bind(model, generated):
    """``(forward_dynamics(q, dq, tau), mass_matrix_and_bias(q, dq))`` of the generated code
    ``generated = (STRUCTURE, forward_dynamics, mass_matrix_and_bias)`` for ``model``, or None when it
    was generated for another structure (then use the generic algorithms). Where the generated code
    gives up (:func:`checked_forward`), q'' is the generic forward dynamics' (or its error)."""
    shape, _, both = generated
    if not same_structure(model, shape):
        return None
    checked, _ = checked_forward(model, generated)
    p = parameter_values(model, shape)

    def forward_dynamics(q, dq, tau):
        ok, ddq = checked(q, dq, tau)
        return ddq if ok else aba.forward_dynamics(model, q, dq, tau)

    @subroutine
    def mass_matrix_and_bias(q, dq):
        return both(q, dq, p)

    return forward_dynamics, mass_matrix_and_bias
