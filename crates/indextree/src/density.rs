//! Density scaling of the ranking distance (our addition; the paper ranks by
//! the elastic distance itself, `--paper` or `--density 0` keeps that).
//!
//! Some library motions sit in dense neighbourhoods and come near the top
//! of many queries' lists whatever the query shows ("hubs"), others sit
//! alone and are never found. Dividing each library motion's distance by
//! `σ^¼`, `σ` being its distance to its k-th nearest other library motion
//! (k = [`DEFAULT_DENSITY_K`]), ranks a motion by how near the query comes
//! compared with its usual neighbours. This is local scaling
//! (Zelnik-Manor and Perona 2004) with the query's own factor dropped, as
//! it is the same for every motion of one ranking, and a milder exponent
//! than its ½. It needs no labels: the radii come from the body distances
//! the build computes anyway (the neighbour lists), and a query costs one
//! division per measured motion.
//!
//! Measured leave-one-out (docs/retrieval.md): bandai-namco-1 brute-force
//! mAP 0.761 → 0.783, hdm05-train 0.971 → 0.986, the synthetic library
//! 0.873 → 0.890; it lifts every other matrix tried as well (the paper's
//! configuration, DTW, the peer), and the gain is flat for k from 5 to 30
//! at the exponent ¼, which is why neither was tuned further.
//!
//! A leave-one-out query must not count in the radii of the motions it is
//! compared with: when the excluded motion is among a motion's k nearest,
//! that motion's radius is its (k+1)-th distance instead, so each stored
//! radius pair is `[d_k, d_(k+1)]`.

use serde::{Deserialize, Serialize};

/// Default k of the radius: the 9th nearest other motion, so that the
/// default neighbour lists (G = 10) also give the 10th for leave-one-out.
pub const DEFAULT_DENSITY_K: usize = 9;

/// The exponent of the radius (docs/retrieval.md: ¼ gains on every data
/// set at every k tried; ½, full local scaling, loses on two of three at
/// small k).
pub const DENSITY_EXPONENT: f64 = 0.25;

/// The radii of an index's motions (`index.json`'s `density`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Density {
    /// The radius is the distance to the k-th nearest other motion.
    pub k: usize,
    /// Distances to a motion are divided by its radius to this power.
    pub exponent: f64,
    /// Per motion, `[d_k, d_(k+1)]`: its distances to its k-th and
    /// (k+1)-th nearest other motion on the body.
    pub radius: Vec<[f64; 2]>,
}

impl Density {
    /// The radii from neighbour lists with distances, nearest first (each
    /// motion's own, before reverse links), for `k` asked. `k` is lowered
    /// so that every list holds k + 1 entries; `None` when that leaves no
    /// k ≥ 1 (`k` 0, or libraries of fewer than three motions).
    pub fn from_lists(lists: &[Vec<(usize, f64)>], k: usize) -> Option<Density> {
        let shortest = lists.iter().map(Vec::len).min()?;
        let k = k.min(shortest.saturating_sub(1));
        if k == 0 {
            return None;
        }
        let mut radius: Vec<[f64; 2]> = lists.iter().map(|l| [l[k - 1].1, l[k].1]).collect();
        // A motion with no admissible match to its k-th neighbour (an
        // infinite distance) is neither boosted nor buried: it gets the
        // largest finite radius (JSON has no infinity either).
        let widest = radius.iter().flatten().copied().filter(|r| r.is_finite()).reduce(f64::max).unwrap_or(1.0);
        for r in radius.iter_mut().flatten().filter(|r| !r.is_finite()) {
            *r = widest;
        }
        for pair in &mut radius {
            pair[1] = pair[1].max(pair[0]);
        }
        Some(Density { k, exponent: DENSITY_EXPONENT, radius })
    }

    /// The divisor of distances to motion `m`: its radius to the power
    /// [`Density::exponent`], the (k+1)-th distance when `exclude` is among
    /// its k nearest (`near`, its neighbour list, nearest first). A radius
    /// of 0 (k exact copies) is floored so the division stays finite.
    pub fn divisor(&self, m: usize, near: &[usize], exclude: Option<usize>) -> f64 {
        let [rk, next] = self.radius[m];
        let excluded = exclude.is_some_and(|x| near.iter().take(self.k).any(|&j| j == x));
        let r = if excluded { next } else { rk };
        r.max(RADIUS_FLOOR).powf(self.exponent)
    }

    /// Invariants a query relies on: one radius pair per motion, finite,
    /// non-negative and in order.
    pub fn check(&self, n: usize) -> Result<(), String> {
        if self.radius.len() != n {
            return Err(format!("density: {} radii for {n} motions", self.radius.len()));
        }
        // Above 1 a radius's power leaves the f64 range (a floored radius
        // to the power 1e308 is 0, and 0 / 0 a NaN that breaks the ranking);
        // the builder writes ¼, and docs/retrieval.md measured up to 1.
        if self.k == 0 || !(0.0..=1.0).contains(&self.exponent) {
            return Err(format!("density: k {} and exponent {} (k ≥ 1, 0 ≤ exponent ≤ 1)", self.k, self.exponent));
        }
        match self.radius.iter().position(|&[a, b]| !(a.is_finite() && a >= 0.0 && b >= a && b.is_finite())) {
            Some(i) => Err(format!("density: the radii of motion {i} are not finite, non-negative and in order")),
            None => Ok(()),
        }
    }
}

/// Radii below this count as this (the body distances are of order 0.1–10).
const RADIUS_FLOOR: f64 = 1e-12;

#[cfg(test)]
mod tests {
    use super::*;

    fn lists() -> Vec<Vec<(usize, f64)>> {
        // Four motions on a line at 0, 1, 3, 7: each one's others, nearest first.
        let x = [0.0f64, 1.0, 3.0, 7.0];
        (0..4)
            .map(|i| {
                let mut l: Vec<(usize, f64)> = (0..4).filter(|&j| j != i).map(|j| (j, (x[i] - x[j]).abs())).collect();
                l.sort_by(|a, b| a.1.total_cmp(&b.1));
                l
            })
            .collect()
    }

    #[test]
    fn radii_are_the_kth_and_next_distances() {
        let d = Density::from_lists(&lists(), 1).unwrap();
        assert_eq!(d.radius, vec![[1.0, 3.0], [1.0, 2.0], [2.0, 3.0], [4.0, 6.0]]);
        d.check(4).unwrap();
        // k is lowered so that k + 1 neighbours exist.
        assert_eq!(Density::from_lists(&lists(), 9).unwrap().k, 2);
        assert_eq!(Density::from_lists(&lists(), 0), None);
        assert_eq!(Density::from_lists(&lists()[..1].iter().map(|l| l[..1].to_vec()).collect::<Vec<_>>(), 3), None);
    }

    #[test]
    fn an_excluded_query_among_the_k_nearest_moves_the_radius_on() {
        let d = Density::from_lists(&lists(), 1).unwrap();
        let near = |m: usize| lists()[m].iter().map(|p| p.0).collect::<Vec<_>>();
        // Motion 0's nearest is motion 1: without it, its radius is 3.
        assert_eq!(d.divisor(0, &near(0), None), 1.0);
        assert_eq!(d.divisor(0, &near(0), Some(1)), 3f64.powf(0.25));
        // Motion 2 is not among motion 0's k = 1 nearest: no change.
        assert_eq!(d.divisor(0, &near(0), Some(2)), 1.0);
        let zero = Density { k: 1, exponent: 0.25, radius: vec![[0.0, 0.0]] };
        assert!(zero.divisor(0, &[], None) > 0.0);
    }

    #[test]
    fn infinite_distances_get_the_widest_finite_radius() {
        // Motion 3's second nearest unreachable: the widest finite radius
        // (4, its own first) stands in, and the pair stays in order.
        let mut l = lists();
        l[3][1].1 = f64::INFINITY;
        let d = Density::from_lists(&l, 1).unwrap();
        assert_eq!(d.radius[3], [4.0, 4.0]);
        d.check(4).unwrap();
        // Both unreachable: the widest finite radius of the others (3).
        l[3][0].1 = f64::INFINITY;
        let d = Density::from_lists(&l, 1).unwrap();
        assert_eq!(d.radius[3], [3.0, 3.0]);
        d.check(4).unwrap();
    }

    #[test]
    fn bad_radii_are_refused() {
        let bad = Density { k: 1, exponent: 0.25, radius: vec![[2.0, 1.0]] };
        assert!(bad.check(1).is_err());
        assert!(bad.check(2).is_err());
        let nan = Density { k: 1, exponent: 0.25, radius: vec![[f64::NAN, 1.0]] };
        assert!(nan.check(1).is_err());
    }
}
