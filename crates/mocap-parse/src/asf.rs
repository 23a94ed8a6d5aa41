//! Acclaim ASF (skeleton) and AMC (motion) reader.
//!
//! ## ASF
//!
//! Sections `:version`, `:name`, `:units`, `:documentation`, `:root`,
//! `:bonedata`, `:hierarchy`; anything else is skipped. The file is read as
//! bytes, so comment lines (`#`) and documentation need not be UTF-8; CRLF
//! and LF both work, and a UTF-8 byte-order mark at the start of an ASF or
//! AMC file is skipped; keywords and axis letters are case-insensitive.
//!
//! * `:units`: `angle deg|rad` is read, never assumed, and applies to the
//!   ASF's `axis` and `orientation` values (and to AMC values unless the
//!   AMC says `:DEGREES`/`:RADIANS` itself). A missing `angle` line means
//!   degrees, the Acclaim default. Any other angle unit, or a `length` that
//!   is not a positive number, is an error. `mass` is ignored.
//! * Lengths: **coordinates stay in the file's own unit.** Bone `length`s and
//!   AMC root translations are both in that unit (CMU convention: the
//!   `length 0.45` line says that one file unit is 1/0.45 inch, so
//!   `value / 0.45 × 0.0254` is metres; HDM05 writes the same line). The
//!   multiplier is kept in [`Asf::length_unit`] for whoever wants metres;
//!   nothing in this crate scales by it, because features are later divided
//!   by a body size measured in the same unit.
//! * `:root`: `order` (`TX TY TZ RX RY RZ` in any order and case), `axis`
//!   (the order of `orientation`), `position`, `orientation`.
//! * Bones: `name`, `direction` (normalised, so a bone is exactly `length`
//!   long), `length`, `axis ax ay az ORDER` (the bone's local frame `C`),
//!   `dof` (any subset of `rx ry rz`, possibly none: such a bone never
//!   appears in AMC frames), `limits` (ignored, parentheses may continue
//!   over several lines). Translation/length dofs (`tx ty tz l`) on bones
//!   are rejected as unsupported.
//!
//! ## Forward kinematics and the clip model
//!
//! The Acclaim convention: with `C` built from `axis` and `M` from the AMC
//! dof values, a bone's local transform is `L = C · M · C⁻¹`, its world
//! rotation `W = W_parent · L`, and its end `start + W · (direction ·
//! length)`. Euler rotations in ASF/AMC apply in the order *listed*, first
//! listed first (innermost): `axis … XYZ` and `dof rx ry rz` both give
//! `Rz · Ry · Rx` (column vectors), as in the CMU viewer. (BVH is the
//! opposite: first listed outermost — see [`crate::bvh`].)
//!
//! In the [`Clip`] model a bone becomes a joint at the bone's *start* (the
//! end of its parent bone) with `local_rot = L` and `local_trans = offset =
//! parent's direction · length` (zero for bones on the root); every leaf
//! bone also gets a tip joint `<bone>_End`. The root joint is named `root`;
//! its translation is the AMC `TX TY TZ` (components the `order` lacks keep
//! `:root position`), its rotation `C_root · M · C_root⁻¹` with `C_root` from
//! `orientation` in the root `axis` order.
//!
//! ## AMC
//!
//! Optional comment lines, `:FULLY-SPECIFIED`, `:DEGREES`/`:RADIANS`, then
//! frames: a line holding the frame number, then one line per bone with dof
//! (`name v1 v2 …`, values in the bone's `dof` order; root in `order`).
//! Frame numbers must count up by one; every bone with dof must appear once
//! per frame. AMC files carry no frame rate: the caller passes it
//! ([`AMC_DEFAULT_FPS`] = 120 in the binary). Upper-case `.AMC` is the same
//! format.

use crate::bvh::{is_blank, mul_axis_rad, scan_number};
use crate::error::{quoted, ParseError};
use crate::skeleton::{Clip, Joint, Skeleton};
use glam::{DQuat, DVec3};
use motion_model::clipped;
use std::borrow::Cow;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// Frame rate assumed for AMC files when none is given (CMU and HDM05 both
/// record at 120 Hz).
pub const AMC_DEFAULT_FPS: f64 = 120.0;

/// A degree of freedom of the root (`order`) or of a bone (`dof`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Dof {
    Tx,
    Ty,
    Tz,
    Rx,
    Ry,
    Rz,
}

impl Dof {
    fn parse(tok: &[u8]) -> Option<Dof> {
        Some(match tok.to_ascii_lowercase().as_slice() {
            b"tx" => Dof::Tx,
            b"ty" => Dof::Ty,
            b"tz" => Dof::Tz,
            b"rx" => Dof::Rx,
            b"ry" => Dof::Ry,
            b"rz" => Dof::Rz,
            _ => return None,
        })
    }
    fn axis(self) -> usize {
        match self {
            Dof::Tx | Dof::Rx => 0,
            Dof::Ty | Dof::Ry => 1,
            Dof::Tz | Dof::Rz => 2,
        }
    }
    fn is_rotation(self) -> bool {
        matches!(self, Dof::Rx | Dof::Ry | Dof::Rz)
    }
}

/// One ASF bone.
#[derive(Clone, Debug, PartialEq)]
pub struct AsfBone {
    pub name: String,
    /// Unit direction of the bone in the rest pose, world axes.
    pub direction: DVec3,
    /// In the file's length unit.
    pub length: f64,
    /// The local frame `C` from `axis`.
    pub axis: DQuat,
    pub dof: Vec<Dof>,
    /// Parent bone index; `None` means the root.
    pub parent: Option<usize>,
    /// Child bones in `:hierarchy` order.
    pub children: Vec<usize>,
    /// 1-based line of the bone's `begin`.
    pub line: usize,
}

/// A parsed ASF skeleton.
#[derive(Clone, Debug, PartialEq)]
pub struct Asf {
    pub path: PathBuf,
    pub name: Option<String>,
    /// The `:units length` multiplier (see the module docs; not applied).
    pub length_unit: f64,
    /// True when `:units angle` is `deg` (or absent).
    pub degrees: bool,
    pub root_order: Vec<Dof>,
    pub root_position: DVec3,
    /// `C_root` from `orientation` in the root `axis` order.
    pub root_axis: DQuat,
    pub bones: Vec<AsfBone>,
    /// Bones attached to the root, in `:hierarchy` order.
    pub root_children: Vec<usize>,
}

impl Asf {
    pub fn bone_index(&self, name: &str) -> Option<usize> {
        self.bones.iter().position(|b| b.name == name)
    }

    /// Metres per file unit under the CMU reading of `:units length`
    /// (`value / length` is inches): 0.0254 / 0.45 ≈ 0.0564 for CMU and
    /// HDM05. Informational; nothing in the crate scales by it.
    pub fn metres_per_unit(&self) -> f64 {
        0.0254 / self.length_unit
    }
}

/// Lines of a byte buffer with their 1-based numbers, `\r` stripped.
fn lines(text: &[u8]) -> impl Iterator<Item = (usize, &[u8])> {
    let body = text.strip_suffix(b"\n").unwrap_or(text);
    body.split(|&b| b == b'\n').enumerate().map(|(i, l)| (i + 1, l.strip_suffix(b"\r").unwrap_or(l)))
}

fn tokens(line: &[u8]) -> impl Iterator<Item = &[u8]> {
    line.split(|b| b.is_ascii_whitespace()).filter(|t| !t.is_empty())
}

fn s(tok: &[u8]) -> String {
    String::from_utf8_lossy(tok).into_owned()
}

fn number(path: &Path, line: usize, tok: Option<&[u8]>, what: &str) -> Result<f64, ParseError> {
    match tok {
        None => Err(ParseError::syntax(path, line, format!("expected {what}, found the end of the line"))),
        Some(t) => scan_number(t, 0)
            .map(|(v, _)| v)
            .map_err(|f| ParseError::syntax(path, line, format!("expected {what}, found {f}"))),
    }
}

fn vec3(path: &Path, line: usize, toks: &mut dyn Iterator<Item = &[u8]>, what: &str) -> Result<DVec3, ParseError> {
    let x = number(path, line, toks.next(), what)?;
    let y = number(path, line, toks.next(), what)?;
    let z = number(path, line, toks.next(), what)?;
    Ok(DVec3::new(x, y, z))
}

fn axis_quat(axis: usize, rad: f64) -> DQuat {
    let (s, c) = (rad * 0.5).sin_cos();
    match axis {
        0 => DQuat::from_xyzw(s, 0.0, 0.0, c),
        1 => DQuat::from_xyzw(0.0, s, 0.0, c),
        _ => DQuat::from_xyzw(0.0, 0.0, s, c),
    }
}

/// Parses an Euler order like `XYZ` (any case) into axis indices.
fn euler_order(path: &Path, line: usize, tok: Option<&[u8]>) -> Result<[usize; 3], ParseError> {
    let bad = || {
        ParseError::syntax(
            path,
            line,
            format!("expected an axis order like XYZ, found '{}'", quoted(tok.unwrap_or(b""))),
        )
    };
    let t = tok.ok_or_else(bad)?;
    if t.len() != 3 {
        return Err(bad());
    }
    let mut o = [0usize; 3];
    for (k, c) in t.iter().enumerate() {
        o[k] = match c.to_ascii_lowercase() {
            b'x' => 0,
            b'y' => 1,
            b'z' => 2,
            _ => return Err(bad()),
        };
    }
    if o[0] == o[1] || o[1] == o[2] || o[0] == o[2] {
        return Err(bad());
    }
    Ok(o)
}

/// Rotation from Euler angles `a` (radians, indexed by axis) applied in
/// `order`, first listed first.
fn euler_first_innermost(a: DVec3, order: [usize; 3]) -> DQuat {
    axis_quat(order[2], a[order[2]]) * axis_quat(order[1], a[order[1]]) * axis_quat(order[0], a[order[0]])
}

/// Reads an ASF skeleton file.
pub fn read_asf(path: &Path) -> Result<Asf, ParseError> {
    let bytes = crate::error::read_input(path)?;
    parse_asf(&bytes, path)
}

#[derive(PartialEq, Clone, Copy)]
enum Section {
    None,
    Units,
    Root,
    Bones,
    Hierarchy,
    Skip,
}

struct RawBone {
    name: Option<String>,
    direction: Option<DVec3>,
    length: Option<f64>,
    axis: Option<(DVec3, [usize; 3])>,
    dof: Vec<Dof>,
    line: usize,
}

/// A `:hierarchy` line: its number, the parent and the children named.
type HierLine = (usize, Vec<u8>, Vec<Vec<u8>>);

/// What the line-by-line pass over an ASF collects, section by section,
/// before the bones are checked and linked.
struct AsfText<'a> {
    path: &'a Path,
    section: Section,
    name: Option<String>,
    length_unit: f64,
    degrees: Option<bool>,
    root_line: Option<usize>,
    root_order: Vec<Dof>,
    root_axis_order: [usize; 3],
    root_position: DVec3,
    root_orientation: DVec3,
    raw: Vec<RawBone>,
    in_bone: bool,
    hier: Vec<HierLine>,
    hier_line: Option<usize>,
    in_hier: bool,
    last_line: usize,
}

/// Parses ASF text; `path` names the file in errors.
pub fn parse_asf(text: &[u8], path: &Path) -> Result<Asf, ParseError> {
    let mut t = AsfText::new(path);
    for (ln, line) in lines(motion_model::io::without_bom(text)) {
        t.line(ln, line)?;
    }
    t.finish()
}

impl<'a> AsfText<'a> {
    fn new(path: &'a Path) -> Self {
        AsfText {
            path,
            section: Section::None,
            name: None,
            length_unit: 1.0,
            degrees: None,
            root_line: None,
            root_order: Vec::new(),
            root_axis_order: [0, 1, 2],
            root_position: DVec3::ZERO,
            root_orientation: DVec3::ZERO,
            raw: Vec::new(),
            in_bone: false,
            hier: Vec::new(),
            hier_line: None,
            in_hier: false,
            last_line: 0,
        }
    }

    fn err(&self, line: usize, msg: String) -> ParseError {
        ParseError::syntax(self.path, line, msg)
    }

    /// One line, given to the section it belongs to.
    fn line(&mut self, ln: usize, line: &[u8]) -> Result<(), ParseError> {
        self.last_line = ln;
        let trimmed = line.trim_ascii();
        if trimmed.is_empty() || trimmed.starts_with(b"#") {
            return Ok(());
        }
        let mut toks = tokens(trimmed);
        let first = toks.next().expect("non-empty line");
        if first.starts_with(b":") {
            return self.keyword(ln, first, toks);
        }
        let key = first.to_ascii_lowercase();
        match self.section {
            Section::None => {
                Err(self.err(ln, format!("'{}' before any ASF section (not an ASF file?)", quoted(first))))
            }
            Section::Skip => Ok(()),
            Section::Units => self.units_field(ln, first, &key, toks),
            Section::Root => self.root_field(ln, first, &key, toks),
            Section::Bones => self.bone_field(ln, first, &key, toks),
            Section::Hierarchy => self.hierarchy_line(ln, first, &key, toks),
        }
    }

    /// A `:section` keyword line.
    fn keyword<'t>(
        &mut self,
        ln: usize,
        first: &[u8],
        mut toks: impl Iterator<Item = &'t [u8]>,
    ) -> Result<(), ParseError> {
        if self.in_bone {
            return Err(self.err(ln, "section keyword inside a bone's begin … end".into()));
        }
        let kw = first.to_ascii_lowercase();
        self.section = match kw.as_slice() {
            b":units" => Section::Units,
            b":root" => {
                self.root_line = Some(ln);
                Section::Root
            }
            b":bonedata" => Section::Bones,
            b":hierarchy" => {
                self.hier_line = Some(ln);
                Section::Hierarchy
            }
            b":name" => {
                self.name = toks.next().map(s);
                Section::Skip
            }
            _ => Section::Skip,
        };
        Ok(())
    }

    /// A `:units` line: `mass`, `length`, `angle`.
    fn units_field<'t>(
        &mut self,
        ln: usize,
        first: &[u8],
        key: &[u8],
        mut toks: impl Iterator<Item = &'t [u8]>,
    ) -> Result<(), ParseError> {
        match key {
            b"mass" => {}
            b"length" => {
                let v = number(self.path, ln, toks.next(), "the length unit")?;
                if v <= 0.0 {
                    return Err(self.err(ln, format!("bad units: length must be positive, found {v}")));
                }
                self.length_unit = v;
            }
            b"angle" => {
                let u = toks.next().unwrap_or(b"").to_ascii_lowercase();
                self.degrees = Some(match u.as_slice() {
                    b"deg" | b"degree" | b"degrees" => true,
                    b"rad" | b"radian" | b"radians" => false,
                    _ => {
                        return Err(self.err(ln, format!("bad units: angle must be deg or rad, found '{}'", quoted(&u))))
                    }
                });
            }
            _ => return Err(self.err(ln, format!("bad units: unknown unit '{}'", quoted(first)))),
        }
        Ok(())
    }

    /// A `:root` line: `order`, `axis`, `position`, `orientation`.
    fn root_field<'t>(
        &mut self,
        ln: usize,
        first: &[u8],
        key: &[u8],
        mut toks: impl Iterator<Item = &'t [u8]>,
    ) -> Result<(), ParseError> {
        let path = self.path;
        match key {
            b"order" => {
                self.root_order.clear();
                for t in toks {
                    let d = Dof::parse(t)
                        .ok_or_else(|| self.err(ln, format!("unknown root order channel '{}'", quoted(t))))?;
                    if self.root_order.contains(&d) {
                        return Err(self.err(ln, format!("root order lists '{}' twice", quoted(t))));
                    }
                    self.root_order.push(d);
                }
            }
            b"axis" => self.root_axis_order = euler_order(path, ln, toks.next())?,
            b"position" => self.root_position = vec3(path, ln, &mut toks, "a root position number")?,
            b"orientation" => self.root_orientation = vec3(path, ln, &mut toks, "a root orientation number")?,
            _ => return Err(self.err(ln, format!("unknown :root field '{}'", quoted(first)))),
        }
        Ok(())
    }

    /// A `:bonedata` line: `begin`, a bone's field, or its `end`.
    fn bone_field<'t>(
        &mut self,
        ln: usize,
        first: &[u8],
        key: &[u8],
        mut toks: impl Iterator<Item = &'t [u8]>,
    ) -> Result<(), ParseError> {
        if !self.in_bone {
            if key == b"begin" {
                self.in_bone = true;
                self.raw.push(RawBone {
                    name: None,
                    direction: None,
                    length: None,
                    axis: None,
                    dof: Vec::new(),
                    line: ln,
                });
                return Ok(());
            }
            return Err(self.err(ln, format!("expected 'begin' in :bonedata, found '{}'", quoted(first))));
        }
        let path = self.path;
        let err = |line: usize, msg: String| ParseError::syntax(path, line, msg);
        let b = self.raw.last_mut().expect("in a bone");
        match key {
            b"end" => self.in_bone = false,
            b"name" => b.name = Some(s(toks.next().ok_or_else(|| err(ln, "bone without a name".into()))?)),
            b"direction" => b.direction = Some(vec3(path, ln, &mut toks, "a direction number")?),
            b"length" => {
                let v = number(path, ln, toks.next(), "the bone length")?;
                if v < 0.0 {
                    return Err(err(ln, format!("negative bone length {v}")));
                }
                b.length = Some(v);
            }
            b"axis" => {
                let a = vec3(path, ln, &mut toks, "an axis angle")?;
                let o = euler_order(path, ln, toks.next())?;
                b.axis = Some((a, o));
            }
            b"dof" => {
                for t in toks {
                    match Dof::parse(t) {
                        Some(d) if d.is_rotation() && !b.dof.contains(&d) => b.dof.push(d),
                        Some(d) if d.is_rotation() => return Err(err(ln, format!("dof '{}' listed twice", quoted(t)))),
                        _ => {
                            return Err(err(
                                ln,
                                format!("unsupported dof '{}': only rx, ry, rz are supported on bones", quoted(t)),
                            ))
                        }
                    }
                }
            }
            _ => {} // id, limits and their continuation lines, bodymass, cofmass, …
        }
        Ok(())
    }

    /// A `:hierarchy` line: `begin`, `parent child…`, or `end`.
    fn hierarchy_line<'t>(
        &mut self,
        ln: usize,
        first: &[u8],
        key: &[u8],
        toks: impl Iterator<Item = &'t [u8]>,
    ) -> Result<(), ParseError> {
        if !self.in_hier {
            if key == b"begin" {
                self.in_hier = true;
                return Ok(());
            }
            return Err(self.err(ln, format!("expected 'begin' in :hierarchy, found '{}'", quoted(first))));
        }
        if key == b"end" {
            self.in_hier = false;
            return Ok(());
        }
        self.hier.push((ln, first.to_vec(), toks.map(<[u8]>::to_vec).collect()));
        Ok(())
    }

    /// The skeleton, once every line is read: bones checked, linked and
    /// connected to the root.
    fn finish(self) -> Result<Asf, ParseError> {
        let last_line = self.last_line;
        if self.in_bone {
            return Err(self.err(last_line, "file ends inside a bone's begin … end".into()));
        }
        if self.root_line.is_none() {
            return Err(self.err(last_line.max(1), "ASF without a :root section".into()));
        }
        let degrees = self.degrees.unwrap_or(true);
        let to_rad = |v: DVec3| if degrees { v * (std::f64::consts::PI / 180.0) } else { v };
        let path = self.path;
        let err = |line: usize, msg: String| ParseError::syntax(path, line, msg);
        let (mut bones, index) = resolve_bones(self.raw, to_rad, path)?;
        let Some(hl) = self.hier_line else {
            return Err(err(last_line.max(1), "ASF without a :hierarchy section".into()));
        };
        if self.in_hier {
            return Err(err(last_line, "file ends inside :hierarchy begin … end".into()));
        }
        let root_children = link_hierarchy(&self.hier, &index, &mut bones, hl, path)?;
        check_connected(&bones, &root_children, path)?;
        let mut root_order = self.root_order;
        if root_order.is_empty() {
            root_order = vec![Dof::Tx, Dof::Ty, Dof::Tz, Dof::Rx, Dof::Ry, Dof::Rz];
        }
        Ok(Asf {
            path: path.to_path_buf(),
            name: self.name,
            length_unit: self.length_unit,
            degrees,
            root_order,
            root_position: self.root_position,
            root_axis: euler_first_innermost(to_rad(self.root_orientation), self.root_axis_order),
            bones,
            root_children,
        })
    }
}

/// The bones as read, checked (a name, a direction, a length, unique
/// names), their axis frames built; and each name's index.
fn resolve_bones(
    raw: Vec<RawBone>,
    to_rad: impl Fn(DVec3) -> DVec3,
    path: &Path,
) -> Result<(Vec<AsfBone>, HashMap<String, usize>), ParseError> {
    let err = |line: usize, msg: String| ParseError::syntax(path, line, msg);
    let mut bones = Vec::with_capacity(raw.len());
    let mut index: HashMap<String, usize> = HashMap::new();
    for r in raw {
        let line = r.line;
        let name = r.name.ok_or_else(|| err(line, "bone without a name".into()))?;
        if name == "root" {
            return Err(err(line, "a bone may not be called 'root'".into()));
        }
        let dir = r.direction.ok_or_else(|| err(line, format!("bone '{}' has no direction", clipped(&name))))?;
        let length = r.length.ok_or_else(|| err(line, format!("bone '{}' has no length", clipped(&name))))?;
        let (a, o) = r.axis.unwrap_or((DVec3::ZERO, [0, 1, 2]));
        let direction = if dir.length() > 0.0 { dir.normalize() } else { DVec3::ZERO };
        if index.insert(name.clone(), bones.len()).is_some() {
            return Err(err(line, format!("a second bone named '{}'", clipped(&name))));
        }
        bones.push(AsfBone {
            name,
            direction,
            length,
            axis: euler_first_innermost(to_rad(a), o),
            dof: r.dof,
            parent: None,
            children: Vec::new(),
            line,
        });
    }
    Ok((bones, index))
}

/// Sets every bone's parent and children from the `:hierarchy` lines
/// (`hl` is the section's line); returns the bones attached to the root.
fn link_hierarchy(
    hier: &[HierLine],
    index: &HashMap<String, usize>,
    bones: &mut [AsfBone],
    hl: usize,
    path: &Path,
) -> Result<Vec<usize>, ParseError> {
    let err = |line: usize, msg: String| ParseError::syntax(path, line, msg);
    let mut root_children = Vec::new();
    let mut has_parent = vec![false; bones.len()];
    let mut root_seen = false;
    for (ln, parent, children) in hier {
        let p = if parent.as_slice() == b"root" {
            root_seen = true;
            None
        } else {
            Some(
                *index
                    .get(&s(parent))
                    .ok_or_else(|| err(*ln, format!("unknown bone '{}' in :hierarchy", quoted(parent))))?,
            )
        };
        for c in children {
            let ci =
                *index.get(&s(c)).ok_or_else(|| err(*ln, format!("unknown bone '{}' in :hierarchy", quoted(c))))?;
            if has_parent[ci] {
                return Err(err(*ln, format!("bone '{}' has two parents in :hierarchy", quoted(c))));
            }
            has_parent[ci] = true;
            bones[ci].parent = p;
            match p {
                None => root_children.push(ci),
                Some(p) => bones[p].children.push(ci),
            }
        }
    }
    if !root_seen {
        return Err(err(hl, "ASF without the root: :hierarchy attaches no bone to 'root'".into()));
    }
    Ok(root_children)
}

/// Every bone must hang off the root (no orphans, no cycles).
fn check_connected(bones: &[AsfBone], root_children: &[usize], path: &Path) -> Result<(), ParseError> {
    let mut reached = vec![false; bones.len()];
    let mut stack = root_children.to_vec();
    while let Some(b) = stack.pop() {
        if !reached[b] {
            reached[b] = true;
            stack.extend(bones[b].children.iter().copied());
        }
    }
    match reached.iter().position(|r| !r) {
        Some(b) => Err(ParseError::syntax(
            path,
            bones[b].line,
            format!("bone '{}' is not connected to the root in :hierarchy", clipped(&bones[b].name)),
        )),
        None => Ok(()),
    }
}

/// Finds the ASF of an AMC file by the usual naming conventions, in the
/// AMC's folder: `<stem>.asf`, then the stem's `_`-separated prefixes from
/// longest to shortest (`HDM_bd_x_001_120.amc` → `HDM_bd.asf`, `02_01.amc` →
/// `02.asf`), then the only `.asf` in the folder if there is exactly one.
/// Extensions match in any case.
pub fn find_asf(amc_path: &Path) -> Option<PathBuf> {
    let dir = match amc_path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let stem = amc_path.file_stem()?.to_string_lossy().into_owned();
    let asfs: Vec<PathBuf> = std::fs::read_dir(&dir)
        .ok()?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e.eq_ignore_ascii_case("asf")) && p.is_file())
        .collect();
    let by_stem =
        |want: &str| asfs.iter().find(|p| p.file_stem().is_some_and(|s| s.to_string_lossy() == want)).cloned();
    let fields: Vec<&str> = stem.split('_').collect();
    for k in (1..=fields.len()).rev() {
        if let Some(p) = by_stem(&fields[..k].join("_")) {
            return Some(p);
        }
    }
    if asfs.len() == 1 {
        return asfs.into_iter().next();
    }
    None
}

/// Where each bone goes in the clip.
struct Layout {
    joints: Vec<Joint>,
    /// Joint index of each bone.
    bone_joint: Vec<usize>,
}

fn layout(asf: &Asf) -> Layout {
    let mut joints = vec![Joint { name: "root".into(), parent: None, offset: DVec3::ZERO, end_site: false }];
    let mut bone_joint = vec![usize::MAX; asf.bones.len()];
    // Depth first in :hierarchy order, so parents precede children; with an
    // explicit stack (children pushed in reverse), as a chain of bones may
    // be deeper than the thread's stack allows a recursion to go.
    let mut stack: Vec<(usize, usize, DVec3)> = asf.root_children.iter().rev().map(|&b| (b, 0, DVec3::ZERO)).collect();
    while let Some((b, parent_joint, offset)) = stack.pop() {
        let bone = &asf.bones[b];
        joints.push(Joint { name: bone.name.clone(), parent: Some(parent_joint), offset, end_site: false });
        let me = joints.len() - 1;
        bone_joint[b] = me;
        let tip = bone.direction * bone.length;
        if bone.children.is_empty() {
            joints.push(Joint { name: format!("{}_End", bone.name), parent: Some(me), offset: tip, end_site: true });
        }
        stack.extend(bone.children.iter().rev().map(|&c| (c, me, tip)));
    }
    Layout { joints, bone_joint }
}

/// Reads an AMC motion against its ASF skeleton, at `fps` frames per
/// second.
pub fn read_amc(path: &Path, asf: &Asf, fps: f64) -> Result<Clip, ParseError> {
    let bytes = crate::error::read_input(path)?;
    parse_amc(&bytes, path, asf, fps)
}

/// Parses AMC text against `asf`; `path` names the file in errors.
///
/// ```
/// use mocap_parse::asf::{parse_amc, parse_asf};
/// use std::path::Path;
/// let asf = parse_asf(b":units\n angle deg\n:root\n order TX TY TZ RX RY RZ\n axis XYZ\n\
///     :bonedata\n begin\n name femur\n direction 0 -1 0\n length 4\n axis 0 0 0 XYZ\n dof rx\n end\n\
///     :hierarchy\n begin\n root femur\n end\n", Path::new("s.asf")).unwrap();
/// let clip = parse_amc(b"1\nroot 0 10 0 0 0 0\nfemur 90\n", Path::new("s.amc"), &asf, 120.0).unwrap();
/// let fk = mocap_parse::forward_kinematics(&clip);
/// // Joints: root, femur (at the root), femur_End; rx 90° swings the
/// // 4-unit bone from -y to -z.
/// let tip = fk.pos(0, 2);
/// assert!((tip - glam::DVec3::new(0.0, 10.0, -4.0)).length() < 1e-12);
/// ```
pub fn parse_amc(text: &[u8], path: &Path, asf: &Asf, fps: f64) -> Result<Clip, ParseError> {
    if !motion_model::FPS_RANGE.contains(&fps) {
        let (lo, hi) = (motion_model::FPS_RANGE.start(), motion_model::FPS_RANGE.end());
        return Err(ParseError::invalid(path, format!("frame rate must lie in {lo} … {hi}, got {fps}")));
    }
    let lay = layout(asf);
    let mut r = AmcReader::new(path, asf, &lay);
    // One pass over the bytes, each visited about once, each bone's
    // rotation built as soon as its line is read: this loop is the AMC
    // reader's hot path (HDM05 is tens of MB of short lines).
    let b = motion_model::io::without_bom(text);
    let n = b.len();
    let mut i = 0usize;
    let mut ln = 0usize;
    let mut last_line = 0usize;
    while i < n {
        ln += 1;
        last_line = ln;
        let line_start = i;
        while i < n && is_blank(b[i]) {
            i += 1;
        }
        if i >= n {
            break;
        }
        // Bone names start with a letter: anything above ':' skips the
        // rarer lines.
        if b[i] <= b':' {
            if let Some(next) = r.other_line(b, i, ln, line_start)? {
                i = next;
                continue;
            }
        }
        let Some((no, _)) = r.frame_no else {
            let t = b[i..line_end(b, i)].trim_ascii();
            return Err(r.err(ln, format!("'{}' before the first frame number", s(&t[..t.len().min(40)]))));
        };
        let slot;
        (slot, i) = r.bone_slot(b, i, ln, no)?;
        // Root 6 dof at most, bones 3.
        let mut v = [0.0f64; 6];
        let v = &mut v[..r.slots.dofs(slot)];
        i = dof_values(b, i, v, |msg| r.err(ln, format!("bone '{}'{msg}", quoted(r.slots.bytes[slot]))))?;
        i += 1; // the newline
        if !v.is_empty() {
            r.set_pose(slot, v);
        }
    }
    let Some((no, fl)) = r.frame_no else {
        return Err(r.err(last_line.max(1), "zero frames: no frame number found".into()));
    };
    r.check_frame(no, fl)?;
    Ok(Clip {
        skeleton: Skeleton { joints: lay.joints },
        fps,
        frames: r.frames,
        local_rot: r.local_rot,
        local_trans: r.local_trans,
    })
}

/// Where line `from`'s newline is (or the end of the text).
fn line_end(b: &[u8], from: usize) -> usize {
    b[from..].iter().position(|&c| c == b'\n').map_or(b.len(), |k| from + k)
}

/// A frame-number line at `i` (digits, then blanks to the end of the line):
/// the number (`None` when it overflows) and where the digits end.
#[inline]
fn frame_number_line(b: &[u8], i: usize) -> Option<(Option<u64>, usize)> {
    let n = b.len();
    let mut e = i;
    let mut no = Some(0u64);
    while e < n && b[e].is_ascii_digit() {
        no = no.and_then(|v| v.checked_mul(10)).and_then(|v| v.checked_add((b[e] - b'0') as u64));
        e += 1;
    }
    if e == i {
        return None;
    }
    let digits_end = e;
    while e < n && is_blank(b[e]) {
        e += 1;
    }
    (e >= n || b[e] == b'\n').then_some((no, digits_end))
}

/// The dof values of a bone line from `i` to the end of the line into `v`,
/// exactly `v.len()` numbers; returns where the line ends. `err` makes the
/// error from what follows the bone's name in its message (`": …"`,
/// `" has …"`).
#[inline]
fn dof_values(b: &[u8], mut i: usize, v: &mut [f64], err: impl Fn(String) -> ParseError) -> Result<usize, ParseError> {
    let n = b.len();
    let want = v.len();
    let mut got = 0usize;
    loop {
        while i < n && is_blank(b[i]) {
            i += 1;
        }
        if i >= n || b[i] == b'\n' {
            break;
        }
        let (x, end) = match crate::bvh::scan_f64(b, i) {
            Some((x, end)) if end == n || b[end].is_ascii_whitespace() => (x, end),
            _ => {
                let f = scan_number(b, i).err().unwrap_or_default();
                return Err(err(format!(": expected a number, found {f}")));
            }
        };
        if got == want {
            return Err(err(format!(" has more than its {want} dof values")));
        }
        v[got] = x;
        got += 1;
        i = end;
    }
    if got < want {
        return Err(err(format!(" has {got} values, its dof needs {want}")));
    }
    Ok(i)
}

/// The AMC lines a skeleton expects: slot 0 is the root, 1 + b is bone b.
struct Slots<'a> {
    /// Slot `sl` has `start[sl + 1] - start[sl]` dof values.
    start: Vec<usize>,
    /// For bones, `dof_axes[start[sl]..]` are the world axes C·e they turn
    /// about.
    dof_axes: Vec<DVec3>,
    names: HashMap<&'a [u8], usize>,
    bytes: Vec<&'a [u8]>,
    joint: Vec<usize>,
    /// Slots with dof: the lines a complete frame holds.
    with_dof: usize,
}

impl<'a> Slots<'a> {
    fn new(asf: &'a Asf, lay: &Layout) -> Self {
        let nslots = asf.bones.len() + 1;
        let mut start = Vec::with_capacity(nslots + 1);
        start.push(0usize);
        start.push(asf.root_order.len());
        for b in &asf.bones {
            start.push(start.last().unwrap() + b.dof.len());
        }
        let mut names: HashMap<&[u8], usize> = HashMap::with_capacity(nslots);
        names.insert(b"root", 0);
        for (i, b) in asf.bones.iter().enumerate() {
            names.insert(b.name.as_bytes(), i + 1);
        }
        let mut dof_axes = vec![DVec3::ZERO; asf.root_order.len()];
        for bone in &asf.bones {
            dof_axes.extend(bone.dof.iter().map(|d| bone.axis * [DVec3::X, DVec3::Y, DVec3::Z][d.axis()]));
        }
        let bytes =
            (0..nslots).map(|sl| if sl == 0 { &b"root"[..] } else { asf.bones[sl - 1].name.as_bytes() }).collect();
        let joint = (0..nslots).map(|sl| if sl == 0 { 0 } else { lay.bone_joint[sl - 1] }).collect();
        let with_dof = (0..nslots).filter(|&sl| start[sl + 1] > start[sl]).count();
        Slots { start, dof_axes, names, bytes, joint, with_dof }
    }

    fn len(&self) -> usize {
        self.bytes.len()
    }

    fn dofs(&self, slot: usize) -> usize {
        self.start[slot + 1] - self.start[slot]
    }

    fn name(&self, slot: usize) -> Cow<'_, str> {
        String::from_utf8_lossy(self.bytes[slot])
    }
}

/// The frames of an AMC as its lines are read.
struct AmcReader<'a> {
    path: &'a Path,
    asf: &'a Asf,
    slots: Slots<'a>,
    /// Joints per frame.
    nj: usize,
    /// What a frame holds before its lines are read: identity for bones
    /// without dof, rest offsets as translations.
    rest_rot: Vec<DQuat>,
    rest_trans: Vec<DVec3>,
    root_axis_inv: DQuat,
    degrees: bool,
    /// Radians per file unit of angle, fixed at the first frame.
    k: f64,
    /// `seen[sl] == frames` marks slot `sl` as read in the current frame
    /// (a stamp instead of clearing a flag array per frame); `nseen` counts
    /// the slots with dof read so far, so a complete frame is one compare.
    seen: Vec<usize>,
    nseen: usize,
    /// Bone order of the previous frame: files repeat it, so the next name
    /// is usually predicted without hashing.
    prev_order: Vec<usize>,
    cur_order: Vec<usize>,
    /// The current frame's number and line.
    frame_no: Option<(u64, usize)>,
    local_rot: Vec<DQuat>,
    local_trans: Vec<DVec3>,
    /// Frames whose number line has been read; the current one is
    /// `frames - 1`.
    frames: usize,
    first_frame_at: usize,
    /// [`crate::skeleton::max_poses`], read once.
    max_poses: usize,
}

impl<'a> AmcReader<'a> {
    fn new(path: &'a Path, asf: &'a Asf, lay: &Layout) -> Self {
        let slots = Slots::new(asf, lay);
        AmcReader {
            path,
            asf,
            nj: lay.joints.len(),
            rest_rot: vec![DQuat::IDENTITY; lay.joints.len()],
            rest_trans: lay.joints.iter().map(|j| j.offset).collect(),
            root_axis_inv: asf.root_axis.inverse(),
            degrees: asf.degrees,
            k: 1.0,
            seen: vec![0; slots.len()],
            nseen: 0,
            prev_order: Vec::new(),
            cur_order: Vec::new(),
            frame_no: None,
            local_rot: Vec::new(),
            local_trans: Vec::new(),
            frames: 0,
            first_frame_at: 0,
            max_poses: crate::skeleton::max_poses(),
            slots,
        }
    }

    fn err(&self, line: usize, msg: String) -> ParseError {
        ParseError::syntax(self.path, line, msg)
    }

    /// A `:KEYWORD` line, allowed only before the first frame.
    fn header(&mut self, ln: usize, t: &[u8]) -> Result<(), ParseError> {
        if self.frame_no.is_some() {
            return Err(self.err(ln, format!("'{}' after the first frame", quoted(t))));
        }
        match t.to_ascii_lowercase().as_slice() {
            b":degrees" => self.degrees = true,
            b":radians" => self.degrees = false,
            _ => {} // :FULLY-SPECIFIED and friends
        }
        Ok(())
    }

    /// The lines that are not a bone's (a blank, a `#` comment, a `:`
    /// header, a frame number) at byte `i` of line `ln`: where the next
    /// line starts, or `None` for a bone line.
    #[inline]
    fn other_line(&mut self, b: &[u8], i: usize, ln: usize, line_start: usize) -> Result<Option<usize>, ParseError> {
        match b[i] {
            b'\n' => return Ok(Some(i + 1)),
            b'#' => return Ok(Some(line_end(b, i) + 1)),
            b':' => {
                let e = line_end(b, i);
                self.header(ln, b[i..e].trim_ascii())?;
                return Ok(Some(e + 1));
            }
            _ => {}
        }
        let Some((no, e)) = frame_number_line(b, i) else { return Ok(None) };
        let no = no.ok_or_else(|| self.err(ln, format!("bad frame number '{}'", quoted(&b[i..e]))))?;
        self.next_frame(no, ln, line_start, b.len())?;
        Ok(Some(line_end(b, e) + 1))
    }

    /// Frame `no` begins at line `ln` (byte `line_start` of `n`): the
    /// previous one must be complete and numbered one less.
    #[inline]
    fn next_frame(&mut self, no: u64, ln: usize, line_start: usize, n: usize) -> Result<(), ParseError> {
        if let Some((prev, pl)) = self.frame_no {
            self.check_frame(prev, pl)?;
            if self.frames == 1 {
                // Frames are about equally long: reserve for the rest from
                // the first one's size, with a quarter to spare (later
                // frames may write longer numbers), instead of regrowing.
                // One regrowth copies the whole clip: it was 5% of the AMC
                // reader's instructions on HDM05 and CMU.
                let frame_len = (line_start - self.first_frame_at).max(1);
                let guess = (((n - line_start) / frame_len * 5 / 4 + 2) * self.nj).min(self.max_poses);
                self.local_rot.reserve(guess);
                self.local_trans.reserve(guess);
            }
            if no != prev + 1 {
                return Err(self.err(ln, format!("missing frame numbers: frame {prev} is followed by frame {no}")));
            }
            std::mem::swap(&mut self.prev_order, &mut self.cur_order);
            self.cur_order.clear();
        } else {
            self.k = if self.degrees { std::f64::consts::PI / 180.0 } else { 1.0 };
            self.first_frame_at = line_start;
        }
        // Bone lines are short and bones without dof have none: poses, not
        // bytes, bound the memory.
        crate::skeleton::check_poses(self.frames + 1, self.nj, self.max_poses).map_err(|e| self.err(ln, e))?;
        self.frame_no = Some((no, ln));
        self.frames += 1;
        self.nseen = 0;
        self.local_rot.extend_from_slice(&self.rest_rot);
        self.local_trans.extend_from_slice(&self.rest_trans);
        Ok(())
    }

    /// The slot of the bone named at `i`, and where its name ends; each
    /// bone once per frame.
    #[inline]
    fn bone_slot(&mut self, b: &[u8], mut i: usize, ln: usize, no: u64) -> Result<(usize, usize), ParseError> {
        let n = b.len();
        let name_start = i;
        // Files repeat the bone order of the previous frame: try that name
        // first, in place, without scanning for the end of the name.
        let predicted = self.prev_order.get(self.cur_order.len()).copied().filter(|&sl| {
            let nm = self.slots.bytes[sl];
            let e = name_start + nm.len();
            e <= n && nm.iter().zip(&b[name_start..e]).all(|(x, y)| x == y) && (e == n || b[e].is_ascii_whitespace())
        });
        let slot = match predicted {
            Some(sl) => {
                i += self.slots.bytes[sl].len();
                sl
            }
            None => {
                while i < n && !b[i].is_ascii_whitespace() {
                    i += 1;
                }
                let name = &b[name_start..i];
                *self
                    .slots
                    .names
                    .get(name)
                    .ok_or_else(|| self.err(ln, format!("unknown bone '{}' in frame {no}", quoted(name))))?
            }
        };
        if self.seen[slot] == self.frames {
            return Err(self.err(ln, format!("bone '{}' appears twice in frame {no}", quoted(self.slots.bytes[slot]))));
        }
        self.seen[slot] = self.frames;
        self.cur_order.push(slot);
        Ok((slot, i))
    }

    /// Sets the current frame's pose of `slot` from its dof values `v`.
    #[inline]
    fn set_pose(&mut self, slot: usize, v: &[f64]) {
        self.nseen += 1;
        let base = (self.frames - 1) * self.nj;
        let k = self.k;
        if slot == 0 {
            let mut t = self.asf.root_position;
            let mut m = DQuat::IDENTITY;
            // First listed innermost: M = R_last ⋯ R_first, built from the
            // left by walking the list backwards.
            for (d, x) in self.asf.root_order.iter().zip(v).rev() {
                if d.is_rotation() {
                    m = mul_axis_rad(m, d.axis() as u8, x * k);
                } else {
                    t[d.axis()] = *x;
                }
            }
            self.local_rot[base] = self.asf.root_axis * m * self.root_axis_inv;
            self.local_trans[base] = t;
        } else {
            // C·(R_n ⋯ R_1)·C⁻¹ = (C R_n C⁻¹) ⋯ (C R_1 C⁻¹): each factor is a
            // turn about the world axis C·e, so L is built from those axes
            // directly, first dof innermost.
            // Written out per dof count (ASF bones have 1 to 3), the same
            // products in the same order as a loop from the identity, but
            // without a loop of 1 to 3 trips per line (its iterator and
            // exit branch were 5% of the reader's instructions).
            let axes = &self.slots.dof_axes[self.slots.start[slot]..self.slots.start[slot + 1]];
            let turn = |j: usize| {
                let (s, c) = (v[j] * k * 0.5).sin_cos();
                DQuat::from_xyzw(axes[j].x * s, axes[j].y * s, axes[j].z * s, c)
            };
            let id = DQuat::IDENTITY;
            self.local_rot[base + self.slots.joint[slot]] = match v.len() {
                1 => id * turn(0),
                2 => id * turn(1) * turn(0),
                _ => id * turn(2) * turn(1) * turn(0),
            };
        }
    }

    /// Frame `no` (its number on line `line`) holds every bone with dof.
    fn check_frame(&self, no: u64, line: usize) -> Result<(), ParseError> {
        if self.nseen == self.slots.with_dof {
            return Ok(());
        }
        let missing: Vec<Cow<'_, str>> = (0..self.slots.len())
            .filter(|&sl| self.seen[sl] != self.frames && self.slots.dofs(sl) > 0)
            .map(|sl| self.slots.name(sl))
            .collect();
        Err(self.err(line, format!("frame {no} lacks bone(s): {}", missing.join(", "))))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    pub(crate) const ASF: &str = "# comment\n:version 1.10\n:name T\n:units\n  mass 1.0\n  length 0.45\n  angle deg\n:documentation\n  free text: here\n:root\n   order TX TY TZ RX RY RZ\n   axis XYZ\n   position 0 0 0\n   orientation 0 0 0\n:bonedata\n  begin\n    id 1\n    name hip\n    direction 0 -2 0\n    length 3\n    axis 0 0 90 XYZ\n  end\n  begin\n    id 2\n    name leg\n    direction 0 -1 0\n    length 4\n    axis 0 0 0 xyz\n    dof rx rz\n    limits (-160.0 20.0)\n           (-70.0\n            70.0)\n  end\n:hierarchy\n  begin\n    root hip\n    hip leg\n  end\n";

    fn asf() -> Asf {
        parse_asf(ASF.as_bytes(), Path::new("t.asf")).unwrap()
    }

    #[test]
    fn asf_fields_and_layout() {
        let a = asf();
        assert_eq!(a.length_unit, 0.45);
        assert!((a.metres_per_unit() - 0.056_444).abs() < 1e-6);
        assert!(a.degrees);
        assert_eq!(a.bones[0].direction, DVec3::new(0.0, -1.0, 0.0));
        assert_eq!(a.bones[1].dof, vec![Dof::Rx, Dof::Rz]);
        assert_eq!(a.bones[1].parent, Some(0));
        let lay = layout(&a);
        let names: Vec<_> = lay.joints.iter().map(|j| j.name.as_str()).collect();
        assert_eq!(names, ["root", "hip", "leg", "leg_End"]);
        assert_eq!(lay.joints[2].offset, DVec3::new(0.0, -3.0, 0.0));
        assert_eq!(lay.joints[3].offset, DVec3::new(0.0, -4.0, 0.0));
    }

    #[test]
    fn amc_conjugates_by_the_axis_frame() {
        let a = asf();
        let amc = ":FULLY-SPECIFIED\r\n:DEGREES\r\n1\r\nroot 1 2 3 0 0 0\r\nleg 90 0\r\n2\r\nleg 0 90\r\nroot 0 0 0 0 90 0\r\n";
        let clip = parse_amc(amc.as_bytes(), Path::new("t.amc"), &a, 120.0).unwrap();
        assert_eq!(clip.frames, 2);
        assert_eq!(clip.local(0, 0).1, DVec3::new(1.0, 2.0, 3.0));
        // hip has no dof: identity.
        assert!(clip.local(0, 1).0.abs_diff_eq(DQuat::IDENTITY, 1e-15));
        // leg axis is zero: L = Rx(90).
        assert!(clip.local(0, 2).0.abs_diff_eq(DQuat::from_rotation_x(90f64.to_radians()), 1e-12));
        let fk = crate::fk::forward_kinematics(&clip);
        // Tip of leg: root (1,2,3) + hip 3 down + Rx90·(0,-4,0), which is (0,0,-4).
        assert!((fk.pos(0, 3) - DVec3::new(1.0, -1.0, -1.0)).length() < 1e-12, "{}", fk.pos(0, 3));
        // Frame 2: root turned 90° about y, leg 90° about z: Ry90·Rz90·(0,-4,0).
        let want = DVec3::new(0.0, -3.0, 0.0) + DVec3::new(0.0, 0.0, -4.0);
        assert!((fk.pos(1, 3) - want).length() < 1e-12, "{}", fk.pos(1, 3));
    }

    #[test]
    fn a_byte_order_mark_before_the_first_keyword_is_skipped() {
        let bom = |t: &str| [b"\xEF\xBB\xBF".as_slice(), t.as_bytes()].concat();
        let a = parse_asf(&bom(ASF), Path::new("t.asf")).unwrap();
        assert_eq!(a.bones.len(), asf().bones.len());
        let amc = ":FULLY-SPECIFIED\n:DEGREES\n1\nroot 1 2 3 0 0 0\nleg 90 0\n";
        let clip = parse_amc(&bom(amc), Path::new("t.amc"), &a, 120.0).unwrap();
        assert_eq!(clip, parse_amc(amc.as_bytes(), Path::new("t.amc"), &a, 120.0).unwrap());
    }

    #[test]
    fn asf_axis_frame_is_used() {
        // A bone whose axis turns z by 90°: its rx then acts about world y.
        let text = ASF.replace("axis 0 0 0 xyz", "axis 0 0 90 XYZ");
        let a = parse_asf(text.as_bytes(), Path::new("t.asf")).unwrap();
        let clip = parse_amc(b"1\nroot 0 0 0 0 0 0\nleg 30 0\n", Path::new("t.amc"), &a, 120.0).unwrap();
        assert!(clip.local(0, 2).0.abs_diff_eq(DQuat::from_rotation_y(30f64.to_radians()), 1e-12));
    }

    fn amc_err(asf_text: &str, amc: &str) -> (usize, String) {
        let a = parse_asf(asf_text.as_bytes(), Path::new("t.asf")).unwrap();
        let e = parse_amc(amc.as_bytes(), Path::new("t.amc"), &a, 120.0).unwrap_err();
        let m = e.to_string();
        assert!(m.starts_with("t.amc:"), "{m}");
        (e.line().unwrap(), m)
    }

    #[test]
    fn amc_errors_name_the_line() {
        let (l, m) = amc_err(ASF, "1\nroot 0 0 0 0 0 0\narm 1 2\n");
        assert_eq!(l, 3);
        assert!(m.contains("unknown bone 'arm'"), "{m}");
        let (l, m) = amc_err(ASF, "1\nroot 0 0 0 0 0 0\nleg 1 2\n3\nroot 0 0 0 0 0 0\nleg 1 2\n");
        assert_eq!(l, 4, "{m}");
        let (l, _) = amc_err(ASF, "1\nroot 0 0 0 0 0 0\nleg 1\n");
        assert_eq!(l, 3);
        let (l, _) = amc_err(ASF, "1\nroot 0 0 0 0 0 0\nleg 1 x\n");
        assert_eq!(l, 3);
        let (l, m) = amc_err(ASF, "1\nroot 0 0 0 0 0 0\n");
        assert_eq!(l, 1);
        assert!(m.contains("lacks bone(s): leg"), "{m}");
        let (l, _) = amc_err(ASF, ":DEGREES\n");
        assert_eq!(l, 1);
        let (l, _) = amc_err(ASF, "root 0 0 0 0 0 0\n");
        assert_eq!(l, 1);
        let (l, _) = amc_err(ASF, "1\nroot 0 0 0 0 0 0\nhip 1\nleg 1 2\n");
        assert_eq!(l, 3);
    }

    fn asf_err(text: &str) -> (usize, String) {
        let e = parse_asf(text.as_bytes(), Path::new("t.asf")).unwrap_err();
        let m = e.to_string();
        assert!(m.starts_with("t.asf:"), "{m}");
        (e.line().unwrap(), m)
    }

    #[test]
    fn asf_errors_name_the_line() {
        let (l, m) = asf_err(&ASF.replace("angle deg", "angle grad"));
        assert_eq!(l, 7, "{m}");
        let (l, _) = asf_err(&ASF.replace("length 0.45", "length -1"));
        assert_eq!(l, 6);
        let (l, m) = asf_err(&ASF.replace("root hip", "hip2 hip"));
        assert_eq!(l, 36, "{m}");
        let (_, m) = asf_err(&ASF.replace(":root", ":rooty"));
        assert!(m.contains("without a :root"), "{m}");
        let (l, m) = asf_err(&ASF.replace("dof rx rz", "dof rx l"));
        assert_eq!(l, 29, "{m}");
        let (l, _) = asf_err(&ASF.replace("direction 0 -1 0", "direction 0 one 0"));
        assert_eq!(l, 26);
        let (l, m) = asf_err(&ASF.replace("    hip leg\n", ""));
        assert_eq!(l, 23, "{m}");
        assert!(m.contains("not connected"), "{m}");
    }

    /// One chain of 20 000 bones: read and laid out without recursion (it
    /// overflowed the stack).
    #[test]
    fn a_very_deep_chain_of_bones_is_laid_out() {
        let n = 20_000;
        let mut text = String::from(":units\n angle deg\n:root\n order TX TY TZ RX RY RZ\n axis XYZ\n:bonedata\n");
        for i in 0..n {
            text.push_str(&format!(" begin\n name b{i}\n direction 0 1 0\n length 1\n dof rx\n end\n"));
        }
        text.push_str(":hierarchy\n begin\n root b0\n");
        for i in 1..n {
            text.push_str(&format!(" b{} b{i}\n", i - 1));
        }
        text.push_str(" end\n");
        let a = parse_asf(text.as_bytes(), Path::new("deep.asf")).unwrap();
        let lay = layout(&a);
        assert_eq!(lay.joints.len(), n + 2);
        assert_eq!(lay.joints[n].parent, Some(n - 1));
        assert_eq!(lay.joints[n + 1].name, format!("b{}_End", n - 1));
        let mut amc = String::from("1\nroot 0 0 0 0 0 0\n");
        for i in 0..n {
            amc.push_str(&format!("b{i} 1\n"));
        }
        let clip = parse_amc(amc.as_bytes(), Path::new("deep.amc"), &a, 120.0).unwrap();
        let fk = crate::fk::forward_kinematics(&clip);
        assert_eq!(fk.joints, n + 2);
    }

    #[test]
    fn find_asf_by_convention() {
        let d = tempfile::tempdir().unwrap();
        for f in ["02.asf", "HDM_bd.asf", "02_01.amc", "HDM_bd_walk_001_120.AMC", "x.amc"] {
            std::fs::write(d.path().join(f), "").unwrap();
        }
        assert_eq!(find_asf(&d.path().join("02_01.amc")).unwrap(), d.path().join("02.asf"));
        assert_eq!(find_asf(&d.path().join("HDM_bd_walk_001_120.AMC")).unwrap(), d.path().join("HDM_bd.asf"));
        assert_eq!(find_asf(&d.path().join("x.amc")), None);
        std::fs::remove_file(d.path().join("02.asf")).unwrap();
        assert_eq!(find_asf(&d.path().join("x.amc")).unwrap(), d.path().join("HDM_bd.asf"));
    }
}
