"""The YuMi Smart gripper's limits that decide whether an object can be held, metres."""

from __future__ import annotations

#: Widest opening of the YuMi gripper's grasps (it opens 0.05 m; the rest is margin), m.
MAX_GRASP_OPENING_M = 0.045
#: Narrowest opening the YuMi fingers close on (a cup's 4 mm wall), m.
MIN_GRASP_OPENING_M = 0.003
#: Distance from the TCP back to the gripper base face (the object must stay in front), m.
BASE_FACE_BEHIND_TCP_M = 0.0235
