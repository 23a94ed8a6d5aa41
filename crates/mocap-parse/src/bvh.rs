//! BVH (Biovision Hierarchy) reader.
//!
//! What real exporters write, and what this reader therefore accepts:
//!
//! * any order of the `CHANNELS` of a joint, and different orders for
//!   different joints of one file (CMU 3ds Max conversions mix `Z X Y` and
//!   `Z Y X`);
//! * 3 or 6 channels (or any subset) on any joint. A position channel
//!   *replaces* the matching component of the joint's `OFFSET` in that frame
//!   (Bandai-Namco and Mixamo put 6 channels on every joint; Bandai-Namco's
//!   `Hips` carries the whole translation under a dummy `joint_Root`);
//! * `End Site` blocks, read as `end_site` joints named `<parent>_End`
//!   (`<parent>_End2`, … for further end sites of the same joint);
//! * CRLF and LF, tabs, no final newline, a UTF-8 byte-order mark at the
//!   start, joint names with `:`, `.` or
//!   spaces (the rest of the `ROOT`/`JOINT` line is the name);
//! * numbers in any form Rust's `f64` parser accepts except `nan`/`inf`:
//!   scientific notation, tiny exponents (`1e-320` is a subnormal, fine).
//!
//! Rotation convention: channels are Euler angles in degrees, and the local
//! rotation is the product in the order listed, the first channel outermost:
//! `Zrotation Xrotation Yrotation` gives `R = Rz · Rx · Ry` (column vectors),
//! which is the Biovision convention every importer follows.
//!
//! The MOTION block must hold exactly `Frames:` rows of exactly as many
//! numbers as the hierarchy declares channels, one row per line (blank lines
//! are skipped). Anything else — a short or long row, text or `nan` where a
//! number belongs, fewer or more rows than `Frames:`, zero frames — is an
//! error naming the file and the 1-based line.
//!
//! Speed: the MOTION block is scanned byte by byte with no allocation per
//! line; numbers go through [`scan_f64`], an exact fast path (Clinger: a
//! mantissa below 2⁵³ and a power of ten up to 10²² give a correctly rounded
//! result from one multiplication or division) with the standard library as
//! the fallback for everything else, so results equal `str::parse::<f64>`.
//! It is hand-written because it measured 1.3–1.5× fast-float2 and
//! lexical-core and 3× `str::parse` on the real files, with the same bits
//! (docs/mocap-parse.md, `examples/float_bench.rs`).

use crate::error::{quoted, ParseError};
use crate::skeleton::{Clip, Joint, Skeleton};
use glam::{DQuat, DVec3};
use motion_model::clipped;
use std::path::Path;

/// One BVH channel.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Channel {
    Xposition,
    Yposition,
    Zposition,
    Xrotation,
    Yrotation,
    Zrotation,
}

impl Channel {
    fn parse(tok: &[u8]) -> Option<Channel> {
        let t = tok.to_ascii_lowercase();
        Some(match t.as_slice() {
            b"xposition" => Channel::Xposition,
            b"yposition" => Channel::Yposition,
            b"zposition" => Channel::Zposition,
            b"xrotation" => Channel::Xrotation,
            b"yrotation" => Channel::Yrotation,
            b"zrotation" => Channel::Zrotation,
            _ => return None,
        })
    }
    /// 0, 1, 2 for x, y, z.
    pub fn axis(self) -> usize {
        match self {
            Channel::Xposition | Channel::Xrotation => 0,
            Channel::Yposition | Channel::Yrotation => 1,
            Channel::Zposition | Channel::Zrotation => 2,
        }
    }
    pub fn is_rotation(self) -> bool {
        matches!(self, Channel::Xrotation | Channel::Yrotation | Channel::Zrotation)
    }
}

/// A parsed BVH file: the clip in the common model plus what the model
/// drops — each joint's channels (empty for End Sites and channel-less
/// joints) and the frame time.
#[derive(Clone, Debug)]
pub struct Bvh {
    pub clip: Clip,
    pub channels: Vec<Vec<Channel>>,
    pub frame_time: f64,
}

/// Reads a BVH file into the common clip model.
pub fn read_bvh(path: &Path) -> Result<Clip, ParseError> {
    let bytes = crate::error::read_input(path)?;
    parse_bvh(&bytes, path)
}

/// Parses BVH text; `path` is only used in error messages.
///
/// ```
/// use std::path::Path;
/// let text = b"HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n End Site\n {\n  OFFSET 0 10 0\n }\n}\nMOTION\nFrames: 1\nFrame Time: 0.5\n1 2 3 0 0 90\n";
/// let clip = mocap_parse::bvh::parse_bvh(text, Path::new("a.bvh")).unwrap();
/// assert_eq!((clip.frames, clip.fps, clip.n_joints()), (1, 2.0, 2));
/// let fk = mocap_parse::fk::forward_kinematics(&clip);
/// // The root stands at its position channels; a turn about Y leaves the
/// // +Y end-site offset where it is.
/// assert!((fk.world_pos[1] - glam::DVec3::new(1.0, 12.0, 3.0)).length() < 1e-12);
/// ```
pub fn parse_bvh(text: &[u8], path: &Path) -> Result<Clip, ParseError> {
    parse_bvh_full(text, path).map(|b| b.clip)
}

/// Like [`parse_bvh`], also returning the channels and the frame time.
pub fn parse_bvh_full(text: &[u8], path: &Path) -> Result<Bvh, ParseError> {
    let mut c = Cursor { b: motion_model::io::without_bom(text), pos: 0, line: 1, path };
    let header = parse_hierarchy(&mut c)?;
    parse_motion(&mut c, header)
}

struct Header {
    joints: Vec<Joint>,
    channels: Vec<Vec<Channel>>,
}

/// A byte cursor that knows its 1-based line.
pub(crate) struct Cursor<'a> {
    pub b: &'a [u8],
    pub pos: usize,
    pub line: usize,
    pub path: &'a Path,
}

impl<'a> Cursor<'a> {
    fn err(&self, msg: impl Into<String>) -> ParseError {
        ParseError::syntax(self.path, self.line, msg)
    }
    fn skip_space(&mut self) {
        while self.pos < self.b.len() {
            match self.b[self.pos] {
                b'\n' => self.line += 1,
                b' ' | b'\t' | b'\r' | b'\x0c' | b'\x0b' => {}
                _ => return,
            }
            self.pos += 1;
        }
    }
    fn skip_inline_space(&mut self) {
        while self.pos < self.b.len() && matches!(self.b[self.pos], b' ' | b'\t' | b'\r' | b'\x0c' | b'\x0b') {
            self.pos += 1;
        }
    }
    fn token(&mut self) -> Option<&'a [u8]> {
        self.skip_space();
        let start = self.pos;
        while self.pos < self.b.len() && !self.b[self.pos].is_ascii_whitespace() {
            self.pos += 1;
        }
        (self.pos > start).then(|| &self.b[start..self.pos])
    }
    /// The rest of the current line, trimmed; the cursor stays before the
    /// newline so line counting is unchanged.
    fn rest_of_line(&mut self) -> &'a [u8] {
        self.skip_inline_space();
        let start = self.pos;
        while self.pos < self.b.len() && self.b[self.pos] != b'\n' {
            self.pos += 1;
        }
        self.b[start..self.pos].trim_ascii()
    }
    fn number(&mut self, what: &str) -> Result<f64, ParseError> {
        self.skip_space();
        match scan_number(self.b, self.pos) {
            Ok((v, end)) => {
                self.pos = end;
                Ok(v)
            }
            Err(found) => Err(self.err(format!("expected {what}, found {found}"))),
        }
    }
}

/// Parses the number at `b[i..]` (which must end at whitespace or the end of
/// the input). `Err` carries a description of what was found instead.
pub(crate) fn scan_number(b: &[u8], i: usize) -> Result<(f64, usize), String> {
    let found = |i: usize| {
        let end = b[i..].iter().position(|c| c.is_ascii_whitespace()).map_or(b.len(), |k| i + k);
        if end == i {
            "the end of the line".to_string()
        } else {
            format!("'{}'", quoted(&b[i..end]))
        }
    };
    match scan_f64(b, i) {
        Some((v, end)) if end == b.len() || b[end].is_ascii_whitespace() => Ok((v, end)),
        _ => {
            // scan_f64 refuses numbers beyond the f64 range; say so.
            let end = b[i..].iter().position(|c| c.is_ascii_whitespace()).map_or(b.len(), |k| i + k);
            let huge = std::str::from_utf8(&b[i..end])
                .ok()
                .and_then(|t| t.parse::<f64>().ok())
                .is_some_and(|v| v.is_infinite());
            let is_word = b[i..end].iter().any(|c| c.is_ascii_alphabetic() && (c | 0x20) != b'e');
            if huge && !is_word {
                Err(format!("{} (out of the f64 range)", found(i)))
            } else {
                Err(found(i))
            }
        }
    }
}

const POW10: [f64; 23] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16, 1e17, 1e18, 1e19, 1e20,
    1e21, 1e22,
];

/// Scans a decimal floating-point number (`[+-]digits[.digits][(e|E)[+-]digits]`,
/// at least one mantissa digit) starting at `b[i]`, returning the value and
/// the index after it. Correctly rounded: an exact fast path where the
/// decimal fits, the standard parser otherwise. `nan`/`inf` and numbers
/// that overflow to infinity give `None`: a mocap file holding them is
/// broken. The result is therefore always finite.
// Inlined so the division of the fast path overlaps the scanning of the
// next number instead of stalling the caller.
#[inline(always)]
pub fn scan_f64(b: &[u8], i: usize) -> Option<(f64, usize)> {
    let s = b.get(i..)?;
    let mut k = 0usize;
    let neg = match s.first() {
        Some(b'-') => {
            k = 1;
            true
        }
        Some(b'+') => {
            k = 1;
            false
        }
        _ => false,
    };
    // All mantissa digits, leading zeros included, go into `mant`; up to 19
    // of them cannot overflow a u64, more take the slow path.
    // The integer part is mostly one to three digits: a plain loop is
    // fewer instructions there than a word step.
    let k0 = k;
    let mut mant = 0u64;
    while let Some(&c) = s.get(k) {
        let d = c.wrapping_sub(b'0');
        if d > 9 {
            break;
        }
        mant = mant.wrapping_mul(10).wrapping_add(d as u64);
        k += 1;
    }
    let mut nd = k - k0;
    let mut exp: i64 = 0;
    if s.get(k) == Some(&b'.') {
        k += 1;
        let f0 = k;
        (mant, k) = digit_run(s, k, mant);
        nd += k - f0;
        exp = -((k - f0) as i64);
    }
    if nd == 0 {
        return None;
    }
    if let Some(&c) = s.get(k) {
        if c | 0x20 == b'e' {
            k += 1;
            let eneg = match s.get(k) {
                Some(b'-') => {
                    k += 1;
                    true
                }
                Some(b'+') => {
                    k += 1;
                    false
                }
                _ => false,
            };
            let e0 = k;
            let mut e: i64 = 0;
            while let Some(&c) = s.get(k) {
                let d = c.wrapping_sub(b'0');
                if d > 9 {
                    break;
                }
                if e < 1_000_000 {
                    e = e * 10 + d as i64;
                }
                k += 1;
            }
            if k == e0 {
                return None;
            }
            exp += if eneg { -e } else { e };
        }
    }
    if nd <= 19 && mant <= (1u64 << 53) && (-22..=22).contains(&exp) {
        let m = mant as f64;
        let v = if exp < 0 { m / POW10[(-exp) as usize] } else { m * POW10[exp as usize] };
        return Some((if neg { -v } else { v }, i + k));
    }
    // Only ASCII digits, signs, '.' and 'e' were consumed.
    let txt = std::str::from_utf8(&s[..k]).ok()?;
    txt.parse::<f64>().ok().filter(|v| v.is_finite()).map(|v| (v, i + k))
}

const POW10_U64: [u64; 9] = [1, 10, 100, 1_000, 10_000, 100_000, 1_000_000, 10_000_000, 100_000_000];

/// Appends the run of ASCII digits at `s[k..]` to `mant` (`mant · 10 + d`
/// per digit, wrapping: callers only trust it up to 19 digits) and returns
/// it with the index after the run. Eight bytes at a time where the input
/// has them (the usual SWAR digit tricks, as in fast_float), so a typical
/// mocap number costs two word steps instead of a loop trip per digit; the
/// value is the same as the digit-by-digit loop's.
#[inline(always)]
fn digit_run(s: &[u8], mut k: usize, mut mant: u64) -> (u64, usize) {
    const ONES: u64 = 0x0101_0101_0101_0101;
    while let Some(w) = s.get(k..k + 8) {
        let v = u64::from_le_bytes(w.try_into().expect("8 bytes"));
        // A byte is a digit iff its high nibble is 3 both as is and after
        // adding 6 (0x30..=0x3F and 0x2A..=0x39). The carries of the
        // addition and the borrows of the subtraction below only travel to
        // later bytes than the non-digit that causes them, so the bytes
        // before the first non-digit are exact.
        let hi = 0xF0 * ONES;
        let non = ((v & hi) ^ (0x30 * ONES)) | ((v.wrapping_add(0x06 * ONES) & hi) ^ (0x30 * ONES));
        let n = (non.trailing_zeros() / 8) as usize;
        if n == 0 {
            return (mant, k);
        }
        // The n digit values moved to the top bytes, zeros (leading zeros)
        // below them, then combined pairwise: 8 digits → one number.
        let d = v.wrapping_sub(0x30 * ONES) << (64 - 8 * n as u32);
        let d = d.wrapping_mul(10).wrapping_add(d >> 8);
        const MASK: u64 = 0x0000_00FF_0000_00FF;
        const MUL1: u64 = 0x000F_4240_0000_0064;
        const MUL2: u64 = 0x0000_2710_0000_0001;
        let val = (d & MASK).wrapping_mul(MUL1).wrapping_add(((d >> 16) & MASK).wrapping_mul(MUL2)) >> 32;
        mant = mant.wrapping_mul(POW10_U64[n]).wrapping_add(val);
        k += n;
        if n < 8 {
            return (mant, k);
        }
    }
    while let Some(&c) = s.get(k) {
        let d = c.wrapping_sub(b'0');
        if d > 9 {
            break;
        }
        mant = mant.wrapping_mul(10).wrapping_add(d as u64);
        k += 1;
    }
    (mant, k)
}

fn name_of(tok: &[u8]) -> String {
    String::from_utf8_lossy(tok).into_owned()
}

fn parse_hierarchy(c: &mut Cursor) -> Result<Header, ParseError> {
    match c.token() {
        Some(t) if t.eq_ignore_ascii_case(b"HIERARCHY") => {}
        Some(t) => return Err(c.err(format!("expected HIERARCHY, found '{}'", quoted(t)))),
        None => return Err(c.err("empty file: expected HIERARCHY")),
    }
    let mut h = Hierarchy::default();
    loop {
        c.skip_space();
        let line = c.line;
        let Some(tok) = c.token() else {
            return Err(ParseError::syntax(
                c.path,
                c.line,
                if h.joints.is_empty() {
                    "file ends inside HIERARCHY: no ROOT"
                } else {
                    "file ends inside HIERARCHY: missing MOTION"
                },
            ));
        };
        let path = c.path;
        let at = |msg: String| ParseError::syntax(path, line, msg);
        if h.pending.is_some() && tok != b"{" {
            return Err(at(format!("expected '{{' after the joint name, found '{}'", quoted(tok))));
        }
        match tok {
            b"{" => {
                let j = h.pending.take().ok_or_else(|| at("'{' without a joint".into()))?;
                h.open.push(j);
            }
            b"}" => {
                h.open.pop().ok_or_else(|| at("'}' without a matching '{'".into()))?;
            }
            t if t.eq_ignore_ascii_case(b"ROOT") || t.eq_ignore_ascii_case(b"JOINT") => {
                h.joint(c, t.eq_ignore_ascii_case(b"ROOT")).map_err(at)?;
            }
            t if t.eq_ignore_ascii_case(b"End") => h.end_site(c).map_err(at)?,
            t if t.eq_ignore_ascii_case(b"OFFSET") => {
                let &j = h.open.last().ok_or_else(|| at("OFFSET outside any joint".into()))?;
                let x = c.number("an OFFSET number")?;
                let y = c.number("an OFFSET number")?;
                let z = c.number("an OFFSET number")?;
                h.joints[j].offset = DVec3::new(x, y, z);
            }
            t if t.eq_ignore_ascii_case(b"CHANNELS") => h.channel_line(c, line)?,
            t if t.eq_ignore_ascii_case(b"MOTION") => {
                if let Some(&j) = h.open.last() {
                    return Err(at(format!("MOTION before the '}}' closing joint '{}'", clipped(&h.joints[j].name))));
                }
                if h.joints.is_empty() {
                    return Err(at("MOTION before any ROOT".into()));
                }
                return Ok(Header { joints: h.joints, channels: h.channels });
            }
            other => return Err(at(format!("unexpected '{}' in HIERARCHY", quoted(other)))),
        }
    }
}

/// The skeleton of a HIERARCHY as far as it has been read.
#[derive(Default)]
struct Hierarchy {
    joints: Vec<Joint>,
    channels: Vec<Vec<Channel>>,
    /// Joints whose `{` is open; the top is the one OFFSET/CHANNELS refer to.
    open: Vec<usize>,
    /// A joint declared but whose `{` has not been seen yet.
    pending: Option<usize>,
    /// Per joint, the End Sites read under it so far: counted, not found
    /// among the joints, so that many End Sites take linear time.
    end_sites: Vec<usize>,
}

impl Hierarchy {
    /// The rest of a `ROOT name` or `JOINT name` line: a joint under the
    /// innermost open one.
    fn joint(&mut self, c: &mut Cursor, is_root: bool) -> Result<(), String> {
        if is_root && !self.open.is_empty() {
            return Err("ROOT inside another joint".into());
        }
        if is_root && !self.joints.is_empty() {
            return Err("a second ROOT: only one skeleton per file is supported".into());
        }
        if !is_root && self.open.is_empty() {
            return Err(if self.joints.is_empty() { "JOINT before ROOT" } else { "JOINT outside any joint" }.into());
        }
        if let Some(&p) = self.open.last() {
            if self.joints[p].end_site {
                return Err("JOINT inside an End Site".into());
            }
        }
        let (name, brace) = strip_brace(c.rest_of_line());
        if name.is_empty() {
            return Err("joint without a name".into());
        }
        let parent = self.open.last().copied();
        self.push(Joint { name: name_of(name), parent, offset: DVec3::ZERO, end_site: false }, brace);
        Ok(())
    }

    /// The rest of an `End Site` line: an end-site joint `<parent>_End`
    /// (`<parent>_End2`, … for further ones of the same parent).
    fn end_site(&mut self, c: &mut Cursor) -> Result<(), String> {
        let rest = c.rest_of_line();
        let (site, brace) = strip_brace(rest);
        if !site.eq_ignore_ascii_case(b"Site") {
            return Err(format!("expected 'End Site', found 'End {}'", quoted(rest)));
        }
        let &p = self.open.last().ok_or("End Site outside any joint")?;
        if self.joints[p].end_site {
            return Err("End Site inside an End Site".into());
        }
        let base = format!("{}_End", self.joints[p].name);
        let k = self.end_sites[p];
        self.end_sites[p] += 1;
        let name = if k == 0 { base } else { format!("{base}{}", k + 1) };
        self.push(Joint { name, parent: Some(p), offset: DVec3::ZERO, end_site: true }, brace);
        Ok(())
    }

    /// A new joint, whose `{` ended its line (`brace`) or must come next.
    fn push(&mut self, joint: Joint, brace: bool) {
        self.joints.push(joint);
        self.channels.push(Vec::new());
        self.end_sites.push(0);
        let j = self.joints.len() - 1;
        if brace {
            self.open.push(j);
        } else {
            self.pending = Some(j);
        }
    }

    /// The rest of a `CHANNELS n name…` line (line `line`) of the innermost
    /// open joint: exactly n channel names, all on that line.
    fn channel_line(&mut self, c: &mut Cursor, line: usize) -> Result<(), ParseError> {
        let path = c.path;
        let at = |msg: String| ParseError::syntax(path, line, msg);
        let &j = self.open.last().ok_or_else(|| at("CHANNELS outside any joint".into()))?;
        if self.joints[j].end_site {
            return Err(at("CHANNELS in an End Site".into()));
        }
        if !self.channels[j].is_empty() {
            return Err(at(format!("second CHANNELS line for joint '{}'", clipped(&self.joints[j].name))));
        }
        let n = c.number("the channel count")?;
        if n.fract() != 0.0 || !(0.0..=64.0).contains(&n) {
            return Err(at(format!("bad channel count {n}")));
        }
        for k in 0..n as usize {
            let cl = c.line;
            let tok = c.token();
            match tok.and_then(Channel::parse) {
                Some(ch) if cl == line => self.channels[j].push(ch),
                _ => {
                    return Err(at(format!(
                        "CHANNELS {} for joint '{}' lists only {k} channel names{}",
                        n as usize,
                        clipped(&self.joints[j].name),
                        match tok {
                            Some(t) if cl == line => format!(" (then '{}')", quoted(t)),
                            _ => String::new(),
                        }
                    )))
                }
            }
        }
        // More names on the same line than the count says.
        let save = (c.pos, c.line);
        let extra = c.rest_of_line();
        if !extra.is_empty() {
            if extra.split(|b| b.is_ascii_whitespace()).next().and_then(Channel::parse).is_some() {
                return Err(at(format!(
                    "CHANNELS {} for joint '{}' is followed by more channel names",
                    n as usize,
                    clipped(&self.joints[j].name)
                )));
            }
            (c.pos, c.line) = save;
        }
        Ok(())
    }
}

/// A declaration's name and whether the line ended with its `{`.
fn strip_brace(rest: &[u8]) -> (&[u8], bool) {
    match rest.strip_suffix(b"{") {
        Some(r) => (r.trim_ascii(), true),
        None => (rest, false),
    }
}

/// Reads `Frames: N` / `Frame Time: t`; tolerant of `Frames:N` and of the
/// exact spacing, strict about the numbers.
fn motion_header(c: &mut Cursor) -> Result<(usize, f64, usize), ParseError> {
    let line = c.line;
    let tok = c.token().ok_or_else(|| c.err("file ends after MOTION: expected 'Frames:'"))?;
    let frames_line = c.line;
    let lower = tok.to_ascii_lowercase();
    let Some(rest) = lower.strip_prefix(b"frames") else {
        return Err(ParseError::syntax(
            c.path,
            c.line.max(line),
            format!("expected 'Frames:', found '{}'", quoted(tok)),
        ));
    };
    let frames = if rest == b":" || rest.is_empty() {
        if rest.is_empty() {
            match c.token() {
                Some(b":") => {}
                _ => return Err(c.err("expected ':' after 'Frames'")),
            }
        }
        c.number("the frame count")?
    } else if let Some(num) = rest.strip_prefix(b":") {
        scan_number(num, 0).map_err(|f| c.err(format!("expected the frame count, found {f}")))?.0
    } else {
        return Err(c.err(format!("expected 'Frames:', found '{}'", quoted(tok))));
    };
    if frames.fract() != 0.0 || !(0.0..=1e12).contains(&frames) {
        return Err(ParseError::syntax(c.path, frames_line, format!("bad frame count {frames}")));
    }
    if frames == 0.0 {
        return Err(ParseError::syntax(c.path, frames_line, "zero frames: a clip needs at least one"));
    }
    match c.token() {
        Some(t) if t.eq_ignore_ascii_case(b"Frame") => {}
        Some(t) => return Err(c.err(format!("expected 'Frame Time:', found '{}'", quoted(t)))),
        None => return Err(c.err("file ends before 'Frame Time:'")),
    }
    let t = c.token().unwrap_or(b"");
    let lt = t.to_ascii_lowercase();
    let ft = if lt == b"time:" {
        c.number("the frame time")?
    } else if let Some(num) = lt.strip_prefix(b"time:") {
        scan_number(num, 0).map_err(|f| c.err(format!("expected the frame time, found {f}")))?.0
    } else {
        return Err(c.err(format!("expected 'Frame Time:', found 'Frame {}'", quoted(t))));
    };
    // Finite by now: scan_number rejects inf and nan.
    if ft <= 0.0 {
        return Err(c.err(format!("frame time must be positive, found {ft}")));
    }
    if !motion_model::FPS_RANGE.contains(&(1.0 / ft)) {
        let (lo, hi) = (motion_model::FPS_RANGE.start(), motion_model::FPS_RANGE.end());
        return Err(
            c.err(format!("frame time {ft:e} s is not a recording's: the frame rate must lie in {lo} … {hi} fps"))
        );
    }
    let rest = c.rest_of_line();
    if !rest.is_empty() {
        return Err(c.err(format!("unexpected '{}' after the frame time", quoted(rest))));
    }
    Ok((frames as usize, ft, frames_line))
}

/// One step of turning a frame row into local transforms.
#[derive(Clone, Copy)]
enum Op {
    /// Start joint `j`: reset rotation to identity, translation to offset.
    Joint(usize),
    Rot {
        axis: u8,
        col: usize,
    },
    Pos {
        axis: u8,
        col: usize,
    },
}

fn parse_motion(c: &mut Cursor, h: Header) -> Result<Bvh, ParseError> {
    let (frames, frame_time, header_line) = motion_header(c)?;
    let nj = h.joints.len();
    let (ops, ncol) = frame_ops(&h.channels);
    // Cap the up-front reservation: a lying `Frames:` must not exhaust memory
    // before the missing rows are noticed.
    let rows = frames.min(text_rows_bound(c.b.len() - c.pos, ncol));
    // Before reserving: channel-less joints make many poses of few bytes.
    crate::skeleton::check_poses(rows, nj, crate::skeleton::max_poses())
        .map_err(|e| ParseError::syntax(c.path, header_line, e))?;
    let reserve = rows * nj;
    let mut local_rot = Vec::with_capacity(reserve);
    let mut local_trans = Vec::with_capacity(reserve);
    let mut row = vec![0.0f64; ncol];
    let mut scan = RowScan::after_header(c);
    for f in 0..frames {
        scan.skip_blank_lines();
        if scan.i >= scan.b.len() {
            return Err(scan.err(format!(
                "file ends after {f} frame rows, but 'Frames: {frames}' (line {header_line}) promises {frames}"
            )));
        }
        scan.row(f, &mut row)?;
        apply_ops(&ops, &h.joints, &row, &mut local_rot, &mut local_trans);
    }
    if !scan.only_whitespace_left() {
        return Err(scan.err(format!("more frame rows than 'Frames: {frames}' (line {header_line}) declares")));
    }
    let clip = Clip { skeleton: Skeleton { joints: h.joints }, fps: 1.0 / frame_time, frames, local_rot, local_trans };
    Ok(Bvh { clip, channels: h.channels, frame_time })
}

/// The steps that turn a frame row into local transforms, and the row's
/// column count.
fn frame_ops(channels: &[Vec<Channel>]) -> (Vec<Op>, usize) {
    let mut ops = Vec::new();
    let mut ncol = 0usize;
    for (j, chans) in channels.iter().enumerate() {
        ops.push(Op::Joint(j));
        for ch in chans {
            let axis = ch.axis() as u8;
            ops.push(if ch.is_rotation() { Op::Rot { axis, col: ncol } } else { Op::Pos { axis, col: ncol } });
            ncol += 1;
        }
    }
    (ops, ncol)
}

/// The frame rows' reader: a byte position and its line, for the errors.
struct RowScan<'a> {
    b: &'a [u8],
    i: usize,
    line: usize,
    path: &'a Path,
}

impl<'a> RowScan<'a> {
    /// Just past the end of the `Frame Time:` line.
    fn after_header(c: &Cursor<'a>) -> Self {
        let mut s = RowScan { b: c.b, i: c.pos, line: c.line, path: c.path };
        if s.i < s.b.len() && s.b[s.i] == b'\n' {
            s.i += 1;
            s.line += 1;
        }
        s
    }

    fn err(&self, msg: impl Into<String>) -> ParseError {
        ParseError::syntax(self.path, self.line, msg)
    }

    #[inline(always)]
    fn skip_blank_lines(&mut self) {
        let (b, n) = (self.b, self.b.len());
        loop {
            let mut k = self.i;
            while k < n && is_blank(b[k]) {
                k += 1;
            }
            if k < n && b[k] == b'\n' {
                self.i = k + 1;
                self.line += 1;
            } else {
                self.i = k;
                return;
            }
        }
    }

    /// Frame `f`'s values into `row` (exactly `row.len()` of them), then
    /// past its newline.
    #[inline(always)]
    fn row(&mut self, f: usize, row: &mut [f64]) -> Result<(), ParseError> {
        let (b, n, ncol) = (self.b, self.b.len(), row.len());
        let mut i = self.i;
        let mut k = 0usize;
        loop {
            while i < n && is_blank(b[i]) {
                i += 1;
            }
            if i >= n || b[i] == b'\n' {
                break;
            }
            match scan_f64(b, i) {
                Some((v, end)) if end == n || b[end].is_ascii_whitespace() => {
                    if k == ncol {
                        return Err(
                            self.err(format!("frame {f} has more than the {ncol} values the hierarchy declares"))
                        );
                    }
                    row[k] = v;
                    k += 1;
                    i = end;
                }
                _ => {
                    let msg = scan_number(b, i).err().unwrap_or_default();
                    return Err(self.err(format!("frame {f}: expected a number, found {msg}")));
                }
            }
        }
        if k < ncol {
            return Err(
                self.err(format!("short row: frame {f} has {k} values, the hierarchy declares {ncol} channels"))
            );
        }
        self.i = i;
        if i < n {
            self.i += 1; // the newline
            self.line += 1;
        }
        Ok(())
    }

    /// Steps over the whitespace after the last frame: true when nothing
    /// else follows.
    fn only_whitespace_left(&mut self) -> bool {
        let (b, n) = (self.b, self.b.len());
        while self.i < n && b[self.i].is_ascii_whitespace() {
            if b[self.i] == b'\n' {
                self.line += 1;
            }
            self.i += 1;
        }
        self.i == n
    }
}

/// Space, tab or CR, as one bit test: a chain of compares was compiled to
/// a jump table, an indirect branch per byte in the hot loops.
#[inline(always)]
pub(crate) fn is_blank(c: u8) -> bool {
    const SET: u64 = 1 << b' ' | 1 << b'\t' | 1 << b'\r';
    c < 64 && SET >> c & 1 != 0
}

/// An upper bound on the number of rows `len` bytes can hold (each value
/// takes at least two bytes: a digit and a separator).
fn text_rows_bound(len: usize, ncol: usize) -> usize {
    len / (2 * ncol.max(1)) + 1
}

#[cfg(test)]
fn axis_quat(axis: u8, deg: f64) -> DQuat {
    let (s, c) = (deg.to_radians() * 0.5).sin_cos();
    match axis {
        0 => DQuat::from_xyzw(s, 0.0, 0.0, c),
        1 => DQuat::from_xyzw(0.0, s, 0.0, c),
        _ => DQuat::from_xyzw(0.0, 0.0, s, c),
    }
}

/// `q · R_axis(deg)`, written out for a single-axis right factor (half the
/// multiplications of a general quaternion product).
#[inline]
pub(crate) fn mul_axis(q: DQuat, axis: u8, deg: f64) -> DQuat {
    mul_axis_rad(q, axis, deg.to_radians())
}

/// [`mul_axis`] with the angle in radians.
#[inline]
pub(crate) fn mul_axis_rad(q: DQuat, axis: u8, rad: f64) -> DQuat {
    let (s, c) = (rad * 0.5).sin_cos();
    let (x, y, z, w) = (q.x, q.y, q.z, q.w);
    match axis {
        0 => DQuat::from_xyzw(w * s + x * c, y * c + z * s, z * c - y * s, w * c - x * s),
        1 => DQuat::from_xyzw(x * c - z * s, w * s + y * c, z * c + x * s, w * c - y * s),
        _ => DQuat::from_xyzw(x * c + y * s, y * c - x * s, w * s + z * c, w * c - z * s),
    }
}

#[inline]
fn apply_ops(ops: &[Op], joints: &[Joint], row: &[f64], rot: &mut Vec<DQuat>, trans: &mut Vec<DVec3>) {
    let mut q = DQuat::IDENTITY;
    let mut t = DVec3::ZERO;
    let mut started = false;
    for op in ops {
        match *op {
            Op::Joint(j) => {
                if started {
                    rot.push(q);
                    trans.push(t);
                }
                started = true;
                q = DQuat::IDENTITY;
                t = joints[j].offset;
            }
            // First channel outermost: append each later rotation on the right.
            Op::Rot { axis, col } => q = mul_axis(q, axis, row[col]),
            Op::Pos { axis, col } => t[axis as usize] = row[col],
        }
    }
    if started {
        rot.push(q);
        trans.push(t);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scan_f64_equals_std_parse() {
        let cases = [
            "0",
            "-0",
            "1",
            "-1.5",
            "+2.25",
            "1e5",
            "1E-5",
            "-5.51765e-07",
            "1.87007e-05",
            "123456789012345678901234",
            "0.1",
            "0.3",
            "3.141592653589793",
            "1e-320",
            "4.9e-324",
            "1.7976931348623157e308",
            "9007199254740993",
            "0.000000000000000000000000001",
            "123.456e-3",
            "1.",
            ".5",
            "7.62852e-016",
            "-1.6201e-014",
            "2.2250738585072014e-308",
            "1e22",
            "1e23",
            "8.98455",
        ];
        for s in cases {
            let (v, end) = scan_f64(s.as_bytes(), 0).unwrap_or_else(|| panic!("{s}"));
            assert_eq!(end, s.len(), "{s}");
            assert_eq!(v.to_bits(), s.parse::<f64>().unwrap().to_bits(), "{s}");
        }
        for bad in ["", "-", ".", "e5", "1e", "1e+", "nan", "inf", "abc"] {
            assert!(scan_f64(bad.as_bytes(), 0).map(|(_, e)| e == bad.len()) != Some(true), "{bad}");
        }
        assert!(scan_number(b"1e999", 0).is_err());
        assert!(scan_number(b"1.2.3", 0).is_err());
        assert!(scan_number(b"12abc", 0).is_err());
    }

    #[test]
    fn scan_f64_random_against_std() {
        let mut rng = motion_model::rng::SplitMix64::new(7);
        for _ in 0..20000 {
            let v = (rng.f64() - 0.5) * 10f64.powi(rng.below(40) as i32 - 20);
            for s in [format!("{v}"), format!("{v:e}"), format!("{v:.6}"), format!("{v:.3e}")] {
                let (got, _) = scan_f64(s.as_bytes(), 0).unwrap();
                assert_eq!(got.to_bits(), s.parse::<f64>().unwrap().to_bits(), "{s}");
            }
        }
    }

    #[test]
    fn digit_run_equals_the_digit_loop() {
        // Digit runs of every length up to 30, followed by every kind of
        // byte and at every distance from the end of the input.
        let mut rng = motion_model::rng::SplitMix64::new(11);
        for len in 0..30 {
            for _ in 0..200 {
                let mut t: Vec<u8> = (0..len).map(|_| b'0' + rng.below(10) as u8).collect();
                let after = rng.below(256) as u8;
                let tail = rng.below(12);
                t.push(after);
                t.extend((0..tail).map(|_| rng.below(256) as u8));
                let start = rng.below(3) as u64;
                let (mut want, mut k) = (start, 0);
                while k < t.len() && t[k].is_ascii_digit() {
                    want = want.wrapping_mul(10).wrapping_add((t[k] - b'0') as u64);
                    k += 1;
                }
                assert_eq!(digit_run(&t, 0, start), (want, k), "{t:?}");
            }
        }
    }

    #[test]
    fn scan_f64_inside_longer_input() {
        let mut rng = motion_model::rng::SplitMix64::new(13);
        for _ in 0..20000 {
            let v = (rng.f64() - 0.5) * 10f64.powi(rng.below(40) as i32 - 20);
            for s in [format!("{v}"), format!("{v:e}"), format!("{v:.6}"), format!("{v:.3e}")] {
                let t = format!("{s} 12345678.9\r\n");
                let (got, end) = scan_f64(t.as_bytes(), 0).unwrap();
                assert_eq!((got.to_bits(), end), (s.parse::<f64>().unwrap().to_bits(), s.len()), "{s}");
            }
        }
    }

    const MIXED: &str = "HIERARCHY\r\nROOT mixamorig:Hips\r\n{\r\n\tOFFSET 1 2 3\r\n\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\r\n\tJOINT Spine.001\r\n\t{\r\n\t\tOFFSET 0 10 0\r\n\t\tCHANNELS 3 Xrotation Yrotation Zrotation\r\n\t\tEnd Site\r\n\t\t{\r\n\t\t\tOFFSET 0 5 0\r\n\t\t}\r\n\t}\r\n\tJOINT Leg\r\n\t{\r\n\t\tOFFSET 2 0 0\r\n\t\tCHANNELS 6 Yrotation Xposition Yposition Zposition Xrotation Zrotation\r\n\t\tEnd Site\r\n\t\t{\r\n\t\t\tOFFSET 0 -5 0\r\n\t\t}\r\n\t}\r\n}\r\nMOTION\r\nFrames:\t2\r\nFrame Time:\t0.008333333\r\n1 2 3 0 0 0 0 0 0 0 0 0 0 0 0\r\n10 20 30 90 0 0 1e1 0 0 0 3.5 -7 45 0 0";

    #[test]
    fn end_sites_of_one_joint_are_numbered_in_linear_time() {
        // 20 000 End Sites: instant counted, seconds when each searched
        // every joint read before it.
        let n = 20_000;
        let site = "End Site\n{\nOFFSET 0 1 0\n}\n";
        let text = format!(
            "HIERARCHY\nROOT Hips\n{{\nOFFSET 0 0 0\nCHANNELS 3 Xposition Yposition Zposition\n{}}}\nMOTION\nFrames: 1\nFrame Time: 0.1\n0 0 0\n",
            site.repeat(n)
        );
        let clip = parse_bvh(text.as_bytes(), Path::new("e.bvh")).unwrap();
        let names: Vec<_> = clip.skeleton.joints.iter().map(|j| j.name.as_str()).collect();
        assert_eq!(names[..3], ["Hips", "Hips_End", "Hips_End2"]);
        assert_eq!(names.last(), Some(&"Hips_End20000"));
    }

    #[test]
    fn mixed_orders_six_channels_crlf_tabs_no_final_newline() {
        let b = parse_bvh_full(MIXED.as_bytes(), Path::new("m.bvh")).unwrap();
        let clip = &b.clip;
        let names: Vec<_> = clip.skeleton.joints.iter().map(|j| j.name.as_str()).collect();
        assert_eq!(names, ["mixamorig:Hips", "Spine.001", "Spine.001_End", "Leg", "Leg_End"]);
        assert_eq!(clip.frames, 2);
        assert!((clip.fps - 120.0).abs() < 1e-4);
        assert_eq!(b.channels[3][0], Channel::Yrotation);
        // Frame 1, Hips: Zrotation 90 → quarter turn about z.
        let (q, t) = clip.local(1, 0);
        assert!(q.abs_diff_eq(DQuat::from_rotation_z(90f64.to_radians()), 1e-12));
        assert_eq!(t, DVec3::new(10.0, 20.0, 30.0));
        // Spine: Xrotation 10 (written 1e1), then Y 0, Z 0.
        assert!(clip.local(1, 1).0.abs_diff_eq(DQuat::from_rotation_x(10f64.to_radians()), 1e-12));
        // Leg (Yrot Xpos Ypos Zpos Xrot Zrot = 0 3.5 -7 45 0 0): the
        // position channels replace the offset.
        let (q, t) = clip.local(1, 3);
        assert_eq!(t, DVec3::new(3.5, -7.0, 45.0));
        assert!(q.abs_diff_eq(DQuat::IDENTITY, 1e-12));
        // End sites keep their offsets and identity rotation.
        assert_eq!(clip.local(1, 4), (DQuat::IDENTITY, DVec3::new(0.0, -5.0, 0.0)));
    }

    #[test]
    fn a_byte_order_mark_before_the_hierarchy_is_skipped() {
        let plain = parse_bvh_full(MIXED.as_bytes(), Path::new("m.bvh")).unwrap().clip;
        let marked = [b"\xEF\xBB\xBF".as_slice(), MIXED.as_bytes()].concat();
        assert_eq!(parse_bvh_full(&marked, Path::new("m.bvh")).unwrap().clip, plain);
        // Only at the start, and the lines count as before.
        let e = parse_bvh(MIXED.replace("MOTION", "\u{feff}MOTION").as_bytes(), Path::new("m.bvh")).unwrap_err();
        assert!(e.to_string().starts_with("m.bvh:25: "), "{e}");
    }

    #[test]
    fn mul_axis_equals_the_general_product() {
        let q = DQuat::from_xyzw(0.1, -0.7, 0.3, 0.6).normalize();
        for axis in 0..3u8 {
            for deg in [-170.0, -30.0, 0.0, 12.5, 90.0, 179.0] {
                let want = q * axis_quat(axis, deg);
                assert!(mul_axis(q, axis, deg).abs_diff_eq(want, 1e-15), "{axis} {deg}");
            }
        }
    }

    #[test]
    fn channel_order_is_first_outermost() {
        let text = "HIERARCHY\nROOT A\n{\nOFFSET 0 0 0\nCHANNELS 3 Zrotation Xrotation Yrotation\n}\nMOTION\nFrames: 1\nFrame Time: 1\n30 40 50\n";
        let clip = parse_bvh(text.as_bytes(), Path::new("a.bvh")).unwrap();
        let want = DQuat::from_rotation_z(30f64.to_radians())
            * DQuat::from_rotation_x(40f64.to_radians())
            * DQuat::from_rotation_y(50f64.to_radians());
        assert!(clip.local(0, 0).0.abs_diff_eq(want, 1e-12));
        // Root without position channels sits at its offset.
        assert_eq!(clip.local(0, 0).1, DVec3::ZERO);
    }

    fn err_line(text: &str) -> (usize, String) {
        let e = parse_bvh(text.as_bytes(), Path::new("bad.bvh")).unwrap_err();
        let msg = e.to_string();
        assert!(msg.starts_with("bad.bvh:"), "{msg}");
        (e.line().expect("a line"), msg)
    }

    const HEAD: &str = "HIERARCHY\nROOT A\n{\nOFFSET 0 0 0\nCHANNELS 3 Zrotation Xrotation Yrotation\n}\nMOTION\n";

    #[test]
    fn motion_errors_name_the_line() {
        let (l, m) = err_line(&format!("{HEAD}Frames: 3\nFrame Time: 1\n1 2 3\n4 5 6\n"));
        assert_eq!(l, 12, "{m}");
        assert!(m.contains("file ends after 2 frame rows"), "{m}");
        let (l, m) = err_line(&format!("{HEAD}Frames: 1\nFrame Time: 1\n1 2 3\n4 5 6\n"));
        assert_eq!(l, 11, "{m}");
        assert!(m.contains("more frame rows"), "{m}");
        let (l, m) = err_line(&format!("{HEAD}Frames: 2\nFrame Time: 1\n1 2 3\n4 5\n"));
        assert_eq!(l, 11, "{m}");
        assert!(m.contains("short row"), "{m}");
        let (l, m) = err_line(&format!("{HEAD}Frames: 2\nFrame Time: 1\n1 2 3\n4 5 6 7\n"));
        assert_eq!(l, 11, "{m}");
        let (l, m) = err_line(&format!("{HEAD}Frames: 2\nFrame Time: 1\n1 nan 3\n4 5 6\n"));
        assert_eq!(l, 10, "{m}");
        assert!(m.contains("'nan'"), "{m}");
        let (l, _) = err_line(&format!("{HEAD}Frames: 2\nFrame Time: 1\n1 2 3\n4 -inf 6\n"));
        assert_eq!(l, 11);
        let (l, m) = err_line(&format!("{HEAD}Frames: 0\nFrame Time: 1\n"));
        assert_eq!(l, 8, "{m}");
        let (l, _) = err_line(&format!("{HEAD}Frames: 1\nFrame Time: 0\n1 2 3\n"));
        assert_eq!(l, 9);
        for absurd in ["1e-308", "1e-6", "5000"] {
            let (l, m) = err_line(&format!("{HEAD}Frames: 1\nFrame Time: {absurd}\n1 2 3\n"));
            assert_eq!(l, 9, "{m}");
            assert!(m.contains("frame rate must lie in"), "{m}");
        }
    }

    #[test]
    fn hierarchy_errors_name_the_line() {
        let (l, m) =
            err_line("HIERARCHY\nROOT A\n{\nOFFSET 0 0 0\nCHANNELS 3 Zrotation Xrotation\nJOINT B\n{\n}\n}\nMOTION\n");
        assert_eq!(l, 5, "{m}");
        let (l, m) = err_line("HIERARCHY\nROOT A\n{\nOFFSET 0 zero 0\n}\nMOTION\n");
        assert_eq!(l, 4, "{m}");
        let (l, m) = err_line("HIERARCHY\nROOT A\n{\nOFFSET 0 0 0\n");
        assert_eq!(l, 5, "{m}");
        assert!(m.contains("missing MOTION"), "{m}");
        let (l, m) = err_line("HIERARCHY\nROOT A\n{\nOFFSET 0 0 0\nMOTION\nFrames: 1\n");
        assert_eq!(l, 5, "{m}");
        let (l, _) = err_line("ROOT A\n");
        assert_eq!(l, 1);
        let (l, m) = err_line("HIERARCHY\nROOT A\n{\nCHANNELS 2 Xrotation Wrotation\n}\nMOTION\n");
        assert_eq!(l, 4, "{m}");
    }
}
