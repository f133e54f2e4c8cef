"""Collision groups of the MuJoCo world (contype / conaffinity bits), shared by the robot and the scene."""

STATIC, OBJECT, ARM, FINGER = 1, 2, 4, 8
COLLIDES = {  # name: (contype, conaffinity)
    "static": (STATIC, OBJECT | FINGER),
    "object": (OBJECT, STATIC | OBJECT | ARM | FINGER),
    "arm": (ARM, OBJECT),
    "finger": (FINGER, STATIC | OBJECT),
}
