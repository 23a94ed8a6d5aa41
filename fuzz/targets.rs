//! The bodies of the fuzz targets, one per parser: BVH, ASF, AMC, labels
//! CSV and motions.jsonl. Each takes arbitrary bytes and runs them as far
//! through the stages as they get (a clip that parses is mapped, analysed,
//! validated, key-framed and matched with itself); any error is an
//! answer, a panic is a bug.
//!
//! Shared by the cargo-fuzz targets in `fuzz_targets/` and by the stable
//! harness `tests/tests/fuzz.rs` (both include this file with `#[path]`),
//! so fuzz/ stays out of the workspace and `cargo build --workspace` needs
//! no nightly compiler.

use motion_model::{LevelSel, Motion};
use std::path::Path;
use std::sync::OnceLock;

/// A target: bytes in, a panic if something is wrong.
pub type Target = fn(&[u8]);

/// The targets by name (the names of `fuzz_targets/*.rs` and of the
/// corpus folders).
pub const TARGETS: [(&str, Target); 5] =
    [("bvh", bvh), ("asf", asf), ("amc", amc), ("labels", labels), ("motions_jsonl", motions_jsonl)];

pub fn bvh(data: &[u8]) {
    let path = Path::new("fuzz.bvh");
    if let Ok(clip) = mocap_parse::bvh::parse_bvh(data, path) {
        analyse(&clip, path);
    }
}

/// An ASF, then one frame of an AMC naming every bone at rest.
pub fn asf(data: &[u8]) {
    let Ok(asf) = mocap_parse::asf::parse_asf(data, Path::new("fuzz.asf")) else { return };
    let mut amc = String::from("1\nroot 0 0 0 0 0 0\n");
    for b in &asf.bones {
        if !b.dof.is_empty() {
            amc.push_str(&b.name);
            amc.push_str(&" 0".repeat(b.dof.len()));
            amc.push('\n');
        }
    }
    let path = Path::new("fuzz.amc");
    if let Ok(clip) = mocap_parse::asf::parse_amc(amc.as_bytes(), path, &asf, 120.0) {
        analyse(&clip, path);
    }
}

/// An AMC against a CMU-like skeleton that maps onto the canonical joints.
pub fn amc(data: &[u8]) {
    let path = Path::new("fuzz.amc");
    if let Ok(clip) = mocap_parse::asf::parse_amc(data, path, skeleton(), 120.0) {
        analyse(&clip, path);
    }
}

pub fn labels(data: &[u8]) {
    let _ = mocap_parse::labels::parse_labels(data, Path::new("labels.csv"));
}

pub fn motions_jsonl(data: &[u8]) {
    let _ = motion_model::io::for_each_jsonl_in(data, Path::new("motions.jsonl"), |_, m: Motion| {
        downstream(&m);
        Ok(())
    });
}

/// What mocap-parse does with a clip (every feature family), then the
/// later stages.
fn analyse(clip: &mocap_parse::Clip, path: &Path) {
    let fk = mocap_parse::forward_kinematics(clip);
    let Ok(map) = mocap_parse::mapping::resolve(&clip.skeleton, None, path) else { return };
    let every = mocap_parse::FeatureOptions::with(mocap_parse::Family::ALL.to_vec());
    let Ok(a) = mocap_parse::features::analyse_with(clip, &fk, &map, None, &every, path) else { return };
    downstream(&mocap_parse::features::to_motion(path, &clip.skeleton, &map, a));
}

/// A motion every stage accepts must key-frame, and match itself at a
/// finite distance, on every level.
fn downstream(m: &Motion) {
    if m.validate().is_err() {
        return;
    }
    let Ok(kf) = keyframe::extract(m, &keyframe::KeyframeParams::default()) else { return };
    for sel in LevelSel::ALL {
        for metric in elastic::Metric::ALL {
            let params = elastic::MatchParams { metric, ..Default::default() };
            let s = elastic::prepare(m, &kf, sel, &params);
            let d = elastic::distance(&s, &s, &params);
            assert!(d.is_finite() && d >= 0.0, "{sel} {metric}: self-distance {d}");
        }
    }
}

/// The AMC target's skeleton: CMU's bone names and layout, one dof set
/// per bone.
fn skeleton() -> &'static mocap_parse::Asf {
    static ASF: OnceLock<mocap_parse::Asf> = OnceLock::new();
    ASF.get_or_init(|| {
        // (bone, parent, direction, length)
        let bones: [(&str, &str, &str, f64); 22] = [
            ("lhipjoint", "root", "1 -1 0", 2.0),
            ("lfemur", "lhipjoint", "0 -1 0", 7.0),
            ("ltibia", "lfemur", "0 -1 0", 7.0),
            ("lfoot", "ltibia", "0 0 1", 2.0),
            ("rhipjoint", "root", "-1 -1 0", 2.0),
            ("rfemur", "rhipjoint", "0 -1 0", 7.0),
            ("rtibia", "rfemur", "0 -1 0", 7.0),
            ("rfoot", "rtibia", "0 0 1", 2.0),
            ("lowerback", "root", "0 1 0", 2.0),
            ("thorax", "lowerback", "0 1 0", 4.0),
            ("lowerneck", "thorax", "0 1 0", 1.5),
            ("head", "lowerneck", "0 1 0", 1.5),
            ("lclavicle", "thorax", "1 0.3 0", 2.0),
            ("lhumerus", "lclavicle", "1 0 0", 5.0),
            ("lradius", "lhumerus", "1 0 0", 4.0),
            ("lwrist", "lradius", "1 0 0", 1.0),
            ("rclavicle", "thorax", "-1 0.3 0", 2.0),
            ("rhumerus", "rclavicle", "-1 0 0", 5.0),
            ("rradius", "rhumerus", "-1 0 0", 4.0),
            ("rwrist", "rradius", "-1 0 0", 1.0),
            ("lfingers", "lwrist", "1 0 0", 0.5),
            ("rfingers", "rwrist", "-1 0 0", 0.5),
        ];
        let mut t = String::from(
            ":version 1.10\n:name fuzz\n:units\n  mass 1.0\n  length 0.45\n  angle deg\n:root\n  order TX TY TZ RX RY RZ\n  axis XYZ\n  position 0 0 0\n  orientation 0 0 0\n:bonedata\n",
        );
        for (i, (name, _, dir, len)) in bones.iter().enumerate() {
            t.push_str(&format!(
                "  begin\n    id {}\n    name {name}\n    direction {dir}\n    length {len}\n    axis 0 0 0 XYZ\n    dof rx ry rz\n  end\n",
                i + 1
            ));
        }
        t.push_str(":hierarchy\n  begin\n");
        for (name, parent, _, _) in bones {
            t.push_str(&format!("    {parent} {name}\n"));
        }
        t.push_str("  end\n");
        mocap_parse::asf::parse_asf(t.as_bytes(), Path::new("fuzz.asf")).expect("the fuzz skeleton parses")
    })
}
