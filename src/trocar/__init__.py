"""trocar: a simulator of robot-assisted laparoscopic surgery.

A KUKA LBR iiwa 14 with a Barrett BH8-282 hand grasps a laparoscopic instrument, inserts it
through a trocar port of an abdomen phantom and moves its tip along surgical paths while the
shaft pivots about the trocar point (the Remote Center of Motion).
"""

from trocar.errors import ModelError, NonFiniteError, ShapeError, TrocarError, UnknownNameError

__version__ = "0.1.0"

__all__ = [
    "ModelError",
    "NonFiniteError",
    "ShapeError",
    "TrocarError",
    "UnknownNameError",
    "__version__",
]
