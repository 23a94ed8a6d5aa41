//! What the `nncluster` binary does, as a library call: one square distance
//! matrix in, `clusters.json` ([`crate::report`]) out.
//!
//! ```no_run
//! use nncluster::NnOptions;
//! nncluster::cli::run("dist-L1.csv".as_ref(), "clusters.json".as_ref(), &NnOptions::default()).unwrap();
//! ```

use crate::{nn_cluster, report, NnOptions};
#[cfg(feature = "cli")]
use crate::{AlphaMax, MergeRule};
use motion_model::{DistMatrix, Error};
use std::path::Path;

/// The two readings of §4.1 the paper leaves open, as command-line options:
/// declared once for the `nncluster` binary and `indextree build`, which
/// flatten them (`#[command(flatten)]`), so both spell and explain them
/// alike.
#[cfg(feature = "cli")]
#[derive(clap::Args, Clone, Debug)]
pub struct NnArgs {
    /// How to read step 5's "γ_i smaller than either of α_i,max and α_k,max":
    /// `both` (γ below each, the English reading; default) or `any` (γ below
    /// at least one). Example: --merge-rule any
    #[arg(long, default_value = "both", value_parser = |s: &str| s.parse::<MergeRule>())]
    pub merge_rule: MergeRule,
    /// What α_max is taken over: `spanning` (the connections that built the
    /// cluster; default) or `all-pairs` (every pair of members).
    /// Example: --alpha-max all-pairs
    #[arg(long, default_value = "spanning", value_parser = |s: &str| s.parse::<AlphaMax>())]
    pub alpha_max: AlphaMax,
}

#[cfg(feature = "cli")]
impl From<&NnArgs> for NnOptions {
    fn from(a: &NnArgs) -> Self {
        NnOptions { merge_rule: a.merge_rule, alpha_max: a.alpha_max }
    }
}

/// Clusters the motions of the square distance CSV `input` (`-` = stdin)
/// and writes the report to `output` (atomically; `-` = stdout). A matrix
/// that is not the full square with rows in the header's order, or not
/// distances (zero diagonal, symmetric: [`DistMatrix::read_distances`]), is
/// refused, naming the file.
pub fn run(input: &Path, output: &Path, opts: &NnOptions) -> Result<(), Error> {
    motion_model::io::check_outputs([input], [output])?;
    let pb = motion_model::progress::bar(2, "nncluster");
    let m = DistMatrix::read_distances(input)?;
    pb.inc(1);
    let c = nn_cluster(m.n_cols(), &m.data, opts);
    pb.finish_and_clear();
    motion_model::io::write_json(output, &report(&m.cols, &c, opts))
}

#[cfg(test)]
mod tests {
    use super::*;
    use motion_model::ExitCode;

    #[test]
    fn clusters_a_file_and_refuses_a_non_square_one() {
        let dir = tempfile::tempdir().unwrap();
        let input = dir.path().join("d.csv");
        // Two pairs far apart.
        std::fs::write(&input, "id,a,b,c,d\na,0,1,9,9\nb,1,0,9,9\nc,9,9,0,1\nd,9,9,1,0\n").unwrap();
        let output = dir.path().join("c.json");
        run(&input, &output, &NnOptions::default()).unwrap();
        let doc: serde_json::Value = serde_json::from_slice(&std::fs::read(&output).unwrap()).unwrap();
        assert_eq!(doc["clusters"], serde_json::json!([["a", "b"], ["c", "d"]]));

        std::fs::write(&input, "id,a,b\na,0,1\n").unwrap();
        let e = run(&input, &dir.path().join("x.json"), &NnOptions::default()).unwrap_err();
        assert_eq!(e.exit_code(), 2);
        assert!(e.to_string().starts_with(&format!("{}: expected a full 2×2 matrix", input.display())), "{e}");
        assert!(!dir.path().join("x.json").exists());
        for bad in ["id,a,b\na,0,1\nb,2,0\n", "id,a,b\na,1,1\nb,1,0\n"] {
            std::fs::write(&input, bad).unwrap();
            let e = run(&input, &dir.path().join("x.json"), &NnOptions::default()).unwrap_err();
            assert_eq!(e.exit_code(), 2);
            assert!(e.to_string().starts_with(&format!("{}:", input.display())), "{e}");
        }
        assert!(!dir.path().join("x.json").exists());
    }
}
