use super::*;
use motion_model::rng::SplitMix64;

/// 0-based position of a level of the paper tree (L1 → 0).
fn li(l: LevelSel) -> usize {
    match l {
        LevelSel::Level(l) => l.index(),
        LevelSel::Body => panic!("the paper tree has no body nodes"),
    }
}

const L1: LevelSel = LevelSel::Level(Level::L1);
const L2: LevelSel = LevelSel::Level(Level::L2);

/// A library with a known hierarchy: `groups[l]` sub-groups per level,
/// motions of the same branch close on that level (noise < 10), branches
/// 100 apart. Returns ids, labels (the level-1 branch), matrices and the
/// per-level coordinates.
type Synthetic = (Vec<String>, Vec<Option<String>>, [DistMatrix; 5], Vec<[f64; 5]>);

fn synthetic(per_leaf: usize, branching: [usize; 5], seed: u64) -> Synthetic {
    let mut rng = SplitMix64::new(seed);
    let mut coords: Vec<[f64; 5]> = Vec::new();
    let mut labels = Vec::new();
    let total: usize = branching.iter().product();
    for leaf in 0..total {
        let mut rest = leaf;
        let mut branch = [0usize; 5];
        for l in (0..5).rev() {
            branch[l] = rest % branching[l];
            rest /= branching[l];
        }
        for _ in 0..per_leaf {
            let mut c = [0.0; 5];
            for l in 0..5 {
                c[l] = 100.0 * branch[l] as f64 + rng.range(0.0, 10.0);
            }
            coords.push(c);
            labels.push(Some(format!("g{}", branch[0])));
        }
    }
    let n = coords.len();
    let ids: Vec<String> = (0..n).map(|i| format!("m{i:03}.bvh")).collect();
    let mats: Vec<DistMatrix> = (0..5)
        .map(|l| {
            let d = coords.iter().flat_map(|a| coords.iter().map(move |b| (a[l] - b[l]).abs())).collect();
            DistMatrix::square(ids.clone(), d)
        })
        .collect();
    (ids, labels, mats.try_into().unwrap(), coords)
}

fn opts(min_leaf: usize) -> BuildOptions {
    BuildOptions { min_leaf, ..BuildOptions::paper() }
}

#[test]
fn every_motion_in_exactly_one_leaf_and_samples_in_their_child() {
    for seed in 0..6 {
        let (ids, labels, mats, _) = synthetic(5, [3, 2, 1, 2, 1], seed);
        let n = ids.len();
        let tree = build(ids, labels, &mats, None, &opts(4)).unwrap();
        tree.check().unwrap();
        let mut count = vec![0; n];
        for leaf in tree.leaves() {
            for &m in &tree.nodes[leaf].members {
                count[m] += 1;
            }
        }
        assert!(count.iter().all(|&c| c == 1), "{count:?}");
        for node in &tree.nodes {
            // Children partition their parent.
            if !node.children.is_empty() {
                let mut all: Vec<usize> = node.children.iter().flat_map(|&c| tree.nodes[c].members.clone()).collect();
                all.sort();
                assert_eq!(all, node.members);
            }
            for s in &node.samples {
                assert!(node.children.contains(&s.child));
                assert!(
                    tree.nodes[s.child].members.contains(&s.motion),
                    "sample {} not in child {}",
                    s.motion,
                    s.child
                );
            }
            for &c in &node.children {
                let k = node.samples.iter().filter(|s| s.child == c).count();
                assert_eq!(k, tree.settings.build.s.min(tree.nodes[c].members.len()));
            }
        }
    }
}

/// Branch of motion `i` on level index `l` of [`synthetic`].
fn branch(coords: &[[f64; 5]], i: usize, l: usize) -> usize {
    (coords[i][l] / 100.0) as usize
}

#[test]
fn the_tree_follows_the_hierarchy_level_by_level() {
    // 3 branches on L1, 2 on L2, none on L3, 2 on L4. NN-rule clustering
    // never mixes far-apart groups (nncluster's tests), though it may split
    // a branch into several clusters of its noise: every child of a node
    // split on level l lies inside one branch of l.
    let (ids, labels, mats, coords) = synthetic(5, [3, 2, 1, 2, 1], 1);
    let tree = build(ids, labels, &mats, None, &opts(4)).unwrap();
    let root = &tree.nodes[0];
    assert_eq!(root.level, Some(L1));
    assert!(root.children.len() >= 3);
    for node in &tree.nodes {
        let Some(level) = node.level else { continue };
        for &c in &node.children {
            let m = &tree.nodes[c].members;
            assert!(
                m.iter().all(|&i| branch(&coords, i, li(level)) == branch(&coords, m[0], li(level))),
                "child {c} mixes {level}"
            );
            // Levels strictly increase down a path.
            assert!(!matches!(tree.nodes[c].level, Some(l) if l <= level));
            assert_eq!(tree.nodes[c].depth, node.depth + 1);
        }
    }
    assert_eq!(show::leaf_purity(&tree), Some(1.0));
}

#[test]
fn a_level_with_one_cluster_passes_through() {
    // L1 is flat (all equal: one cluster) and L2 holds two far groups.
    let n = 12;
    let ids: Vec<String> = (0..n).map(|i| format!("m{i}")).collect();
    let flat = DistMatrix::square(ids.clone(), vec![1.0; n * n]);
    let x: Vec<f64> = (0..n).map(|i| if i < 6 { i as f64 } else { 100.0 + i as f64 * 1.3 }).collect();
    let split = DistMatrix::square(ids.clone(), x.iter().flat_map(|a| x.iter().map(move |b| (a - b).abs())).collect());
    let mats = [flat.clone(), split, flat.clone(), flat.clone(), flat];
    let tree = build(ids, vec![None; n], &mats, None, &opts(7)).unwrap();
    assert_eq!(tree.nodes[0].level, Some(L2));
    assert_eq!(tree.nodes[0].depth, 0);
    // Evenly spaced points: 0–5 are one cluster; 6–11 split into 6,7 | 8–11.
    let kids: Vec<&Vec<usize>> = tree.nodes[0].children.iter().map(|&c| &tree.nodes[c].members).collect();
    assert_eq!(kids, vec![&vec![0, 1, 2, 3, 4, 5], &vec![6, 7], &vec![8, 9, 10, 11]]);
    // All < min_leaf 7: the children are leaves, whatever L3–L5 say.
    assert!(tree.nodes[0].children.iter().all(|&c| tree.nodes[c].level.is_none()));
    assert_eq!(tree.nodes.len(), 4);
    // Flat everywhere: no level splits (one star cluster), the root is a leaf.
    let ids: Vec<String> = (0..n).map(|i| format!("m{i}")).collect();
    let flat = DistMatrix::square(ids.clone(), vec![1.0; n * n]);
    let mats = [flat.clone(), flat.clone(), flat.clone(), flat.clone(), flat];
    let tree = build(ids, vec![None; n], &mats, None, &opts(2)).unwrap();
    assert_eq!(tree.nodes.len(), 1);
    assert_eq!(tree.nodes[0].level, None);
}

#[test]
fn min_leaf_stops_splitting() {
    let (ids, labels, mats, _) = synthetic(5, [3, 2, 1, 2, 1], 2);
    let n = ids.len();
    let big = build(ids.clone(), labels.clone(), &mats, None, &opts(n + 1)).unwrap();
    assert_eq!(big.nodes.len(), 1, "a library smaller than min_leaf is one leaf");
    assert_eq!(big.leaves(), vec![0]);
    let exact = build(ids.clone(), labels.clone(), &mats, None, &opts(n)).unwrap();
    assert!(exact.nodes.len() > 1, "a sub-set of exactly min_leaf is still split");
    for min_leaf in [4, 8, 11] {
        let tree = build(ids.clone(), labels.clone(), &mats, None, &opts(min_leaf)).unwrap();
        for node in &tree.nodes {
            if node.members.len() < min_leaf {
                assert!(node.children.is_empty());
            }
        }
    }
}

#[test]
fn samples_are_the_medoid_and_its_nearest() {
    // One child {0..5} on a line 0, 1, 2, 3, 10: medoid is 2 (sum 1+2+... ),
    // then 1 and 3 (tie at distance 1: smaller index first).
    let x = [0.0, 1.0, 2.0, 3.0, 10.0_f64];
    let ids: Vec<String> = (0..5).map(|i| format!("m{i}")).collect();
    let m = DistMatrix::square(ids, x.iter().flat_map(|a| x.iter().map(move |b| (a - b).abs())).collect());
    assert_eq!(medoid(&m, &[0, 1, 2, 3, 4]), 2);
    assert_eq!(centre_samples(&m, &[0, 1, 2, 3, 4], 3), vec![2, 1, 3]);
    assert_eq!(centre_samples(&m, &[0, 4], 3), vec![0, 4]);
}

#[test]
fn build_bytes_are_deterministic() {
    let (ids, labels, mats, _) = synthetic(4, [2, 2, 2, 1, 1], 9);
    let a = serde_json::to_vec_pretty(&build(ids.clone(), labels.clone(), &mats, None, &opts(4)).unwrap()).unwrap();
    let b = serde_json::to_vec_pretty(&build(ids, labels, &mats, None, &opts(4)).unwrap()).unwrap();
    assert_eq!(a, b);
}

#[test]
fn mismatched_ids_are_refused() {
    let (ids, labels, mut mats, _) = synthetic(3, [2, 1, 1, 1, 1], 3);
    mats[2].cols[1] = "other".into();
    mats[2].rows[1] = "other".into();
    let err = build(ids, labels, &mats, None, &opts(4)).unwrap_err();
    assert_eq!(err.exit_code(), 2);
    assert!(err.to_string().contains("L3"), "{err}");
}

/// Root with three leaf children; samples: child A (node 1) = motions 0, 1,
/// 2; B (node 2) = 3, 4, 5; C (node 3) = 6, 7.
fn hand_tree() -> IndexTree {
    let leaf = |members: Vec<usize>, path: &str| Node {
        depth: 1,
        level: None,
        members,
        children: vec![],
        samples: vec![],
        path: path.into(),
        group: false,
    };
    let samples = [(0, 1), (1, 1), (2, 1), (3, 2), (4, 2), (5, 2), (6, 3), (7, 3)]
        .iter()
        .map(|&(motion, child)| Sample { motion, child })
        .collect();
    let root = Node {
        depth: 0,
        level: Some(L1),
        members: (0..9).collect(),
        children: vec![1, 2, 3],
        samples,
        path: "0".into(),
        group: false,
    };
    IndexTree {
        format_version: FORMAT_VERSION,
        neighbours: vec![],
        density: None,
        diffusion: None,
        lines: None,
        ids: (0..9).map(|i| format!("m{i}")).collect(),
        labels: vec![None; 9],
        nodes: vec![root, leaf(vec![0, 1, 2], "0.0"), leaf(vec![3, 4, 5], "0.1"), leaf(vec![6, 7, 8], "0.2")],
        settings: Settings {
            motions: "motions.jsonl".into(),
            keyframes: "keyframes.jsonl".into(),
            keyframe_params: serde_json::Value::Null,
            match_params: BTreeMap::new(),
            build: BuildOptions { s: 3, k: 3, min_leaf: 2, ..BuildOptions::paper() },
            brute_force: None,
            distances: None,
        },
    }
}

#[test]
fn descend_follows_the_knn_majority() {
    let tree = hand_tree();
    tree.check().unwrap();
    // The single nearest sample is in C (motion 6), but 2 of the 3 nearest
    // are in B: the vote picks B, 1-NN would pick C.
    let d = [9.0, 9.0, 9.0, 2.0, 3.0, 9.0, 1.0, 9.0];
    let got = tree.descend(3, 1, None, &mut |l, m| {
        assert_eq!(l, L1);
        d[m]
    });
    assert_eq!(got.reached, vec![2]);
    assert_eq!(got.evals, 8);
    let one = tree.descend(1, 1, None, &mut |_, m| d[m]);
    assert_eq!(one.reached, vec![3]);
    // All leaves once: reached, then the others in vote order (C has a
    // vote, A none).
    assert_eq!(got.leaves, vec![2, 3, 1]);
}

#[test]
fn vote_ties_go_to_the_nearer_voters_then_child_order() {
    let tree = hand_tree();
    // k = 2: one vote each for A (distance 2) and B (distance 1): B wins.
    let d = [2.0, 9.0, 9.0, 1.0, 9.0, 9.0, 9.0, 9.0];
    assert_eq!(tree.descend(2, 1, None, &mut |_, m| d[m]).reached, vec![2]);
    // Equal voter sums: the earlier child.
    let d = [1.0, 9.0, 9.0, 1.0, 9.0, 9.0, 9.0, 9.0];
    assert_eq!(tree.descend(2, 1, None, &mut |_, m| d[m]).reached, vec![1]);
    let standing = tree.vote(0, 2, None, &mut |_, m| d[m]);
    assert_eq!(standing.iter().map(|s| (s.child, s.votes)).collect::<Vec<_>>(), vec![(1, 1), (2, 1), (3, 0)]);
}

#[test]
fn excluded_motion_never_votes() {
    let tree = hand_tree();
    // Motion 0 is the query itself (distance 0) and would swing the vote to
    // A; excluded, B has the majority.
    let d = [0.0, 9.0, 9.0, 2.0, 3.0, 9.0, 1.0, 9.0];
    let with = tree.descend(3, 1, None, &mut |_, m| d[m]);
    assert_eq!(with.reached, vec![1], "without exclusion the self-match decides");
    let without = tree.descend(3, 1, Some(0), &mut |_, m| {
        assert_ne!(m, 0, "the excluded motion must not be measured");
        d[m]
    });
    assert_eq!(without.reached, vec![2]);
    assert_eq!(without.evals, 7);
}

#[test]
fn beam_wide_enough_reaches_every_leaf_and_leaves_are_complete() {
    let (ids, labels, mats, coords) = synthetic(4, [3, 2, 1, 2, 1], 4);
    let tree = build(ids, labels, &mats, None, &opts(4)).unwrap();
    let leaves = tree.leaves();
    assert!(leaves.len() >= 6);
    let mut rng = SplitMix64::new(8);
    for _ in 0..20 {
        let q: [f64; 5] = std::array::from_fn(|l| rng.range(0.0, 100.0 * 3.0) * if l < 2 { 1.0 } else { 0.5 });
        let mut f = |l: LevelSel, m: usize| (q[li(l)] - coords[m][li(l)]).abs();
        for beam in [1, 2, 3, leaves.len(), leaves.len() + 5] {
            let got = tree.descend(3, beam, None, &mut f);
            let mut all = got.leaves.clone();
            all.sort();
            assert_eq!(all, leaves, "every leaf exactly once");
            assert_eq!(got.reached.len(), beam.min(leaves.len()));
            assert_eq!(&got.leaves[..got.reached.len()], &got.reached[..]);
            if beam >= leaves.len() {
                let mut r = got.reached.clone();
                r.sort();
                assert_eq!(r, leaves);
            }
        }
    }
}

#[test]
fn a_query_from_the_library_finds_its_leaf() {
    // Each motion, queried with its own coordinates but excluded from the
    // vote, still reaches a leaf of its own L1 branch.
    let (ids, labels, mats, coords) = synthetic(4, [3, 2, 1, 1, 1], 6);
    let tree = build(ids, labels, &mats, None, &opts(4)).unwrap();
    for (i, qi) in coords.iter().enumerate() {
        let got = tree.descend(3, 1, Some(i), &mut |l, m| (qi[li(l)] - coords[m][li(l)]).abs());
        let leaf = &tree.nodes[got.reached[0]];
        assert_eq!(branch(&coords, leaf.members[0], 0), branch(&coords, i, 0), "motion {i}");
    }
}

#[test]
fn backtracking_visits_the_nearest_siblings_first() {
    // root (L1) → X = node 1 (L2, children 3, 4), Y = node 2 (leaf);
    // X's children 3 = {0,1}, 4 = {2,3}; Y = {4,5}.
    let mk = |depth, level, members: Vec<usize>, children: Vec<usize>, samples: Vec<(usize, usize)>, path: &str| Node {
        depth,
        level,
        members,
        children,
        samples: samples.into_iter().map(|(motion, child)| Sample { motion, child }).collect(),
        path: path.into(),
        group: false,
    };
    let mut tree = hand_tree();
    tree.ids.truncate(6);
    tree.labels.truncate(6);
    tree.nodes = vec![
        mk(0, Some(L1), (0..6).collect(), vec![1, 2], vec![(0, 1), (2, 1), (4, 2)], "0"),
        mk(1, Some(L2), (0..4).collect(), vec![3, 4], vec![(0, 3), (2, 4)], "0.0"),
        mk(1, None, vec![4, 5], vec![], vec![], "0.1"),
        mk(2, None, vec![0, 1], vec![], vec![], "0.0.0"),
        mk(2, None, vec![2, 3], vec![], vec![], "0.0.1"),
    ];
    tree.check().unwrap();
    // At the root X wins (0 and 2 near on L1); at X, child 4 wins on L2.
    let got = tree.descend(2, 1, None, &mut |l, m| match (l, m) {
        (L1, 4) => 5.0,
        (L1, _) => 1.0,
        (L2, 2) => 1.0,
        (L2, _) => 3.0,
        _ => unreachable!(),
    });
    assert_eq!(got.reached, vec![4]);
    assert_eq!(got.leaves, vec![4, 3, 2]);
    assert_eq!(got.evals, 5);
}

#[test]
fn load_checks_and_resolves() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("index.json");
    let tree = hand_tree();
    std::fs::write(&p, serde_json::to_vec(&tree).unwrap()).unwrap();
    let back = IndexTree::load(&p).unwrap();
    assert_eq!(back.nodes.len(), 4);
    assert_eq!(back.resolve(&p, "motions.jsonl"), dir.path().join("motions.jsonl"));
    assert_eq!(back.resolve(Path::new("index.json"), "a/b.jsonl"), PathBuf::from("a/b.jsonl"));
    assert_eq!(back.resolve(&p, "/abs/m.jsonl"), PathBuf::from("/abs/m.jsonl"));

    let mut bad = tree.clone();
    bad.nodes[0].samples[0].child = 2; // motion 0 is not in B
    std::fs::write(&p, serde_json::to_vec(&bad).unwrap()).unwrap();
    let err = IndexTree::load(&p).unwrap_err();
    assert_eq!(err.exit_code(), 2);
    assert!(err.to_string().contains("index.json"), "{err}");
    let mut bad = tree;
    bad.nodes[3].members.push(0); // motion 0 in two leaves
    std::fs::write(&p, serde_json::to_vec(&bad).unwrap()).unwrap();
    assert!(IndexTree::load(&p).unwrap_err().to_string().contains("2 leaves"));
}

#[test]
fn a_repeated_motion_id_is_named_with_both_places() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("index.json");
    let mut bad = hand_tree();
    bad.ids[5] = bad.ids[2].clone();
    std::fs::write(&p, serde_json::to_vec(&bad).unwrap()).unwrap();
    let err = IndexTree::load(&p).unwrap_err();
    assert_eq!(err.exit_code(), 2);
    let err = err.to_string();
    assert!(err.ends_with("index.json: ids[5] repeats the motion id 'm2' of ids[2]: every id must be unique"), "{err}");
}

#[test]
fn relative_paths_between_folders() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir_all(dir.path().join("a/b")).unwrap();
    std::fs::create_dir_all(dir.path().join("c")).unwrap();
    std::fs::write(dir.path().join("c/m.jsonl"), "").unwrap();
    assert_eq!(relative_path(&dir.path().join("a/b"), &dir.path().join("c/m.jsonl")), "../../c/m.jsonl");
    assert_eq!(relative_path(&dir.path().join("c"), &dir.path().join("c/m.jsonl")), "m.jsonl");
    assert_eq!(relative_path(dir.path(), Path::new("-")), "-");
}

#[test]
fn show_reports_purity_and_dot() {
    let (ids, mut labels, mats, _) = synthetic(4, [2, 1, 1, 1, 1], 5);
    labels[0] = Some("odd".into());
    let tree = build(ids, labels, &mats, None, &opts(8)).unwrap();
    let text = show::summary(&tree);
    // Leaves never mix the two L1 branches, so only the stray label is
    // outvoted (a leaf has ≥ 2 members): 7 of 8.
    assert!(text.contains("leaf purity: 0.875"), "{text}");
    assert!(text.contains(&format!("leaves: {}", tree.leaves().len())), "{text}");
    assert!(tree.leaves().len() >= 2);
    let dot = show::dot(&tree);
    assert!(dot.starts_with("digraph") && dot.contains("n0 -> n1"), "{dot}");
}

#[test]
fn absorb_small_merges_into_the_nearest_cluster() {
    // 0, 1 | 5, 6, 7, 8 | 20, 21.
    let x = [0.0, 1.0, 5.0, 6.0, 7.0, 8.0, 20.0, 21.0_f64];
    let d: Vec<f64> = x.iter().flat_map(|a| x.iter().map(move |b| (a - b).abs())).collect();
    let parts = vec![vec![0, 1], vec![2, 3, 4, 5], vec![6, 7]];
    assert_eq!(absorb_small(8, &d, parts.clone(), 2), parts, "nothing below 2");
    // min 3: {0,1} (smallest first member among the two pairs) has its least
    // NN value to the middle (L(1,2) = 2 + 4 − 2 = 4, vs L(1,6) = 6 + 6 − 2 = 10), so it
    // joins it; then {20,21} is the only small one and joins the rest.
    let l = nncluster::nn_value(8, &nncluster::nn_coefficients(8, &d));
    assert_eq!((l[8 + 2], l[8 + 6]), (4, 10));
    assert_eq!(absorb_small(8, &d, parts.clone(), 3), vec![(0..8).collect::<Vec<_>>()]);
    // A far cluster big enough stays apart.
    let parts = vec![vec![0, 1], vec![2, 3, 4, 5, 6, 7]];
    let x = [0.0, 1.0, 30.0, 31.0, 32.0, 33.0, 34.0, 35.0_f64];
    let d: Vec<f64> = x.iter().flat_map(|a| x.iter().map(move |b| (a - b).abs())).collect();
    assert_eq!(
        absorb_small(8, &d, vec![vec![0, 1, 2, 3], vec![4, 5, 6, 7]], 4),
        vec![vec![0, 1, 2, 3], vec![4, 5, 6, 7]]
    );
    assert_eq!(absorb_small(8, &d, parts, 3), vec![(0..8).collect::<Vec<_>>()]);
}

#[test]
fn min_child_gives_children_of_at_least_that_size() {
    let (ids, labels, mats, coords) = synthetic(6, [3, 2, 1, 1, 1], 12);
    let faithful = build(ids.clone(), labels.clone(), &mats, None, &opts(4)).unwrap();
    let o = BuildOptions { min_child: 4, ..opts(4) };
    let tree = build(ids, labels, &mats, None, &o).unwrap();
    tree.check().unwrap();
    assert_eq!(tree.settings.build.min_child, 4);
    for node in &tree.nodes {
        for &c in &node.children {
            assert!(tree.nodes[c].members.len() >= 4);
        }
        // Still never mixes far-apart branches of the splitting level.
        if let Some(level) = node.level {
            for &c in &node.children {
                let m = &tree.nodes[c].members;
                assert!(m.iter().all(|&i| branch(&coords, i, li(level)) == branch(&coords, m[0], li(level))));
            }
        }
    }
    assert!(tree.nodes[0].children.len() <= faithful.nodes[0].children.len());
    assert!(tree.nodes[0].children.len() >= 3);
}

/// §5 walked by hand: at each node sort the samples by distance (then
/// motion), take k, count per child, highest count wins, ties by the
/// smaller voter sum, then the nearer nearest sample, then child order.
fn reference_walk(
    tree: &IndexTree,
    k: usize,
    exclude: Option<usize>,
    d: &dyn Fn(LevelSel, usize) -> f64,
) -> (usize, usize) {
    let mut node = 0;
    let mut evals = 0;
    while let Some(level) = tree.nodes[node].level {
        let mut voters: Vec<(f64, usize, usize)> = tree.nodes[node]
            .samples
            .iter()
            .filter(|s| Some(s.motion) != exclude)
            .map(|s| (d(level, s.motion), s.motion, s.child))
            .collect();
        evals += voters.len();
        let nearest = |c: usize| voters.iter().filter(|v| v.2 == c).map(|v| v.0).fold(f64::INFINITY, f64::min);
        let near: Vec<f64> = tree.nodes[node].children.iter().map(|&c| nearest(c)).collect();
        voters.sort_by(|a, b| a.0.partial_cmp(&b.0).unwrap().then(a.1.cmp(&b.1)));
        let mut best: Option<(usize, f64, f64, usize)> = None;
        for (pos, &c) in tree.nodes[node].children.iter().enumerate() {
            let mine: Vec<f64> = voters.iter().take(k).filter(|v| v.2 == c).map(|v| v.0).collect();
            let cand = (mine.len(), mine.iter().sum::<f64>(), near[pos], c);
            let better = match best {
                None => true,
                Some(b) => cand.0 > b.0 || (cand.0 == b.0 && (cand.1 < b.1 || (cand.1 == b.1 && cand.2 < b.2))),
            };
            if better {
                best = Some(cand);
            }
        }
        node = best.unwrap().3;
    }
    (node, evals)
}

#[test]
fn descend_matches_a_reference_walk() {
    let mut rng = SplitMix64::new(31);
    for seed in 0..4 {
        let (ids, labels, mats, coords) = synthetic(4, [3, 2, 1, 2, 1], 40 + seed);
        let n = ids.len();
        let tree =
            build(ids, labels, &mats, None, &BuildOptions { s: 2, min_leaf: 4, ..BuildOptions::paper() }).unwrap();
        for _ in 0..30 {
            // Queries near a random motion, so votes are close contests.
            let at = rng.below(n);
            let q: [f64; 5] = std::array::from_fn(|l| coords[at][l] + rng.range(-8.0, 8.0));
            let d = |l: LevelSel, m: usize| (q[li(l)] - coords[m][li(l)]).abs();
            for k in [1, 2, 3, 5] {
                let exclude = if k % 2 == 0 { Some(at) } else { None };
                let got = tree.descend(k, 1, exclude, &mut |l, m| d(l, m));
                let (leaf, evals) = reference_walk(&tree, k, exclude, &d);
                assert_eq!((got.reached[0], got.evals), (leaf, evals), "k {k}");
            }
        }
    }
}

/// An index of the previous version (no `diffusion`) still loads, as one
/// whose answers keep their order; a newer version is refused by name.
#[test]
fn an_older_index_loads_and_a_newer_one_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("index.json");
    let mut doc = serde_json::to_value(hand_tree()).unwrap();
    doc["format_version"] = serde_json::json!(3);
    doc["settings"].as_object_mut().unwrap().remove("diffusion");
    std::fs::write(&path, doc.to_string()).unwrap();
    let old = IndexTree::load(&path).unwrap();
    assert_eq!((old.format_version, old.settings.build.diffusion), (3, 0));
    assert!(old.diffusion.is_none());
    doc["format_version"] = serde_json::json!(FORMAT_VERSION + 1);
    std::fs::write(&path, doc.to_string()).unwrap();
    let err = IndexTree::load(&path).unwrap_err().to_string();
    assert!(err.contains(&format!("is newer than this reader's {FORMAT_VERSION}")), "{err}");
}

/// An index's lines must give each motion one span, in file order, inside
/// the file: anything else is refused when the index is read.
#[test]
fn hostile_lines_are_refused_on_load() {
    use motion_model::io::Span;
    let spans = |n: usize| (0..n).map(|i| Span { line: i + 1, offset: 10 * i as u64, len: 9 }).collect::<Vec<_>>();
    let file = |spans: Vec<Span>| FileLines { bytes: 90, spans };
    let mut tree = hand_tree();
    tree.lines = Some(Lines { motions: file(spans(9)), keyframes: file(spans(9)) });
    tree.check().unwrap();
    type Edit = fn(&mut Vec<Span>);
    let broken: [(&str, Edit); 5] = [
        ("8 spans for 9 motions", |s| {
            s.pop();
        }),
        ("span 8 overlaps", |s| s[8].len = 11),
        ("span 3 overlaps", |s| s[3].offset = 25),
        ("span 5 overlaps", |s| s[5].line = 5),
        ("span 8 overlaps", |s| s[8].offset = u64::MAX),
    ];
    for (want, edit) in broken {
        let mut t = tree.clone();
        edit(&mut t.lines.as_mut().unwrap().keyframes.spans);
        let e = t.check().unwrap_err();
        assert!(e.starts_with("lines.keyframes: ") && e.contains(want), "{e}");
    }
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("index.json");
    let mut doc = serde_json::to_value(&tree).unwrap();
    doc["lines"]["motions"]["spans"][2] = serde_json::json!([3, 80, 11]);
    std::fs::write(&path, doc.to_string()).unwrap();
    let e = IndexTree::load(&path).unwrap_err();
    assert!(e.to_string().contains("index.json: lines.motions: span 2 overlaps"), "{e}");
    assert_eq!(motion_model::ExitCode::exit_code(&e), motion_model::EXIT_BAD_INPUT);
}
