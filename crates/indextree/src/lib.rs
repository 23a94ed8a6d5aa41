//! indextree (to be written)
