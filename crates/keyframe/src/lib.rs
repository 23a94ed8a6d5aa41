//! keyframe (to be written)
