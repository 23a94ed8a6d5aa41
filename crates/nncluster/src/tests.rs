use super::*;
use motion_model::rng::SplitMix64;

const ALL_OPTS: [NnOptions; 4] = [
    NnOptions { merge_rule: MergeRule::Both, alpha_max: AlphaMax::Spanning },
    NnOptions { merge_rule: MergeRule::Any, alpha_max: AlphaMax::Spanning },
    NnOptions { merge_rule: MergeRule::Both, alpha_max: AlphaMax::AllPairs },
    NnOptions { merge_rule: MergeRule::Any, alpha_max: AlphaMax::AllPairs },
];

fn line(x: &[f64]) -> Vec<f64> {
    x.iter().flat_map(|a| x.iter().map(move |b| (a - b).abs())).collect()
}

/// Points in the plane; Euclidean distances.
fn plane(p: &[(f64, f64)]) -> Vec<f64> {
    p.iter().flat_map(|a| p.iter().map(move |b| ((a.0 - b.0).powi(2) + (a.1 - b.1).powi(2)).sqrt())).collect()
}

fn random_symmetric(n: usize, rng: &mut SplitMix64) -> Vec<f64> {
    let mut d = vec![0.0; n * n];
    for i in 0..n {
        for j in i + 1..n {
            let v = rng.range(0.1, 10.0);
            d[i * n + j] = v;
            d[j * n + i] = v;
        }
    }
    d
}

fn random_points(n: usize, rng: &mut SplitMix64) -> Vec<f64> {
    let p: Vec<(f64, f64)> = (0..n).map(|_| (rng.range(0.0, 10.0), rng.range(0.0, 10.0))).collect();
    plane(&p)
}

#[test]
fn coefficients_and_values_of_a_small_line() {
    // 0, 1, 3: ranks by hand.
    let d = line(&[0.0, 1.0, 3.0]);
    assert_eq!(nn_coefficients(3, &d), vec![0, 1, 2, 1, 0, 2, 2, 1, 0]);
    let l = nn_value(3, &nn_coefficients(3, &d));
    assert_eq!(l, vec![6, 0, 2, 0, 6, 1, 2, 1, 6]);
}

#[test]
fn equal_distances_rank_by_index() {
    let d = vec![1.0; 16];
    // Row 2 ranks 0, 1, 3 in index order.
    assert_eq!(&nn_coefficients(4, &d)[8..12], &[1, 2, 0, 3]);
}

/// The chain 0, 1, 3, 6.5, 10.5, 15.5 worked by hand (see the M and L
/// tables in the comments): step 4 gives {0,1,2} and {3,4,5}; γ = L(2,3) = 2.
#[test]
fn a_chain_worked_by_hand() {
    let d = line(&[0.0, 1.0, 3.0, 6.5, 10.5, 15.5]);
    // M rows (rank of j among i's neighbours):
    // 0: - 1 2 3 4 5 | 1: 1 - 2 3 4 5 | 2: 2 1 - 3 4 5
    // 3: 4 3 1 - 2 5 | 4: 5 4 3 1 - 2 | 5: 5 4 3 2 1 -
    let m = nn_coefficients(6, &d);
    assert_eq!(&m[18..24], &[4, 3, 1, 0, 2, 5]);
    let l = nn_value(6, &m);
    assert_eq!(l[2 * 6 + 3], 2);
    assert_eq!(l[3 * 6 + 5], 5);

    let spanning = nn_cluster(6, &d, &NnOptions::default());
    assert_eq!(spanning.clusters, vec![vec![0, 1, 2], vec![3, 4, 5]]);
    assert_eq!(spanning.initial_clusters, 2);
    // Spanning edges 0–1 (0), 2–1 (1) | 3–4 (1; 4 ties 3 and 5 at L = 1 and
    // picks the nearer 3), 5–4 (1).
    assert_eq!(spanning.alpha_max, vec![1.0, 1.0]);
    assert_eq!(spanning.gamma, vec![Some(2.0), Some(2.0)]);
    assert!(spanning.merges.is_empty());
    // L_IA = (0+2+1) + (1+5+1) = 10; β = −[(2−1)+(2−1)] = −2 for each.
    assert_eq!(spanning.l_ia, 10.0);
    assert_eq!(spanning.beta, vec![-2.0, -2.0]);
    assert_eq!(spanning.j_nn, 6.0);
    let any = nn_cluster(6, &d, &NnOptions { merge_rule: MergeRule::Any, ..Default::default() });
    assert_eq!(any.clusters, spanning.clusters);

    // Over all pairs, α = 2 for {0,1,2} (L(0,2)) and 5 for {3,4,5} (L(3,5)):
    // γ = 2 is below 5 but not below 2, so only the "any" reading merges.
    let both = nn_cluster(6, &d, &NnOptions { merge_rule: MergeRule::Both, alpha_max: AlphaMax::AllPairs });
    assert_eq!(both.clusters, vec![vec![0, 1, 2], vec![3, 4, 5]]);
    assert_eq!(both.alpha_max, vec![2.0, 5.0]);
    let any = nn_cluster(6, &d, &NnOptions { merge_rule: MergeRule::Any, alpha_max: AlphaMax::AllPairs });
    assert_eq!(any.clusters, vec![vec![0, 1, 2, 3, 4, 5]]);
    assert_eq!(any.merges.len(), 2, "{:?}", any.merges);
    assert_eq!((any.merges[0].from, any.merges[0].into, any.merges[0].edge), (0, 3, (2, 3)));
    assert_eq!(any.gamma, vec![None]);
}

#[test]
fn all_distances_equal_make_one_star() {
    let n = 5;
    let d = vec![2.5; n * n];
    for opts in &ALL_OPTS {
        let c = nn_cluster(n, &d, opts);
        // Index order ranks: L(i,j) = i + j − 1, so 0 picks 1 and every other
        // element picks 0.
        assert_eq!(c.clusters, vec![(0..n).collect::<Vec<_>>()]);
        assert_eq!(c.gamma, vec![None]);
        let l_ia: usize = (0..n).flat_map(|i| (i + 1..n).map(move |j| i + j - 1)).sum();
        assert_eq!(c.j_nn, l_ia as f64);
    }
}

#[test]
fn far_apart_groups_are_never_mixed() {
    let mut rng = SplitMix64::new(7);
    for trial in 0..60 {
        let groups = 2 + rng.below(4);
        let mut pts = Vec::new();
        let mut group_of = Vec::new();
        for g in 0..groups {
            let size = 2 + rng.below(7);
            let centre = (1000.0 * g as f64, 500.0 * (g % 2) as f64);
            for _ in 0..size {
                pts.push((centre.0 + rng.range(0.0, 10.0), centre.1 + rng.range(0.0, 10.0)));
                group_of.push(g);
            }
        }
        let n = pts.len();
        let d = plane(&pts);
        // "any" may chain groups (it reads the rule loosely); "both" must not.
        for opts in ALL_OPTS.iter().filter(|o| o.merge_rule == MergeRule::Both) {
            let c = nn_cluster(n, &d, opts);
            for cl in &c.clusters {
                assert!(cl.iter().all(|&m| group_of[m] == group_of[cl[0]]), "trial {trial} {opts:?}: {:?}", c.clusters);
            }
        }
    }
}

#[test]
fn no_singleton_clusters_ever() {
    let mut rng = SplitMix64::new(11);
    let mut merged = 0;
    for trial in 0..80 {
        let n = 2 + rng.below(40);
        let d = if trial % 2 == 0 { random_symmetric(n, &mut rng) } else { random_points(n, &mut rng) };
        for opts in &ALL_OPTS {
            let c = nn_cluster(n, &d, opts);
            merged += c.merges.len();
            let mut seen = vec![false; n];
            for cl in &c.clusters {
                assert!(cl.len() >= 2, "singleton in {:?}", c.clusters);
                assert!(cl.windows(2).all(|w| w[0] < w[1]));
                for &m in cl {
                    assert!(!seen[m]);
                    seen[m] = true;
                }
            }
            assert!(seen.iter().all(|&s| s));
            assert!(c.clusters.windows(2).all(|w| w[0][0] < w[1][0]));
            assert!(c.clusters.len() <= c.initial_clusters);
        }
    }
    assert!(merged > 0, "the random cases must exercise step 5");
}

#[test]
fn one_element_is_one_cluster() {
    let c = nn_cluster(1, &[0.0], &NnOptions::default());
    assert_eq!(c.clusters, vec![vec![0]]);
    // Its self-connection is its whole inner cost.
    assert_eq!(c.j_nn, 2.0);
}

#[test]
fn invariant_to_strictly_increasing_transforms() {
    let mut rng = SplitMix64::new(3);
    for _ in 0..30 {
        let n = 3 + rng.below(30);
        let d = random_points(n, &mut rng);
        let t: Vec<f64> = d.iter().map(|&x| (x * 0.7).exp() + x.powi(3) + 5.0).collect();
        for opts in &ALL_OPTS {
            assert_eq!(nn_cluster(n, &d, opts), nn_cluster(n, &t, opts));
        }
    }
}

#[test]
fn permuting_the_input_permutes_the_output() {
    let mut rng = SplitMix64::new(5);
    for _ in 0..30 {
        let n = 3 + rng.below(30);
        let d = random_points(n, &mut rng);
        // perm[new] = old
        let mut perm: Vec<usize> = (0..n).collect();
        for i in (1..n).rev() {
            perm.swap(i, rng.below(i + 1));
        }
        let mut pd = vec![0.0; n * n];
        for a in 0..n {
            for b in 0..n {
                pd[a * n + b] = d[perm[a] * n + perm[b]];
            }
        }
        for opts in &ALL_OPTS {
            let c = nn_cluster(n, &d, opts);
            let p = nn_cluster(n, &pd, opts);
            let mapped: Vec<Vec<usize>> = p
                .clusters
                .iter()
                .map(|cl| {
                    let mut v: Vec<usize> = cl.iter().map(|&m| perm[m]).collect();
                    v.sort();
                    v
                })
                .collect();
            let mut by_first: Vec<(Vec<usize>, f64, Option<f64>)> =
                mapped.into_iter().zip(&p.alpha_max).zip(&p.gamma).map(|((c, &a), &g)| (c, a, g)).collect();
            by_first.sort_by_key(|x| x.0[0]);
            let want: Vec<(Vec<usize>, f64, Option<f64>)> =
                c.clusters.iter().cloned().zip(&c.alpha_max).zip(&c.gamma).map(|((c, &a), &g)| (c, a, g)).collect();
            assert_eq!(by_first, want);
            assert_eq!(p.j_nn, c.j_nn);
        }
    }
}

/// J_NN from scratch: ranks by counting, NN values, γ/ω_k by brute force,
/// β by the paper's four cases — no code shared with the library except the
/// clustering under test (and, for the spanning α_max, its reported α).
fn j_nn_by_hand(n: usize, d: &[f64], clusters: &[Vec<usize>], alpha_over_pairs: bool, reported_alpha: &[f64]) -> f64 {
    let rank = |i: usize, j: usize| {
        1 + (0..n)
            .filter(|&k| k != i && (d[i * n + k] < d[i * n + j] || (d[i * n + k] == d[i * n + j] && k < j)))
            .count()
    };
    let nv = |i: usize, j: usize| (rank(i, j) + rank(j, i) - 2) as f64;
    let mut inner = 0.0;
    for g in clusters {
        if g.len() == 1 {
            inner += 2.0 * n as f64;
        }
        for a in g {
            for b in g {
                if a < b {
                    inner += nv(*a, *b);
                }
            }
        }
    }
    let alpha: Vec<f64> = if alpha_over_pairs {
        clusters
            .iter()
            .map(|g| {
                g.iter().flat_map(|&a| g.iter().filter(move |&&b| b != a).map(move |&b| nv(a, b))).fold(0.0, f64::max)
            })
            .collect()
    } else {
        reported_alpha.to_vec()
    };
    let c = clusters.len();
    if c < 2 {
        return inner;
    }
    let mut inter = 0.0;
    for i in 0..c {
        let mut best = (f64::INFINITY, f64::INFINITY, 0);
        for k in (0..c).filter(|&k| k != i) {
            for &a in &clusters[i] {
                for &b in &clusters[k] {
                    let key = (nv(a, b), d[a * n + b] + d[b * n + a], k);
                    if key.0 < best.0 || (key.0 == best.0 && key.1 < best.1) {
                        best = key;
                    }
                }
            }
        }
        let (g, ai, ak) = (best.0, alpha[i], alpha[best.2]);
        inter += if g > ai && g > ak {
            -((g - ai) + (g - ak))
        } else if g <= ai && g > ak {
            g + ai
        } else if g > ai && g <= ak {
            g + ak
        } else {
            g + ak + ai
        };
    }
    inner + inter
}

#[test]
fn j_nn_recomputed_independently() {
    let mut rng = SplitMix64::new(13);
    for trial in 0..40 {
        let n = 2 + rng.below(30);
        let d = if trial % 2 == 0 { random_symmetric(n, &mut rng) } else { random_points(n, &mut rng) };
        for opts in &ALL_OPTS {
            let c = nn_cluster(n, &d, opts);
            let pairs = opts.alpha_max == AlphaMax::AllPairs;
            let want = j_nn_by_hand(n, &d, &c.clusters, pairs, &c.alpha_max);
            assert_eq!(c.j_nn, want, "{opts:?}");
            assert_eq!(c.j_nn, c.l_ia + c.l_ir);
            if pairs {
                assert_eq!(j_nn(n, &d, &c.clusters), want);
            }
        }
        // The free function also scores arbitrary partitions (here: pairs).
        let parts: Vec<Vec<usize>> = (0..n).collect::<Vec<_>>().chunks(2).map(<[usize]>::to_vec).collect();
        assert_eq!(j_nn(n, &d, &parts), j_nn_by_hand(n, &d, &parts, true, &[]));
    }
}

#[test]
fn spanning_alpha_is_the_largest_building_connection() {
    // Independent check of α_max (spanning): rebuild each cluster's edges
    // from step 4 (least L, then distance, then index) and the merge log.
    let mut rng = SplitMix64::new(17);
    for _ in 0..30 {
        let n = 4 + rng.below(30);
        let d = random_points(n, &mut rng);
        let l = nn_value(n, &nn_coefficients(n, &d));
        for rule in [MergeRule::Both, MergeRule::Any] {
            let c = nn_cluster(n, &d, &NnOptions { merge_rule: rule, alpha_max: AlphaMax::Spanning });
            let mut edges: Vec<(usize, usize)> = (0..n)
                .map(|i| {
                    let j = (0..n)
                        .filter(|&j| j != i)
                        .min_by(|&a, &b| l[i * n + a].cmp(&l[i * n + b]).then(d[i * n + a].total_cmp(&d[i * n + b])))
                        .unwrap();
                    (i, j)
                })
                .collect();
            edges.extend(c.merges.iter().map(|m| m.edge));
            for (cl, &alpha) in c.clusters.iter().zip(&c.alpha_max) {
                let want =
                    edges.iter().filter(|(a, _)| cl.contains(a)).map(|&(a, b)| l[a * n + b]).max().unwrap() as f64;
                assert_eq!(alpha, want);
            }
        }
    }
}

#[test]
fn options_parse_and_serialise() {
    assert_eq!("any".parse::<MergeRule>().unwrap(), MergeRule::Any);
    assert_eq!("all-pairs".parse::<AlphaMax>().unwrap(), AlphaMax::AllPairs);
    assert!("either".parse::<MergeRule>().is_err());
    let o = NnOptions { merge_rule: MergeRule::Any, alpha_max: AlphaMax::AllPairs };
    let s = serde_json::to_string(&o).unwrap();
    assert_eq!(s, r#"{"merge_rule":"any","alpha_max":"all-pairs"}"#);
    assert_eq!(serde_json::from_str::<NnOptions>(&s).unwrap(), o);
}

#[test]
fn same_result_for_any_thread_count() {
    let mut rng = SplitMix64::new(23);
    let n = 300;
    let d = random_points(n, &mut rng);
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| (nn_coefficients(n, &d), nn_cluster(n, &d, &NnOptions::default())))
    };
    assert_eq!(run(1), run(3));
}
