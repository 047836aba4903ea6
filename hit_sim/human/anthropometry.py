"""The person's dimensions and segment masses, with their sources (docs/models.md, "The person").

One adult, height ``HEIGHT`` and mass ``MASS`` (chosen: a 50th-percentile man). Lengths are
fractions of the height from Winter, "Biomechanics and Motor Control of Human Movement" (4th ed.,
2009), Fig. 4.1 (after Drillis and Contini, 1966); masses are fractions of the body mass from
Winter's Table 4.1 (Dempster's data). Radii and depths, which neither gives, are chosen at the
order of DIN 33402-2's and NASA-STD-3000's (Vol. I, §3) 50th-percentile breadths and depths and
say so.

Frames (the scene builds them, :mod:`hit_sim.human.body` poses them):

- the trunk ``human_torso``: origin at the right hip joint's height beneath the right shoulder,
  +z up the trunk to the shoulders, +x toward the person's left, +y backward (the person faces
  the robot, world -y, so at zero lean the trunk frame is the world's);
- the right upper arm ``human_upper_arm``: origin at the shoulder, +x toward the elbow;
- the right forearm with its hand ``human_arm``: origin at the wrist, +x from the elbow to the
  fingers, +z the back of the hand.
"""

from __future__ import annotations

import math

HEIGHT = 1.75  # [m] (chosen)
MASS = 75.0  # [kg] (chosen)

# --- Segment lengths (Winter, Fig. 4.1) ----------------------------------------------------
UPPER_ARM_LENGTH = 0.186 * HEIGHT  # [m] shoulder to elbow, 0.326
FOREARM_LENGTH = 0.146 * HEIGHT  # [m] elbow to wrist, 0.256
SHOULDER_WIDTH = 0.259 * HEIGHT  # [m] between the shoulder joints (biacromial), 0.453
HIP_WIDTH = 0.191 * HEIGHT  # [m] 0.334
TRUNK_LENGTH = (0.818 - 0.530) * HEIGHT  # [m] shoulder (0.818 H) to hip joint (0.530 H), 0.504
NECK_LENGTH = (0.870 - 0.818) * HEIGHT  # [m] shoulder to chin (0.870 H), 0.091
HEAD_LENGTH = (1.0 - 0.870) * HEIGHT  # [m] chin to the top of the head, 0.228

# --- Segment masses (Winter, Table 4.1) ------------------------------------------------------
HAND_MASS = 0.006 * MASS  # [kg] 0.45
FOREARM_MASS = 0.016 * MASS  # [kg] 1.2
UPPER_ARM_MASS = 0.028 * MASS  # [kg] 2.1
HEAD_NECK_MASS = 0.081 * MASS  # [kg] 6.1
THORAX_MASS = 0.216 * MASS  # [kg] 16.2
ABDOMEN_MASS = 0.139 * MASS  # [kg] 10.4 (the pelvis, 0.142 M, lies below the hip joint: not modelled)

# --- Shapes (chosen) ---------------------------------------------------------------------------
# The hand (palm and fingers) and forearm in the forearm's frame, as hit_sim had them.
HAND_HALF = (0.045, 0.04, 0.012)  # [m] (chosen)
HAND_OFFSET = (0.05, 0.0, -0.012)  # [m] (chosen)
FOREARM_RADIUS = 0.03  # [m] (chosen)
UPPER_ARM_RADIUS = 0.045  # [m] (chosen; about DIN 33402-2's upper-arm girth / 2 pi)
TRUNK_DEPTH_HALF = 0.1  # [m] (chosen; chest depth 0.2-0.25 m in DIN 33402-2 / NASA-STD-3000)
CHEST_WIDTH_HALF = 0.16  # [m] (chosen; chest breadth about 0.32 m)
ABDOMEN_WIDTH_HALF = 0.15  # [m] (chosen; under HIP_WIDTH / 2)
ABDOMEN_TOP = 0.22  # [m] abdomen box from the hip (z = 0) to here, chest above (chosen)
CHEST_TOP = TRUNK_LENGTH - 0.04  # [m] (chosen: the shoulders' capsule covers the top)
SHOULDERS_RADIUS = 0.05  # [m] the capsule between the shoulder joints (chosen)
NECK_RADIUS = 0.055  # [m] (chosen)
SKULL_RADIUS = 0.095  # [m] (chosen; head breadth 0.155 m, length 0.195 m in DIN 33402-2)
FACE_HALF = (0.06, 0.02, 0.065)  # [m] a plate before the skull: the face (chosen)
# Nose keypoint: on the face, in the skull's frame (chosen).
NOSE_IN_SKULL = (0.0, -(SKULL_RADIUS + 0.01), -0.01)  # [m]

# --- Posture (chosen) ----------------------------------------------------------------------------
# The trunk leans forward (a pitch about the hip joint's axis) just enough that the working wrist
# lies within REACH_SHARE of the arm's length from the shoulder: never less than REST_LEAN (which
# keeps the hips behind the table's edge with the right shoulder where the scene puts it) nor more
# than MAX_LEAN.
REST_LEAN = math.radians(10.0)  # [rad] (chosen)
MAX_LEAN = math.radians(45.0)  # [rad] (chosen)
REACH_SHARE = 0.95  # (chosen: a reaching arm stays a little bent)
# The elbow's swivel: of all elbows that join the two segments, the one nearest this direction
# from the shoulder (down, and out to the arm's own side by about 20 degrees) (chosen).
ELBOW_DOWN_OUT = (0.35, 1.0)  # (outward, downward) components before normalisation
# The left arm hangs at rest from the left shoulder, carried by the trunk (it leans with it): the
# upper arm abducted this much from the trunk's axis, the forearm flexed forward this much from the
# upper arm's line, the back of the hand outward (chosen: clear of the table's edge at every lean).
LEFT_ARM_ABDUCTION = math.radians(6.0)  # [rad] (chosen)
LEFT_ELBOW_FLEXION = math.radians(20.0)  # [rad] (chosen)

__all__ = [name for name in dir() if name.isupper()]
