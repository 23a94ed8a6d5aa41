//! Forward kinematics over the common clip model, dispatch on the file
//! extension, and the FK positions CSV of docs/formats.md.
//!
//! A clip is already the paper's motion description (Liu et al. 2003, §3,
//! Eq. 1): root translation, root orientation and each joint's rotation
//! relative to its parent, per frame. FK turns it into world positions and
//! orientations, from which the canonical joints' rotations are composed
//! (parent⁻¹ · child world orientation) and positions can be checked.
//!
//! FK follows the convention of [`crate::skeleton`]:
//! `world_rot[j] = world_rot[p] · local_rot[j]`,
//! `world_pos[j] = world_pos[p] + world_rot[p] · local_trans[j]`, the root
//! taking its local transform as world transform. Positions are in the
//! file's own units and axes.

use crate::error::ParseError;
use crate::skeleton::Clip;
use glam::{DQuat, DVec3};
use std::io::Write;
use std::path::Path;

/// World transforms of every joint in every frame, `frames × joints`,
/// row-major by frame.
#[derive(Clone, Debug, PartialEq)]
pub struct Fk {
    pub joints: usize,
    pub world_pos: Vec<DVec3>,
    pub world_rot: Vec<DQuat>,
}

impl Fk {
    pub fn frames(&self) -> usize {
        self.world_pos.len().checked_div(self.joints).unwrap_or(0)
    }
    pub fn pos(&self, frame: usize, joint: usize) -> DVec3 {
        self.world_pos[frame * self.joints + joint]
    }
    pub fn rot(&self, frame: usize, joint: usize) -> DQuat {
        self.world_rot[frame * self.joints + joint]
    }
}

/// World position and orientation of every joint per frame.
pub fn forward_kinematics(clip: &Clip) -> Fk {
    let nj = clip.n_joints();
    let n = clip.frames * nj;
    let mut world_pos = Vec::with_capacity(n);
    let mut world_rot = Vec::with_capacity(n);
    // Parent index, or `usize::MAX` for a root; checked against the joint
    // once here so the per-frame loop indexes without Option matching.
    let parents: Vec<usize> = clip.skeleton.joints.iter().map(|j| j.parent.unwrap_or(usize::MAX)).collect();
    assert!(parents.iter().enumerate().all(|(j, &p)| p == usize::MAX || p < j), "parents come before children");
    let mut rot = vec![DQuat::IDENTITY; nj];
    let mut pos = vec![DVec3::ZERO; nj];
    let frames = clip.local_rot.chunks_exact(nj.max(1)).zip(clip.local_trans.chunks_exact(nj.max(1)));
    for (lrs, lts) in frames.take(if nj == 0 { 0 } else { clip.frames }) {
        for (j, &p) in parents.iter().enumerate() {
            let (lr, lt) = (lrs[j], lts[j]);
            (rot[j], pos[j]) = if p == usize::MAX {
                (lr.normalize(), lt)
            } else {
                // Parents come first, so theirs are already in this frame.
                let (pr, pp) = (rot[p], pos[p]);
                ((pr * lr).normalize(), pp + pr * lt)
            };
        }
        world_rot.extend_from_slice(&rot);
        world_pos.extend_from_slice(&pos);
    }
    Fk { joints: nj, world_pos, world_rot }
}

/// Reads a BVH or AMC file, chosen by extension (case-insensitive; `-` is
/// stdin, read as AMC when `asf` is given, else as BVH). AMC needs its ASF:
/// `asf` if given, else [`crate::asf::find_asf`]; its frame rate is `fps`,
/// default 120 (AMC files carry none). For BVH `fps`, when given, overrides
/// the file's frame time.
pub fn read_clip(path: &Path, asf: Option<&Path>, fps: Option<f64>) -> Result<Clip, ParseError> {
    if let Some(f) = fps {
        if !motion_model::FPS_RANGE.contains(&f) {
            let (lo, hi) = (motion_model::FPS_RANGE.start(), motion_model::FPS_RANGE.end());
            return Err(ParseError::invalid(path, format!("--fps must lie in {lo} … {hi}, got {f}")));
        }
    }
    if is_amc(path, asf) {
        let asf_path = match asf {
            Some(a) => a.to_path_buf(),
            None => crate::asf::find_asf(path).ok_or_else(|| {
                ParseError::invalid(
                    path,
                    "no ASF skeleton found beside this AMC (tried <subject>.asf, HDM_<actor>.asf and a single .asf in the folder); give one with --asf",
                )
            })?,
        };
        let asf = crate::asf::read_asf(&asf_path)?;
        return crate::asf::read_amc(path, &asf, fps.unwrap_or(crate::asf::AMC_DEFAULT_FPS));
    }
    if !(motion_model::io::is_stdio(path) || extension(path) == "bvh") {
        return Err(ParseError::invalid(path, "unknown file type: expected .bvh or .amc"));
    }
    let mut clip = crate::bvh::read_bvh(path)?;
    if let Some(f) = fps {
        clip.fps = f;
    }
    Ok(clip)
}

fn extension(path: &Path) -> String {
    path.extension().map(|e| e.to_string_lossy().to_ascii_lowercase()).unwrap_or_default()
}

/// True when [`read_clip`] reads `path` as AMC: by its extension, or stdin
/// with an ASF given.
pub fn is_amc(path: &Path, asf: Option<&Path>) -> bool {
    if motion_model::io::is_stdio(path) {
        asf.is_some()
    } else {
        extension(path) == "amc"
    }
}

/// True for the extensions [`read_clip`] reads (`.bvh`, `.amc`, any case).
pub fn is_mocap_file(path: &Path) -> bool {
    matches!(extension(path).as_str(), "bvh" | "amc")
}

/// Writes the FK positions CSV of docs/formats.md: header `frame,joint,x,y,z`,
/// then one row per frame and joint in skeleton order, 0-based frame, the
/// source joint name, world coordinates in the file's units. Numbers use
/// `motion_model::matrix::fmt_f64` (shortest round-trip, so exact and
/// byte-identical for equal values), with `-0` written as `0`.
pub fn write_positions_csv(clip: &Clip, fk: &Fk, out: impl Write) -> std::io::Result<()> {
    let mut w = csv::Writer::from_writer(out);
    w.write_record(["frame", "joint", "x", "y", "z"])?;
    let fmt = |v: f64| motion_model::matrix::fmt_f64(v + 0.0);
    for f in 0..fk.frames() {
        for (j, joint) in clip.skeleton.joints.iter().enumerate() {
            let p = fk.pos(f, j);
            w.write_record([f.to_string(), joint.name.clone(), fmt(p.x), fmt(p.y), fmt(p.z)])?;
        }
    }
    w.flush()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::skeleton::{Joint, Skeleton};
    use motion_model::ExitCode;

    fn chain() -> Clip {
        let j = |name: &str, parent, offset| Joint { name: name.into(), parent, offset, end_site: false };
        let skeleton = Skeleton {
            joints: vec![j("a", None, DVec3::ZERO), j("b", Some(0), DVec3::X), j("c,d", Some(1), DVec3::Y * 2.0)],
        };
        let q = DQuat::from_rotation_z(std::f64::consts::FRAC_PI_2);
        Clip {
            skeleton,
            fps: 10.0,
            frames: 1,
            local_rot: vec![q, q, DQuat::IDENTITY],
            local_trans: vec![DVec3::new(5.0, 0.0, 0.0), DVec3::X, DVec3::Y * 2.0],
        }
    }

    #[test]
    fn fk_composes_parent_first() {
        let fk = forward_kinematics(&chain());
        // a at (5,0,0) turned 90° about z; b = a + Rz90·x = (5,1,0), turned
        // 180°; c = b + Rz180·(0,2,0) = (5,-1,0).
        assert!((fk.pos(0, 1) - DVec3::new(5.0, 1.0, 0.0)).length() < 1e-12);
        assert!((fk.pos(0, 2) - DVec3::new(5.0, -1.0, 0.0)).length() < 1e-12);
        assert!(fk.rot(0, 2).abs_diff_eq(DQuat::from_rotation_z(std::f64::consts::PI), 1e-12));
    }

    #[test]
    fn positions_csv_shape() {
        let clip = chain();
        let fk = forward_kinematics(&clip);
        let mut buf = Vec::new();
        write_positions_csv(&clip, &fk, &mut buf).unwrap();
        let text = String::from_utf8(buf).unwrap();
        let lines: Vec<_> = text.lines().collect();
        assert_eq!(lines[0], "frame,joint,x,y,z");
        assert_eq!(lines[1], "0,a,5,0,0");
        // Names with commas are quoted; numbers are shortest round-trip.
        let rest = lines[3].strip_prefix("0,\"c,d\",").expect(lines[3]);
        let v: Vec<f64> = rest.split(',').map(|x| x.parse().unwrap()).collect();
        assert!((v[0] - 5.0).abs() < 1e-12 && (v[1] + 1.0).abs() < 1e-12 && v[2] == 0.0, "{rest}");
        assert_eq!(lines.len(), 4);
    }

    #[test]
    fn read_clip_rejects_unknown_extension_and_bad_fps() {
        let e = read_clip(Path::new("x.c3d"), None, None).unwrap_err();
        assert_eq!(e.exit_code(), 2);
        assert!(e.to_string().contains("x.c3d"));
        assert!(read_clip(Path::new("x.bvh"), None, Some(0.0)).is_err());
        assert!(is_mocap_file(Path::new("A.AMC")) && !is_mocap_file(Path::new("a.asf")));
    }
}
