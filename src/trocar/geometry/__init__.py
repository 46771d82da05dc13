"""Geometry helpers: SO(3)/SE(3), array validation. The lowest layer; imports only numpy."""

from trocar.geometry.se3 import invert_pose, make_pose, translation
from trocar.geometry.so3 import (
    axis_angle,
    matrix_from_quaternion,
    quaternion_from_matrix,
    rot_x,
    rot_y,
    rot_z,
    rotation_distance,
    rotation_vector,
    skew,
    wrap_angle,
)

__all__ = [
    "axis_angle",
    "invert_pose",
    "make_pose",
    "matrix_from_quaternion",
    "quaternion_from_matrix",
    "rot_x",
    "rot_y",
    "rot_z",
    "rotation_distance",
    "rotation_vector",
    "skew",
    "translation",
    "wrap_angle",
]
