"""Per-joint descriptor s_j (paper Table 1), in `DESCRIPTOR_FEATURES` order.

    s_j = [type_pris, type_rev, ax, ay, az, hard_lower, hard_upper,
           log(damping), friction_anchor, lateral_friction, spinning_friction, log(stiffness)]

Contact values come from the joint's child link, else the robot-wide values, else
`DEFAULT_CONTACT` (see docs/design/embodiment.md).
"""

from __future__ import annotations

import math

import numpy as np

from morphformer.embodiment.core import DESCRIPTOR_FEATURES, ContactParams, Joint

# MuJoCo's own geom defaults, mapped like any MJCF geom (friction="1 0.005 0.0001",
# solref="0.02 1", solimp dmax 0.95 -> stiffness 1/(0.95*0.02)^2, damping 2/(0.95*0.02)): the
# values a description without contact data is simulated with here.
DEFAULT_CONTACT = ContactParams(
    lateral_friction=1.0,
    spinning_friction=0.005,
    rolling_friction=0.0001,
    stiffness=1.0 / (0.95 * 0.02) ** 2,
    damping=2.0 / (0.95 * 0.02),
    friction_anchor=False,
    source="default",
)


def joint_descriptor(joint: Joint, axis_frame: str = "joint") -> np.ndarray:
    """[12] raw s_j of one action joint. Requires stiffness, damping > 0 (checked by the loader).
    axis_frame "joint": the axis as the description writes it (the paper's); "base": in the robot's
    base frame at the zero configuration (`frames.py`)."""
    c = joint.contact
    if axis_frame == "joint":
        axis = joint.axis
    elif axis_frame == "base":
        if joint.axis_base is None:
            raise ValueError(
                f"joint {joint.name!r} has no base-frame axis (an Embodiment built without its description)"
            )
        axis = joint.axis_base
    else:
        raise ValueError(f"axis_frame must be 'joint' or 'base', got {axis_frame!r}")
    row = [
        float(joint.type == "prismatic"),
        float(joint.type in ("revolute", "continuous")),
        *axis,
        joint.lower,
        joint.upper,
        math.log(c.damping),
        float(c.friction_anchor),
        c.lateral_friction,
        c.spinning_friction,
        math.log(c.stiffness),
    ]
    assert len(row) == len(DESCRIPTOR_FEATURES)
    return np.array(row, dtype=np.float64)


def descriptor_matrix(joints: tuple[Joint, ...], axis_frame: str = "joint") -> np.ndarray:
    """[J, 12] raw descriptors of the action joints."""
    return np.stack([joint_descriptor(j, axis_frame) for j in joints])
