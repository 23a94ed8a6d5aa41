//! The build that does not need all n² pairs (placeholder, filled in next).

use crate::dist::Distances;
use crate::{BuildOptions, Node};

pub(crate) fn build(d: &dyn Distances, opts: &BuildOptions) -> (Vec<Node>, Vec<Vec<usize>>) {
    crate::exact_bounded_pub(d, d.len(), opts)
}
