"""Arm models: analytic planar arms and any pinocchio model."""

from .base import Arm, PostureData
from .pinocchio_arm import PinocchioArm
from .planar import PlanarArm

__all__ = ["Arm", "PostureData", "PlanarArm", "PinocchioArm"]
