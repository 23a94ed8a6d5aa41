//! Early abandoning never changes a ranking: `rank` (bounded by the k-th
//! best so far) against sorting every full distance, over random
//! libraries with repeated members (ties), every metric, both
//! normalisations, several k, with and without a left-out member; and the
//! same lists from rows computed in batches (`Batch`, `matrix`).

use elastic::{distance, matrix, rank, Batch, MatchParams, Metric, Seq};
use motion_model::rng::SplitMix64;

/// `size` random sequences of 1 to `max_len` frames in 1 to 12 dimensions,
/// a quarter of them exact repeats of others: equal distances, which a
/// ranking must order by index.
fn random_library(rng: &mut SplitMix64, size: usize, max_len: usize) -> Vec<Seq> {
    let dim = 1 + rng.below(12);
    let mut lib: Vec<Seq> = (0..size)
        .map(|_| {
            let len = 1 + rng.below(max_len);
            let rows: Vec<Vec<f64>> = (0..len).map(|_| (0..dim).map(|_| rng.normal()).collect()).collect();
            Seq::from_rows(&rows)
        })
        .collect();
    for _ in 0..size / 4 {
        let (i, j) = (rng.below(size), rng.below(size));
        lib[j] = lib[i].clone();
    }
    lib
}

#[test]
fn rank_equals_brute_force_over_random_libraries() {
    let mut rng = SplitMix64::new(77);
    let mut queries = 0;
    for lib_case in 0..12 {
        let size = 2 + rng.below(28);
        let lib = random_library(&mut rng, size, 25);
        for metric in Metric::ALL {
            for normalise in [false, true] {
                let p = MatchParams { metric, normalise, ..MatchParams::default() };
                for q in 0..size {
                    let query = &lib[q];
                    for skip in [None, Some(q)] {
                        let mut all: Vec<(usize, f64)> =
                            (0..size).filter(|&j| Some(j) != skip).map(|j| (j, distance(query, &lib[j], &p))).collect();
                        all.sort_by(|x, y| x.1.total_cmp(&y.1).then(x.0.cmp(&y.0)));
                        for k in [1, 2, 5, size] {
                            let want: Vec<_> = all.iter().copied().take(k).collect();
                            assert_eq!(
                                rank(query, &lib, &p, k, skip),
                                want,
                                "library {lib_case} {metric} query {q} k {k}"
                            );
                        }
                        queries += 1;
                    }
                }
            }
        }
    }
    assert!(queries > 500);
}

/// A ranking read off batched rows (one query against the packed library,
/// or a row of `matrix`) is the ranking of the per-pair distances and
/// `rank`'s, ties included, on random libraries of short and long members.
#[test]
fn batched_rows_rank_as_early_abandoning_does() {
    let mut rng = SplitMix64::new(78);
    for lib_case in 0..8 {
        let size = 2 + rng.below(40);
        let lib = random_library(&mut rng, size, if lib_case % 2 == 0 { 25 } else { 120 });
        for normalise in [false, true] {
            let p = MatchParams { metric: Metric::Elastic, normalise, ..MatchParams::default() };
            let batch = Batch::new(&lib, &p);
            let full = matrix(&lib, 0..size, &p, None);
            for q in 0..size {
                let mut row = vec![0.0; size];
                batch.row(&lib[q], 0..0, &mut row);
                let per_pair: Vec<f64> = lib.iter().map(|s| distance(&lib[q], s, &p)).collect();
                assert_eq!(row, per_pair, "library {lib_case} query {q}");
                assert_eq!(&full[q * size..(q + 1) * size], &per_pair[..], "library {lib_case} query {q}");
                let mut all: Vec<(usize, f64)> = (0..size).filter(|&j| j != q).map(|j| (j, row[j])).collect();
                all.sort_by(|x, y| x.1.total_cmp(&y.1).then(x.0.cmp(&y.0)));
                for k in [1, 3, size] {
                    let want: Vec<_> = all.iter().copied().take(k).collect();
                    assert_eq!(rank(&lib[q], &lib, &p, k, Some(q)), want, "library {lib_case} query {q} k {k}");
                }
            }
        }
    }
}
