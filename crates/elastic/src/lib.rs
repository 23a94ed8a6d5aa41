//! elastic (to be written)
