//! NN-rule clustering of real matrices (bandai-namco-1 under $MOCAP_DATA,
//! mocap-parse → keyframe → elastic with default parameters): the figures
//! quoted in the crate docs.
#[path = "../../indextree/tests/real/mod.rs"]
mod real;

use motion_model::Level;
use nncluster::{j_nn, nn_cluster, AlphaMax, MergeRule, NnOptions};

#[test]
#[ignore = "needs MOCAP_DATA"]
fn bandai_namco_clusters() {
    let dir = motion_model::testdata::need_data_set("bandai-namco-1");
    let lib = real::load(&dir);
    let n = lib.ids.len();
    for l in Level::ALL {
        let d = &lib.levels[l.index()].data;
        let mut counts = Vec::new();
        for rule in [MergeRule::Both, MergeRule::Any] {
            for alpha in [AlphaMax::Spanning, AlphaMax::AllPairs] {
                let c = nn_cluster(n, d, &NnOptions { merge_rule: rule, alpha_max: alpha });
                assert!(c.clusters.iter().all(|g| g.len() >= 2), "{l} {rule} {alpha}: a singleton");
                assert_eq!(c.clusters.iter().map(Vec::len).sum::<usize>(), n);
                if alpha == AlphaMax::AllPairs {
                    assert_eq!(c.j_nn, j_nn(n, d, &c.clusters));
                }
                eprintln!(
                    "{l} {rule:>4} {alpha:>9}: {:>3} clusters, purity {:.2}, J_NN {}",
                    c.clusters.len(),
                    real::purity(&lib.labels, &c.clusters),
                    c.j_nn
                );
                counts.push(c.clusters.len());
            }
        }
        // The English reading partitions the library; the loose one may not.
        assert!(counts[0] >= 2, "{l}: 'both' + spanning made {} cluster(s)", counts[0]);
        assert!(counts[2] <= counts[0] && counts[3] <= counts[1], "{l}: 'any' merges at least as much as 'both'");
    }
}
