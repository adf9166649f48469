"""Export of the mechanism to other simulators: MJCF (MuJoCo) and URDF (Pinocchio, Drake, viewers).

- :mod:`.tree`: the spanning tree both formats share, and :func:`mjcf_state` (its coordinates at a pose);
- :mod:`.mjcf`: the MuJoCo model (:func:`to_mjcf`, :class:`MujocoSettings`);
- :mod:`.urdf`: the URDF (:func:`to_urdf`) and its loop-closure sidecar (:func:`urdf_loops`).

None of them needs MuJoCo or Pinocchio; see docs/export.md.
"""

from .mjcf import FILL_INERTIA, INTEGRATORS, MujocoSettings, keyframe_poses, to_mjcf
from .tree import ACTUATED, HINGES, JOINTS, REFERENCE_Q4, joint_ranges, mjcf_state, tree_coordinates
from .urdf import LOOPS, to_urdf, urdf_loops

__all__ = ["ACTUATED", "FILL_INERTIA", "HINGES", "INTEGRATORS", "JOINTS", "LOOPS", "MujocoSettings", "REFERENCE_Q4",
           "joint_ranges", "keyframe_poses", "mjcf_state", "to_mjcf", "to_urdf", "tree_coordinates", "urdf_loops"]
