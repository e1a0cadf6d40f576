"""Planning on a DMG: grasp mapping, in-hand search, angle sequences, primitives, regrasps."""
