"""mocapclass: learn classes of human motion from motion-capture takes and find them in new takes.

The modules follow the data flow; each imports only the ones before it:
``formats`` (readers, writers) -> ``scene`` (the model they produce) -> ``kinematics`` (forward
kinematics) -> ``canonical`` (shared joint names) -> ``annotation`` (the thesis's XML export) ->
``cli`` (argument parsing only).
"""

from .errors import MocapFormatError
from .formats import load_scene, read_bvh, write_bvh
from .scene import Motion, Scene, Skeleton

__version__ = "0.1.0"
__all__ = ["MocapFormatError", "Motion", "Scene", "Skeleton", "load_scene", "read_bvh", "write_bvh"]
