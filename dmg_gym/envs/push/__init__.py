"""YumiPush-v0: one in-hand push by the other gripper, goal-conditioned, and its scripted policy."""
