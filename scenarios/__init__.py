"""crosswbc's shared vocabulary: the robot twin, contacts, tasks and scenario files."""

from .errors import CrossWBCError
from .robot import Robot, Sole, available_robots, load_robot

__all__ = ["CrossWBCError", "Robot", "Sole", "available_robots", "load_robot"]
