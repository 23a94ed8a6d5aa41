//! Level weights and the full-body feature vector (paper §4.2, Eq. 3 and
//! §4.3, Eq. 7).
//!
//! The paper gives "higher weights to joints at higher levels" (closer to
//! the root) "empirically" without numbers. Our default is linear in the
//! level: L1 1.0, L2 0.8, L3 0.6, L4 0.4, L5 0.2, so that the pelvis and
//! thighs, which move the most mass and decide the kind of locomotion, count
//! most, and the hands least. Key-framing and elastic matching share these
//! weights (Eq. 7: "set in the same way described in Section 4.2").
//!
//! Eq. 7 is `d = sqrt(Σ_k w_k (a_k − b_k)²)`; scaling every component by
//! `√w_k` once turns it into a plain Euclidean distance, which is what
//! [`body_rows`] returns.

use crate::canon::Level;
use crate::motion::Motion;
use serde::{Deserialize, Serialize};

/// The largest level or family weight the stages accept: with features of
/// at most [`crate::FEATURE_LIMIT`], every weighted f32 sum of squares stays
/// finite.
pub const MAX_WEIGHT: f64 = 1e6;

/// Weight of each level's features in a full-body frame distance.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct LevelWeights(pub [f64; 5]);

impl Default for LevelWeights {
    fn default() -> Self {
        LevelWeights([1.0, 0.8, 0.6, 0.4, 0.2])
    }
}

impl LevelWeights {
    pub fn get(&self, level: Level) -> f64 {
        self.0[level.index()]
    }

    /// Parses `w1,w2,w3,w4,w5` (five numbers 0 … [`MAX_WEIGHT`], not all
    /// zero).
    pub fn parse(s: &str) -> Result<Self, String> {
        let parts: Vec<&str> = s.split(',').map(str::trim).collect();
        if parts.len() != 5 {
            return Err(format!("level weights need 5 comma-separated numbers, got '{s}'"));
        }
        let mut w = [0.0f64; 5];
        for (slot, p) in w.iter_mut().zip(&parts) {
            *slot = p.parse().map_err(|_| format!("level weight '{p}' is not a number"))?;
        }
        let w = LevelWeights(w);
        w.check()?;
        Ok(w)
    }

    /// Weights 0 … [`MAX_WEIGHT`] and not all zero: what every stage
    /// accepts, from the command line, a params file or a record.
    pub fn check(&self) -> Result<(), String> {
        let bad = |w: &f64| !(w.is_finite() && (0.0..=MAX_WEIGHT).contains(w));
        if self.0.iter().any(bad) || self.0.iter().all(|&w| w == 0.0) {
            return Err(format!("level weights must be 0 … {MAX_WEIGHT:e} and not all zero, got {:?}", self.0));
        }
        Ok(())
    }
}

/// Full-body feature rows of `motion` at `frames` (all frames if `None`):
/// each level's vector scaled by `√w_level`, concatenated L1…L5, so that the
/// Euclidean distance between two rows is Eq. 7 with level weights.
pub fn body_rows(motion: &Motion, weights: &LevelWeights, frames: Option<&[usize]>) -> Vec<Vec<f64>> {
    let all: Vec<usize>;
    let frames = match frames {
        Some(f) => f,
        None => {
            all = (0..motion.frames).collect();
            &all
        }
    };
    let scale: Vec<f64> = Level::ALL.iter().map(|&l| weights.get(l).sqrt()).collect();
    frames
        .iter()
        .map(|&f| {
            let mut row = Vec::new();
            for l in Level::ALL {
                let s = scale[l.index()];
                row.extend(motion.level(l)[f].iter().map(|v| v * s));
            }
            row
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::BTreeMap;

    /// One bound for the command line and for records: above
    /// MAX_WEIGHT the weighted sums of squares can overflow.
    #[test]
    fn level_weights_are_bounded_both_ways() {
        assert_eq!(LevelWeights::parse("1, 0.5,0,0,1e6").unwrap().0, [1.0, 0.5, 0.0, 0.0, 1e6]);
        for bad in ["1e7,1,1,1,1", "-1,1,1,1,1", "nan,1,1,1,1", "inf,1,1,1,1", "0,0,0,0,0"] {
            let err = LevelWeights::parse(bad).unwrap_err();
            assert!(err.contains("level weights must be 0 … 1e6"), "{bad}: {err}");
        }
        assert!(LevelWeights([1.7e308, 1.0, 1.0, 1.0, 1.0]).check().is_err());
        assert!(LevelWeights([0.0, 0.0, 0.0, 0.0, 2.0]).check().is_ok());
    }

    #[test]
    fn body_distance_is_eq7_with_level_weights() {
        let mut features = BTreeMap::new();
        for l in Level::ALL {
            let k = l.number() as f64;
            features.insert(l, vec![vec![0.0, 0.0], vec![k, 2.0 * k]]);
        }
        let m = Motion {
            id: "m".into(),
            label: None,
            fps: 30.0,
            frames: 2,
            features,
            source: None,
            meta: BTreeMap::new(),
            ..Default::default()
        };
        let w = LevelWeights::default();
        let rows = body_rows(&m, &w, None);
        assert_eq!(rows[0].len(), 10);
        let d2: f64 = rows[0].iter().zip(&rows[1]).map(|(a, b)| (a - b).powi(2)).sum();
        let want: f64 = Level::ALL.iter().map(|&l| w.get(l) * 5.0 * (l.number() as f64).powi(2)).sum();
        assert!((d2 - want).abs() < 1e-12, "{d2} vs {want}");
        assert_eq!(body_rows(&m, &w, Some(&[1])).len(), 1);
        assert!(LevelWeights::parse("1,1,1,1").is_err());
        assert_eq!(LevelWeights::parse("1, 2,3,4,5").unwrap().get(Level::L2), 2.0);
    }
}
