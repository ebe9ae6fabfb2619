"""The body: what a take is (:class:`Scene`: skeleton and motion), forward kinematics, the canonical
joints every skeleton is mapped to, the per-frame features every skeleton shares (their layout,
their extraction, motion tracks) and key poses."""

from .._faces import face

__getattr__, __dir__, __all__ = face(__name__, {
    "Scene": "scene",
    "Skeleton": "scene",
    "Motion": "scene",
    "forward_kinematics": "kinematics",
    "map_joints": "canonical",
    "JointMapping": "canonical",
    "TakeFeatures": "layout",
    "extract_features": "features",
    "FeatureStream": "features",
    "motion_track": "tracks",
    "plain_track": "tracks",
    "KeyPoses": "keyposes",
    "make_extractor": "keyposes",
})
