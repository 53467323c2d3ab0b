"""Integer codes shared by the host and the kernels, each defined once: an IntEnum for the host
(config names are the members' lower-case names) and a ``wp.constant`` per member for the kernels."""

from enum import IntEnum

import warp as wp

wp.set_module_options({"enable_backward": False})


class JointType(IntEnum):
    """Joint of a body to its parent (ModelArrays.body_jtype)."""

    FREE = 0
    BALL = 1
    HINGE = 2
    UNIVERSAL = 3


class ShapeType(IntEnum):
    """Collision and liquid shape (ModelArrays.shape_type)."""

    SPHERE = 0
    CAPSULE = 1
    BOX = 2


class DragModel(IntEnum):
    """Liquid drag model of a schedule row (LiquidArrays.drag_model)."""

    SEED = 0  # the seed's C_d mu
    REYNOLDS = 1  # C_d(Re) of the shape's correlation


class Correlation(IntEnum):
    """C_d(Re) correlation (kernels/drag.py drag_coefficient): spheres the sphere's; capsules and boxes the cylinder's."""

    SPHERE = 0
    CYLINDER = 1


class Frame(IntEnum):
    """Frame of a joint target (ControllerArrays.role_frame)."""

    PARENT = 0
    CHARACTER = 1


class Reverse(IntEnum):
    """Stance on which a trajectory component's angle is negated (ControllerArrays.comp_reverse)."""

    NEVER = 0
    LEFT = 1
    RIGHT = 2


class ProfilePart(IntEnum):
    """Part of a walk step that the profiling kernel repeats (kernels/profile.py)."""

    KINEMATICS = 0
    CONTACTS = 1
    LIQUID = 2
    CONTROLLER = 3
    ABA = 4
    INTEGRATION = 5
    METRICS = 6


JOINT_NQ = {JointType.FREE: 7, JointType.BALL: 4, JointType.HINGE: 1, JointType.UNIVERSAL: 2}  # qpos coordinates
JOINT_NV = {JointType.FREE: 6, JointType.BALL: 3, JointType.HINGE: 1, JointType.UNIVERSAL: 2}  # qvel DOFs

JOINT_FREE = wp.constant(int(JointType.FREE))
JOINT_BALL = wp.constant(int(JointType.BALL))
JOINT_HINGE = wp.constant(int(JointType.HINGE))
JOINT_UNIVERSAL = wp.constant(int(JointType.UNIVERSAL))
SHAPE_SPHERE = wp.constant(int(ShapeType.SPHERE))
SHAPE_CAPSULE = wp.constant(int(ShapeType.CAPSULE))
SHAPE_BOX = wp.constant(int(ShapeType.BOX))
DRAG_SEED = wp.constant(int(DragModel.SEED))
DRAG_REYNOLDS = wp.constant(int(DragModel.REYNOLDS))
CORRELATION_SPHERE = wp.constant(int(Correlation.SPHERE))
CORRELATION_CYLINDER = wp.constant(int(Correlation.CYLINDER))
FRAME_PARENT = wp.constant(int(Frame.PARENT))
FRAME_CHARACTER = wp.constant(int(Frame.CHARACTER))
REVERSE_LEFT = wp.constant(int(Reverse.LEFT))
REVERSE_RIGHT = wp.constant(int(Reverse.RIGHT))
PART_KINEMATICS = wp.constant(int(ProfilePart.KINEMATICS))
PART_CONTACTS = wp.constant(int(ProfilePart.CONTACTS))
PART_LIQUID = wp.constant(int(ProfilePart.LIQUID))
PART_CONTROLLER = wp.constant(int(ProfilePart.CONTROLLER))
PART_ABA = wp.constant(int(ProfilePart.ABA))
PART_INTEGRATION = wp.constant(int(ProfilePart.INTEGRATION))
FREE_DOFS = wp.constant(JOINT_NV[JointType.FREE])
BALL_DOFS = wp.constant(JOINT_NV[JointType.BALL])
HINGE_DOFS = wp.constant(JOINT_NV[JointType.HINGE])
UNIVERSAL_DOFS = wp.constant(JOINT_NV[JointType.UNIVERSAL])


def by_name(codes: type[IntEnum]) -> dict[str, int]:
    """{lower-case name: code} of an IntEnum: the names configs use, plain ints (Warp funcs called from
    Python take no IntEnum)."""
    return {m.name.lower(): int(m) for m in codes}
