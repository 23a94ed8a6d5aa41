//! What the `nncluster` binary does, as a library call: one square distance
//! matrix in, `clusters.json` ([`crate::report`]) out.
//!
//! ```no_run
//! use nncluster::NnOptions;
//! nncluster::cli::run("dist-L1.csv".as_ref(), "clusters.json".as_ref(), &NnOptions::default()).unwrap();
//! ```

use crate::{nn_cluster, report, NnOptions};
use motion_model::{DistMatrix, Error};
use std::path::Path;

/// Clusters the motions of the square distance CSV `input` (`-` = stdin)
/// and writes the report to `output` (atomically; `-` = stdout). A matrix
/// that is not the full square with rows in the header's order is refused
/// ([`DistMatrix::read_square`]), naming the file.
pub fn run(input: &Path, output: &Path, opts: &NnOptions) -> Result<(), Error> {
    let pb = motion_model::cli::progress(2, "nncluster");
    let m = DistMatrix::read_square(input)?;
    pb.inc(1);
    let c = nn_cluster(m.n_cols(), &m.data, opts);
    pb.finish_and_clear();
    motion_model::io::write_json(output, &report(&m.cols, &c, opts))
}
