"""The paper's inchworm: procedural body (:mod:`.body`), the meshes shipped with the package
(:mod:`.shipped`) and their rebuild command (:mod:`.rebuild`), the warm-start library
(:mod:`.warm_start`), the robot and its gait (:mod:`.robot`), planar pose fitting (:mod:`.pose`)."""
from .body import (InchwormBodyParams, cable_path_mm, front_box_mm, inchworm_region_labels, make_inchworm_mesh,
                   make_inchworm_surface, rear_box_mm)
from .robot import PHASES, Inchworm, InchwormParams, StepResult

__all__ = ["Inchworm", "InchwormParams", "StepResult", "PHASES",
           "InchwormBodyParams", "make_inchworm_mesh", "make_inchworm_surface", "inchworm_region_labels",
           "cable_path_mm", "front_box_mm", "rear_box_mm"]
