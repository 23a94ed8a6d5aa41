//! retrieve (to be written)
