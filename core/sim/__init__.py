"""MuJoCo simulation of a scene: the Jaco from example-robot-data, the cuboids and the regions (§6.2)."""

from core.sim.meshes import MeshError, converted_meshes, robot_urdf
from core.sim.world import BodyPose, SimConfig, SimWorld, build_spec

__all__ = ["BodyPose", "MeshError", "SimConfig", "SimWorld", "build_spec", "converted_meshes", "robot_urdf"]
