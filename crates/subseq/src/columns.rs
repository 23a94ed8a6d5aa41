//! Which feature columns a search compares, and how: read from a motion's
//! `feature_spec` (`motion_model::family`), so the rule holds for any
//! family a library was parsed with.
//!
//! Every column of a family says one of four things ([`role`]):
//!
//! | family | L1 | L2–L5 |
//! |---|---|---|
//! | `position` | motion (root velocity, yaw rate) | pose (joint positions) |
//! | `rotation` | motion (root velocity, yaw rate), pose (pelvis tilt, the last 2) | pose (joint rotations) |
//! | `direction` | pose (pelvis up axis) | pose (bone directions) |
//! | `world` | pose | pose |
//! | `velocity` | motion | motion |
//! | `trajectory` | path (root displacement) | — |
//! | `shape` | — | shape (positions about the clip's mean, over its amplitude) |
//! | `support` | motion (the lower foot's speed over a stride; a local average, so a window needs nothing made again) | — |
//! | any other | motion | motion |
//!
//! * A **clip query** compares every selected column, as the whole-clip
//!   distance does. Two families describe a motion relative to the whole
//!   clip, and inside a long take each window is a clip of its own
//!   ([`crate::Series::window`]):
//!   * the `trajectory` path, the root's displacement since the motion's
//!     first frame in that frame's heading, starts again at each window:
//!     translated to 0 and turned by the heading change since the take's
//!     first frame — the integral of the smoothed yaw rate of the
//!     `position` family (trapezoid rule, [`heading`]), or of `rotation`'s
//!     (unsmoothed) when the library has no `position`;
//!   * the `shape` columns are made again from the `position` family's
//!     joint positions as mocap-parse makes them for a clip
//!     (`mocap_parse::features::position::shape_scale`): each column about
//!     its mean over the window's rows, all over their RMS amplitude.
//! * A **sketch** (a few static poses) compares only the **pose** columns:
//!   velocities, yaw rates, displacements, and the amplitude of a handful of
//!   poses a second apart mean nothing.

use motion_model::family::FeatureSpec;
use motion_model::{FamilySel, Level, LevelWeights, Motion};

/// What one feature column says.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Role {
    /// A property of one frame's posture.
    Pose,
    /// A rate of change: velocity, yaw rate.
    Motion,
    /// The root's displacement since the motion's first frame.
    Path,
    /// Joint positions about the motion's mean, over its RMS amplitude.
    Shape,
}

/// The role of column `col` (counted within the family's columns of
/// `level`) of family `family` (module docs).
pub fn role(family: &str, level: Level, col: usize) -> Role {
    match (family, level) {
        ("trajectory", _) => Role::Path,
        ("shape", _) => Role::Shape,
        ("position", Level::L1) | ("velocity", _) => Role::Motion,
        ("rotation", Level::L1) if col < 4 => Role::Motion,
        ("position" | "rotation" | "direction" | "world", _) => Role::Pose,
        _ => Role::Motion,
    }
}

/// What a search compares.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Purpose {
    /// A captured clip: every selected column, the path and the shape
    /// made again for each window.
    Clip,
    /// Key poses: the pose columns only.
    Poses,
}

/// The columns of a search's rows: each taken from one level's column,
/// scaled by `√(level weight × family weight)` (so the squared Euclidean
/// row distance is Eq. 7 with the families' weights); columns of weight 0
/// are left out.
#[derive(Clone, Debug, PartialEq)]
pub struct Layout {
    cols: Vec<(Level, usize, f64)>,
    /// Row column of the path's x (z is the next one), when compared.
    pub path: Option<usize>,
    /// The L1 column of the yaw rate the path's heading integrates.
    yaw: Option<usize>,
    /// The shape columns, when compared.
    pub shape: Option<ShapeLayout>,
}

/// Where a layout's shape columns come from: every L2–L5 column of the
/// `position` family (all of them enter the amplitude), and for each shape
/// column of the row, the position column it is made from and its scale.
#[derive(Clone, Debug, PartialEq)]
pub struct ShapeLayout {
    pub(crate) positions: Vec<(Level, usize)>,
    /// (row column, index into `positions`, scale).
    pub(crate) cols: Vec<(usize, usize, f64)>,
}

impl Layout {
    /// The layout of `spec`'s columns that `families` selects (all when
    /// empty), weighted by `weights`, for `purpose`.
    ///
    /// # Errors
    /// A family the spec lacks, a path without a heading to turn it by, or
    /// nothing left to compare.
    pub fn new(
        spec: &FeatureSpec,
        families: &FamilySel,
        weights: &LevelWeights,
        purpose: Purpose,
    ) -> Result<Layout, String> {
        let chosen = families.columns(spec)?;
        let positions: Vec<(Level, usize)> = Level::ALL[1..]
            .iter()
            .flat_map(|&l| spec.range("position", l).into_iter().flatten().map(move |c| (l, c)))
            .collect();
        let mut cols = Vec::new();
        let (mut path, mut shape) = (None, Vec::new());
        for l in Level::ALL {
            for (range, s) in &chosen[l.index()] {
                let scale = s * weights.get(l).sqrt();
                for c in range.clone() {
                    let (name, within) = family_at(spec, l, c);
                    let r = role(name, l, within);
                    if scale == 0.0 || (purpose == Purpose::Poses && r != Role::Pose) {
                        continue;
                    }
                    if r == Role::Path && within == 0 {
                        path = Some(cols.len());
                    }
                    if r == Role::Shape {
                        let from = spec.range("position", l).map(|p| (l, p.start + within));
                        let k = from.and_then(|f| positions.iter().position(|&q| q == f)).ok_or_else(|| {
                            format!(
                                "the shape family is made again for each window from the position family, and the \
                                 features hold {spec}: leave it out (--families)"
                            )
                        })?;
                        shape.push((cols.len(), k, scale));
                    }
                    cols.push((l, c, scale));
                }
            }
        }
        if cols.is_empty() {
            return Err(match purpose {
                Purpose::Poses => format!("the features {spec} hold no pose columns with a non-zero weight"),
                Purpose::Clip => "every selected column has weight 0".into(),
            });
        }
        let yaw = match path {
            None => None,
            Some(_) => Some(yaw_column(spec).ok_or_else(|| {
                format!(
                    "the trajectory family needs the heading of 'position' or 'rotation' to start again at each \
                     window, and the features hold {spec}: leave it out (--families)"
                )
            })?),
        };
        let shape = (!shape.is_empty()).then_some(ShapeLayout { positions, cols: shape });
        Ok(Layout { cols, path, yaw, shape })
    }

    /// The layout of a library's own motions: every column, `weights`.
    ///
    /// # Errors
    /// As [`Layout::new`].
    pub fn of(m: &Motion, weights: &LevelWeights, purpose: Purpose) -> Result<Layout, String> {
        Layout::new(&m.spec(), &FamilySel::default(), weights, purpose)
    }

    /// Values per row.
    pub fn dim(&self) -> usize {
        self.cols.len()
    }

    /// Row `f` of `m` in this layout, appended to `out`.
    pub(crate) fn push_row(&self, m: &Motion, f: usize, out: &mut Vec<f32>) {
        out.extend(self.cols.iter().map(|&(l, c, s)| (m.level(l)[f][c] * s) as f32));
    }

    /// The heading of every frame of `m` relative to its first frame, when
    /// the layout compares the path.
    pub(crate) fn heading(&self, m: &Motion) -> Option<Vec<f64>> {
        self.yaw.map(|c| heading(&m.level(Level::L1).iter().map(|r| r[c]).collect::<Vec<_>>(), m.fps))
    }
}

/// The L1 column of the yaw rate a path is turned by (module docs).
fn yaw_column(spec: &FeatureSpec) -> Option<usize> {
    ["position", "rotation"].iter().find_map(|f| spec.range(f, Level::L1).map(|r| r.start + 3))
}

/// The L1 columns of a motion's path x (z is the next) and of the yaw rate
/// that turns it, when it has both.
pub fn path_columns(spec: &FeatureSpec) -> Option<(usize, usize)> {
    Some((spec.range("trajectory", Level::L1)?.start, yaw_column(spec)?))
}

/// The family holding column `c` of `level`, and the column's index
/// within that family's columns.
fn family_at(spec: &FeatureSpec, level: Level, c: usize) -> (&str, usize) {
    let mut start = 0;
    for f in &spec.families {
        let d = f.dims[level.index()];
        if c < start + d {
            return (&f.name, c - start);
        }
        start += d;
    }
    unreachable!("FamilySel::columns only gives columns of the spec")
}

/// `ψ(f) − ψ(0)` from a yaw rate (rad/s) sampled at `fps`, by the
/// trapezoid rule. For the central differences mocap-parse writes, the
/// error is a fraction of one frame's turn.
pub fn heading(yaw_rate: &[f64], fps: f64) -> Vec<f64> {
    let mut out = Vec::with_capacity(yaw_rate.len());
    let mut h = 0.0;
    for (f, w) in yaw_rate.iter().enumerate() {
        if f > 0 {
            h += 0.5 * (yaw_rate[f - 1] + w) / fps;
        }
        out.push(h);
    }
    out
}

/// `(x, z)` turned about up by `-angle`: a ground vector given in a frame
/// re-expressed in the frame turned `angle` further (mocap-parse's
/// `from_rotation_y(−ψ)`).
#[inline]
pub fn turn(x: f64, z: f64, angle: f64) -> (f64, f64) {
    let (s, c) = angle.sin_cos();
    (c * x - s * z, s * x + c * z)
}

#[cfg(test)]
mod tests {
    use super::*;
    use motion_model::family::FamilySpec;

    fn spec(names: &[(&str, [usize; 5])]) -> FeatureSpec {
        FeatureSpec {
            families: names.iter().map(|(n, d)| FamilySpec::new(n, *d)).collect(),
            settings: Default::default(),
        }
    }

    const POS: [usize; 5] = [4, 9, 15, 15, 6];

    #[test]
    fn a_sketch_compares_the_pose_columns_only() {
        let s = spec(&[("position", POS), ("trajectory", [2, 0, 0, 0, 0])]);
        let w = LevelWeights([1.0; 5]);
        let clip = Layout::new(&s, &FamilySel::default(), &w, Purpose::Clip).unwrap();
        assert_eq!((clip.dim(), clip.path, clip.yaw), (51, Some(4), Some(3)));
        let poses = Layout::new(&s, &FamilySel::default(), &w, Purpose::Poses).unwrap();
        assert_eq!((poses.dim(), poses.path), (45, None));
        assert!(poses.cols.iter().all(|c| c.0 != Level::L1));
        // The paper's family keeps the pelvis tilt of L1.
        let rot = spec(&[("rotation", [6, 9, 15, 15, 6])]);
        let p = Layout::new(&rot, &FamilySel::default(), &w, Purpose::Poses).unwrap();
        assert_eq!(&p.cols[..2], &[(Level::L1, 4, 1.0), (Level::L1, 5, 1.0)]);
        let v = spec(&[("velocity", POS)]);
        assert!(Layout::new(&v, &FamilySel::default(), &w, Purpose::Poses).unwrap_err().contains("no pose"));
    }

    #[test]
    fn weights_scale_and_zero_weights_drop_columns() {
        let s = spec(&[("position", POS), ("velocity", POS)]);
        let sel: FamilySel = "velocity:0.25,position".parse().unwrap();
        let l = Layout::new(&s, &sel, &LevelWeights([0.0, 4.0, 1.0, 1.0, 1.0]), Purpose::Clip).unwrap();
        // No L1; L2 of velocity first (columns 9..18, √0.25 · √4), then position's.
        assert_eq!(l.dim(), 2 * 45);
        assert_eq!(l.cols[0], (Level::L2, 9, 1.0));
        assert_eq!(l.cols[9], (Level::L2, 0, 2.0));
        assert_eq!(l.path, None);
    }

    #[test]
    fn a_path_needs_a_heading() {
        let s = spec(&[("direction", [3, 9, 15, 15, 6]), ("trajectory", [2, 0, 0, 0, 0])]);
        let e = Layout::new(&s, &FamilySel::default(), &LevelWeights([1.0; 5]), Purpose::Clip).unwrap_err();
        assert!(e.contains("--families"), "{e}");
        let ok = Layout::new(&s, &"direction".parse().unwrap(), &LevelWeights([1.0; 5]), Purpose::Clip);
        assert_eq!(ok.unwrap().path, None);
    }

    #[test]
    fn heading_integrates_central_differences_of_a_steady_turn_exactly() {
        // ψ = 0.3 t at 10 fps: central differences are 0.3 inside, and the
        // one-sided ends too; the trapezoid sum is exact for a linear ψ.
        let h = heading(&[0.3; 11], 10.0);
        assert!(h.iter().enumerate().all(|(f, v)| (v - 0.03 * f as f64).abs() < 1e-12), "{h:?}");
        let (x, z) = turn(0.0, 1.0, std::f64::consts::FRAC_PI_2);
        assert!((x + 1.0).abs() < 1e-12 && z.abs() < 1e-12, "{x} {z}");
    }
}
