//! nncluster (to be written)
