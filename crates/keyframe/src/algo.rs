//! The two key-frame extractors of §4.2 / §6.1 on raw feature rows, and the
//! reconstruction error used to compare them.

use serde::{Deserialize, Serialize};

/// The decreasing function `f_d` of Eq. 3 that turns a weighted frame
/// distance into a similarity.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Similarity {
    /// `sim = 1/d`, `d = 0 ↦ +∞` — the paper's choice (§6.1: "the
    /// reciprocal of the weighted distance").
    #[default]
    Reciprocal,
    /// `sim = exp(−d)`: bounded in (0, 1], for users who want finite values
    /// in a trace. Any strictly decreasing `f_d` picks the same key-frames at
    /// the matching threshold `f_d(D)`; only the trace's numbers change.
    NegExp,
}

impl Similarity {
    /// `f_d(d)`.
    pub fn of_distance(self, d: f64) -> f64 {
        match self {
            Similarity::Reciprocal => {
                if d == 0.0 {
                    f64::INFINITY
                } else {
                    1.0 / d
                }
            }
            Similarity::NegExp => (-d).exp(),
        }
    }

    /// `f_d⁻¹(s)`: the distance whose similarity is `s`, or `None` when no
    /// distance has that similarity (`s ≤ 0`, or `s > 1` for `neg-exp`).
    pub fn distance_of(self, s: f64) -> Option<f64> {
        if s.is_nan() || s <= 0.0 {
            return None;
        }
        match self {
            Similarity::Reciprocal => Some(if s.is_infinite() { 0.0 } else { 1.0 / s }),
            Similarity::NegExp => (s <= 1.0).then(|| -s.ln()),
        }
    }
}

/// Euclidean distance between two rows (Eq. 3 inside `f_d`; the weights
/// `w_k` are already folded into the rows, see [`motion_model::body_rows`]).
pub fn distance(a: &[f64], b: &[f64]) -> f64 {
    debug_assert_eq!(a.len(), b.len());
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum::<f64>().sqrt()
}

/// The outcome of adaptive clustering-based extraction (§4.2, steps 1–6).
#[derive(Clone, Debug, PartialEq)]
pub struct Ace {
    /// First frame of each cluster, in the order the clusters were created —
    /// which is increasing frame order, so temporal order is kept.
    pub keyframes: Vec<usize>,
    /// Cluster (0-based, creation order) each frame was put into.
    pub cluster_of: Vec<usize>,
    /// Final centroids `F_ck` (Eq. 5), one per cluster.
    pub centroids: Vec<Vec<f64>>,
    /// Final cluster sizes.
    pub sizes: Vec<usize>,
    /// `Maxsim` of Eq. 4 per frame, against the centroids as they stood
    /// when the frame arrived; `None` for frame 0, which initialises δ₁.
    pub maxsim: Vec<Option<f64>>,
}

/// ACE with the paper's reciprocal similarity: a frame opens a new cluster
/// when `Maxsim < threshold` (a similarity, 1/distance units).
pub fn ace(rows: &[Vec<f64>], threshold: f64) -> Ace {
    ace_with(rows, Similarity::Reciprocal, threshold)
}

/// ACE exactly as §4.2 steps 1–6 with any `f_d`.
///
/// * Step 4 compares `F_i` with the centroid of EVERY existing cluster.
/// * `Maxsim` equal to the threshold is not "below" it: the frame joins.
/// * Equal similarities to several centroids: the earliest-created cluster
///   wins (the first maximum in creation order), so results never depend on
///   anything but the data.
/// * Step 6 updates only the receiving cluster, with the running mean of
///   Eq. 5; a new cluster's centroid is its first frame.
pub fn ace_with(rows: &[Vec<f64>], sim: Similarity, threshold: f64) -> Ace {
    let mut out = Ace { keyframes: vec![], cluster_of: vec![], centroids: vec![], sizes: vec![], maxsim: vec![] };
    let Some(first) = rows.first() else { return out };
    // Step 1.
    out.keyframes.push(0);
    out.cluster_of.push(0);
    out.centroids.push(first.clone());
    out.sizes.push(1);
    out.maxsim.push(None);
    for (i, f) in rows.iter().enumerate().skip(1) {
        // Steps 3–4: the closest centroid has the largest similarity, since
        // f_d decreases; comparing similarities keeps the threshold test
        // literally the paper's.
        let (mut best, mut best_sim) = (0usize, f64::NEG_INFINITY);
        for (k, c) in out.centroids.iter().enumerate() {
            let s = sim.of_distance(distance(f, c));
            if s > best_sim {
                best = k;
                best_sim = s;
            }
        }
        out.maxsim.push(Some(best_sim));
        if best_sim < threshold {
            // Step 5.
            out.keyframes.push(i);
            out.cluster_of.push(out.centroids.len());
            out.centroids.push(f.clone());
            out.sizes.push(1);
        } else {
            // Step 6, Eq. 5: F_ck = (n F'_ck + F_i) / (n + 1), evaluated as
            // F'_ck + (F_i − F'_ck)/(n + 1): the same value algebraically,
            // but a frame equal to the centroid leaves it bit-exact, where
            // the literal form drifts by an ulp and would make a constant
            // motion sprout clusters at threshold f_d(0).
            let n1 = (out.sizes[best] + 1) as f64;
            for (c, x) in out.centroids[best].iter_mut().zip(f) {
                *c += (x - *c) / n1;
            }
            out.sizes[best] += 1;
            out.cluster_of.push(best);
        }
    }
    out
}

/// The outcome of sequential comparison-based extraction (CE, §2.2 / §6.1).
#[derive(Clone, Debug, PartialEq)]
pub struct Ce {
    pub keyframes: Vec<usize>,
    /// Similarity of each frame to the most recent key-frame before it;
    /// `None` for frame 0.
    pub sim: Vec<Option<f64>>,
}

/// CE with the reciprocal similarity: frame `i` becomes a key-frame when
/// `sim(F_i, last key-frame) < threshold`.
pub fn ce(rows: &[Vec<f64>], threshold: f64) -> Vec<usize> {
    ce_with(rows, Similarity::Reciprocal, threshold).keyframes
}

/// CE with any `f_d`; equality with the threshold is not "below" (as in ACE).
/// No minimal interval between key-frames (the variant of ref. 21 in §2.2 is
/// not the paper's baseline).
pub fn ce_with(rows: &[Vec<f64>], sim: Similarity, threshold: f64) -> Ce {
    let mut out = Ce { keyframes: vec![], sim: vec![] };
    if rows.is_empty() {
        return out;
    }
    out.keyframes.push(0);
    out.sim.push(None);
    let mut last = 0usize;
    for (i, f) in rows.iter().enumerate().skip(1) {
        let s = sim.of_distance(distance(f, &rows[last]));
        out.sim.push(Some(s));
        if s < threshold {
            out.keyframes.push(i);
            last = i;
        }
    }
    out
}

/// RMS reconstruction error of `rows` from `keyframes`:
/// `sqrt(mean_i ‖F_i − F̂_i‖²)` where `F̂` interpolates linearly between
/// consecutive key-frames and holds the last key-frame to the end (frames
/// before the first key-frame hold the first). The per-frame error is the
/// Euclidean distance the extractors themselves use, so the figure is in the
/// threshold's units. 0 for empty input; key-frames must increase and lie
/// inside `rows`.
pub fn reconstruction_error(rows: &[Vec<f64>], keyframes: &[usize]) -> f64 {
    if rows.is_empty() || keyframes.is_empty() {
        return 0.0;
    }
    debug_assert!(keyframes.windows(2).all(|w| w[0] < w[1]));
    let mut sum = 0.0;
    let hold = |range: std::ops::Range<usize>, k: usize, sum: &mut f64| {
        for i in range {
            let d = distance(&rows[i], &rows[k]);
            *sum += d * d;
        }
    };
    hold(0..keyframes[0], keyframes[0], &mut sum);
    for w in keyframes.windows(2) {
        let (a, b) = (w[0], w[1]);
        let len = (b - a) as f64;
        for i in a + 1..b {
            let t = (i - a) as f64 / len;
            let e2: f64 = rows[i]
                .iter()
                .zip(&rows[a])
                .zip(&rows[b])
                .map(|((x, p), q)| {
                    let e = x - (p + t * (q - p));
                    e * e
                })
                .sum();
            sum += e2;
        }
    }
    let last = *keyframes.last().unwrap();
    hold(last + 1..rows.len(), last, &mut sum);
    (sum / rows.len() as f64).sqrt()
}

/// RMS coverage error of `rows` by `keyframes`, order-free:
/// `sqrt(mean_i min_k ‖F_i − F_k‖²)`, each frame represented by its nearest
/// key-frame pose. [`reconstruction_error`] asks "can the motion be
/// replayed from these key-frames in order?", which ACE's compact sets do
/// not try to answer; this asks "is every pose of the motion near a
/// key-frame?", which both extractors do. 0 for empty input.
pub fn coverage_error(rows: &[Vec<f64>], keyframes: &[usize]) -> f64 {
    if rows.is_empty() || keyframes.is_empty() {
        return 0.0;
    }
    let sum: f64 = rows
        .iter()
        .map(|r| keyframes.iter().map(|&k| distance(r, &rows[k])).fold(f64::INFINITY, f64::min).powi(2))
        .sum();
    (sum / rows.len() as f64).sqrt()
}

/// Median of the frame-to-frame distances `‖F_{i+1} − F_i‖` (0 for fewer
/// than two frames): the "typical step" relative thresholds are measured in.
pub fn median_step(rows: &[Vec<f64>]) -> f64 {
    median(&mut lagged_steps(rows, 1))
}

/// The distances `‖F_{i+k} − F_i‖` for every `i` (none when `k ≥ len`).
pub fn lagged_steps(rows: &[Vec<f64>], k: usize) -> Vec<f64> {
    (k..rows.len()).map(|i| distance(&rows[i], &rows[i - k])).collect()
}

/// Median (mean of the two middle values for an even count; 0 when empty).
pub(crate) fn median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn r1(xs: &[f64]) -> Vec<Vec<f64>> {
        xs.iter().map(|&x| vec![x]).collect()
    }

    #[test]
    fn ace_by_hand_1d() {
        // Threshold 1/1.5: a frame joins when its nearest centroid is within 1.5.
        // f0=0 → δ1 c=0
        // f1=1: d=1 → δ1, c=(0+1)/2=0.5
        // f2=2: d=1.5 → equal, joins δ1, c=(2·0.5+2)/3=1
        // f3=5: d=4 → δ2 c=5
        // f4=0: d(δ1)=1, d(δ2)=5 → δ1, c=(3·1+0)/4=0.75
        // f5=5.5: d(δ1)=4.75, d(δ2)=0.5 → δ2, c=5.25
        // f6=3: d(δ1)=2.25, d(δ2)=2.25 → tie; both > 1.5 → δ3 c=3
        // f7=2.1: d(δ1)=1.35, d(δ3)=0.9 → δ3, c=2.55
        let rows = r1(&[0.0, 1.0, 2.0, 5.0, 0.0, 5.5, 3.0, 2.1]);
        let a = ace(&rows, 1.0 / 1.5);
        assert_eq!(a.keyframes, vec![0, 3, 6]);
        assert_eq!(a.cluster_of, vec![0, 0, 0, 1, 0, 1, 2, 2]);
        assert_eq!(a.sizes, vec![4, 2, 2]);
        let want = [0.75, 5.25, 2.55];
        for (c, w) in a.centroids.iter().zip(want) {
            assert!((c[0] - w).abs() < 1e-9, "{c:?} vs {w}");
        }
        assert_eq!(a.maxsim[0], None);
        assert!((a.maxsim[2].unwrap() - 1.0 / 1.5).abs() < 1e-15);
        assert!((a.maxsim[7].unwrap() - 1.0 / 0.9).abs() < 1e-9);
    }

    #[test]
    fn ace_tie_goes_to_the_earliest_cluster() {
        // f2=1 is 1 away from both δ1 (0) and δ2 (2): joins δ1.
        let rows = r1(&[0.0, 2.0, 1.0]);
        let a = ace(&rows, 1.0 / 1.5);
        assert_eq!(a.cluster_of, vec![0, 1, 0]);
        assert!((a.centroids[0][0] - 0.5).abs() < 1e-12);
        assert_eq!(a.centroids[1], vec![2.0]);
    }

    #[test]
    fn ce_by_hand_1d() {
        // Threshold 1/1.5 → key-frame when farther than 1.5 from the last one.
        // last=0: 1 (d1), 2 (d2 → kf, last=2), 5 (d3 → kf), 0 (d5 → kf),
        // 5.5 (d5.5 → kf), 3 (d2.5 → kf), 2.1 (d0.9)
        let rows = r1(&[0.0, 1.0, 2.0, 5.0, 0.0, 5.5, 3.0, 2.1]);
        let c = ce_with(&rows, Similarity::Reciprocal, 1.0 / 1.5);
        assert_eq!(c.keyframes, vec![0, 2, 3, 4, 5, 6]);
        assert_eq!(ce(&rows, 1.0 / 1.5), c.keyframes);
        assert!((c.sim[7].unwrap() - 1.0 / 0.9).abs() < 1e-9);
        assert!((c.sim[1].unwrap() - 1.0).abs() < 1e-15);
    }

    #[test]
    fn ace_and_ce_by_hand_3d() {
        // Threshold: distance 2 (sim 0.5).
        // f0=(0,0,0) δ1.
        // f1=(1,0,0): d=1 → δ1, c=(0.5,0,0)
        // f2=(1,1,0): d=√(0.25+1)=1.118 → δ1, c=((1+1)/3,1/3,0)=(2/3,1/3,0)
        // f3=(3,1,1): d=√((7/3)²+(2/3)²+1)=√(49/9+4/9+9/9)=√(62/9)=2.625 → δ2
        // f4=(2,1,1): d(δ1)=√((4/3)²+(2/3)²+1)=√(29/9)=1.795,
        //            d(δ2)=1 → δ2, c=(2.5,1,1)
        // f5=(0,0,1): d(δ1)=√(4/9+1/9+1)=√(14/9)=1.247,
        //            d(δ2)=√(6.25+1)=2.69 → δ1,
        //            c=(3·(2/3,1/3,0)+(0,0,1))/4=(0.5,0.25,0.25)
        let rows = vec![
            vec![0.0, 0.0, 0.0],
            vec![1.0, 0.0, 0.0],
            vec![1.0, 1.0, 0.0],
            vec![3.0, 1.0, 1.0],
            vec![2.0, 1.0, 1.0],
            vec![0.0, 0.0, 1.0],
        ];
        let a = ace(&rows, 0.5);
        assert_eq!(a.keyframes, vec![0, 3]);
        assert_eq!(a.cluster_of, vec![0, 0, 0, 1, 1, 0]);
        let want = [[0.5, 0.25, 0.25], [2.5, 1.0, 1.0]];
        for (c, w) in a.centroids.iter().zip(want) {
            for (x, y) in c.iter().zip(w) {
                assert!((x - y).abs() < 1e-9, "{c:?} vs {w:?}");
            }
        }
        assert!((a.maxsim[3].unwrap() - 1.0 / (62.0f64 / 9.0).sqrt()).abs() < 1e-9);
        assert!((a.maxsim[5].unwrap() - 1.0 / (14.0f64 / 9.0).sqrt()).abs() < 1e-9);
        // CE, same threshold, last key-frame:
        // f1 d=1, f2 d=√2, f3 d=√11 → kf; f4 d=1; f5 d=√(9+1+0)=√10 → kf.
        assert_eq!(ce(&rows, 0.5), vec![0, 3, 5]);
    }

    #[test]
    fn similarity_functions_agree_on_keyframes() {
        let mut rng = motion_model::rng::SplitMix64::new(3);
        let rows: Vec<Vec<f64>> = (0..200)
            .map(|i| {
                let t = i as f64 * 0.2;
                vec![t.sin() + 0.1 * rng.normal(), (2.0 * t).cos(), 0.05 * rng.normal()]
            })
            .collect();
        for d in [0.1, 0.4, 0.9] {
            let a = ace_with(&rows, Similarity::Reciprocal, 1.0 / d);
            let b = ace_with(&rows, Similarity::NegExp, (-d).exp());
            assert_eq!(a.keyframes, b.keyframes, "D={d}");
            assert!(a.keyframes.len() > 1);
            let a = ce_with(&rows, Similarity::Reciprocal, 1.0 / d);
            let b = ce_with(&rows, Similarity::NegExp, (-d).exp());
            assert_eq!(a.keyframes, b.keyframes, "D={d}");
        }
        assert_eq!(Similarity::Reciprocal.distance_of(0.25), Some(4.0));
        assert_eq!(Similarity::Reciprocal.distance_of(f64::INFINITY), Some(0.0));
        assert_eq!(Similarity::NegExp.distance_of(2.0), None);
        assert_eq!(Similarity::Reciprocal.distance_of(0.0), None);
    }

    #[test]
    fn identical_frames_join_at_infinite_similarity() {
        // d = 0 ↦ sim = +∞, which is never below a threshold, not even +∞.
        let rows = vec![vec![1.0, 2.0]; 10];
        for t in [0.5, 1e300, f64::INFINITY] {
            assert_eq!(ace(&rows, t).keyframes, vec![0]);
            assert_eq!(ce(&rows, t), vec![0]);
        }
        // …but any movement is below +∞: every distinct frame is new.
        let rows = r1(&[0.0, 0.0, 1e-9, 1e-9, 0.0]);
        assert_eq!(ce(&rows, f64::INFINITY), vec![0, 2, 4]);
        assert_eq!(ace(&rows, f64::INFINITY).keyframes, vec![0, 2]);
    }

    #[test]
    fn reconstruction_error_by_hand() {
        // 1-D: 0, 1, 4, 4, 2 with key-frames 0, 2:
        // frame 1 interpolates 0→4 at t=1/2: 2, error 1; frames 3, 4 hold 4:
        // errors 0, 2. RMS = sqrt((0+1+0+0+4)/5) = 1.
        let rows = r1(&[0.0, 1.0, 4.0, 4.0, 2.0]);
        assert!((reconstruction_error(&rows, &[0, 2]) - 1.0).abs() < 1e-12);
        // Every frame a key-frame: exact.
        assert_eq!(reconstruction_error(&rows, &[0, 1, 2, 3, 4]), 0.0);
        // A straight line is reconstructed exactly from its ends.
        let line: Vec<Vec<f64>> = (0..7).map(|i| vec![i as f64, -2.0 * i as f64]).collect();
        assert!(reconstruction_error(&line, &[0, 6]) < 1e-12);
        // Holding frame 0: sqrt(mean of squared distances to frame 0).
        let want = ((1.0 + 16.0 + 16.0 + 4.0) / 5.0f64).sqrt();
        assert!((reconstruction_error(&rows, &[0]) - want).abs() < 1e-12);
    }

    #[test]
    fn coverage_error_by_hand() {
        // 0, 1, 4, 4, 2 covered by frames 0 and 2 (poses 0 and 4): nearest
        // distances 0, 1, 0, 0, 2 → sqrt(5/5) = 1.
        let rows = r1(&[0.0, 1.0, 4.0, 4.0, 2.0]);
        assert!((coverage_error(&rows, &[0, 2]) - 1.0).abs() < 1e-12);
        // Order does not matter, a repeated pose is covered once.
        let rows = r1(&[0.0, 3.0, 0.0, 3.0]);
        assert_eq!(coverage_error(&rows, &[0, 1]), 0.0);
        assert!(reconstruction_error(&rows, &[0, 1]) > 0.0);
    }

    #[test]
    fn median_step_by_hand() {
        assert_eq!(median_step(&r1(&[0.0, 1.0, 4.0, 4.0, 2.0])), 1.5); // steps 1,3,0,2
        assert_eq!(median_step(&r1(&[0.0, 1.0, 4.0])), 2.0);
        assert_eq!(median_step(&r1(&[7.0])), 0.0);
    }
}
