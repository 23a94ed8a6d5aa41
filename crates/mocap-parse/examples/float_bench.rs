//! The BVH reader's number scanner (`bvh::scan_f64`, with its eight-digit
//! word steps) against the float parsers of crates.io and the standard
//! library, on the numbers of real BVH files: MB/s of MOTION text for each,
//! on the same input, and a check that all give the same values bit for bit.
//!
//! ```text
//! cargo run --release -p mocap-parse --example float_bench -- ../shared/data/bandai-namco-1 ../shared/data/bvh-zoo
//! ```
//!
//! Each folder is one workload: the text after the `Frame Time:` line of
//! every `.bvh` under it, read into memory first. Every parser walks the
//! same buffer: skip whitespace, parse the number there, go on after it
//! (the standard library's `str::parse` needs the token's end and UTF-8
//! first, as the reader would give it). The passes of the parsers are
//! interleaved (A B C D, A B C D, …) and the best pass of each is kept, in
//! wall time and in the CPU time of this thread (Linux schedstat), since a
//! shared machine's wall time counts other jobs too. The results are in
//! docs/mocap-parse.md.

use std::path::{Path, PathBuf};
use std::time::Instant;

const PASSES: usize = 15;

fn ours(b: &[u8], i: usize) -> Option<(f64, usize)> {
    mocap_parse::bvh::scan_f64(b, i)
}

fn fast_float2(b: &[u8], i: usize) -> Option<(f64, usize)> {
    fast_float2::parse_partial::<f64, _>(&b[i..]).ok().map(|(v, n)| (v, i + n))
}

fn lexical(b: &[u8], i: usize) -> Option<(f64, usize)> {
    lexical_core::parse_partial::<f64>(&b[i..]).ok().map(|(v, n)| (v, i + n))
}

fn std_parse(b: &[u8], i: usize) -> Option<(f64, usize)> {
    let end = b[i..].iter().position(|c| c.is_ascii_whitespace()).map_or(b.len(), |k| i + k);
    let v = std::str::from_utf8(&b[i..end]).ok()?.parse::<f64>().ok()?;
    Some((v, end))
}

const PARSERS: [&str; 4] = ["mocap-parse scan_f64", "fast-float2", "lexical-core", "str::parse"];

/// Walks every number of `buf` with parser `p` of [`PARSERS`], handing each
/// value to `each`. Each parser's loop is compiled on its own, with the
/// parser inlined where the compiler wants, as in the reader.
fn walk(buf: &[u8], p: usize, each: impl FnMut(f64)) {
    match p {
        0 => walk_with(buf, ours, each),
        1 => walk_with(buf, fast_float2, each),
        2 => walk_with(buf, lexical, each),
        _ => walk_with(buf, std_parse, each),
    }
}

#[inline(always)]
fn walk_with(buf: &[u8], scan: impl Fn(&[u8], usize) -> Option<(f64, usize)>, mut each: impl FnMut(f64)) {
    let mut i = 0;
    loop {
        while i < buf.len() && buf[i].is_ascii_whitespace() {
            i += 1;
        }
        if i == buf.len() {
            return;
        }
        let (v, end) = scan(buf, i).unwrap_or_else(|| panic!("no number at byte {i}"));
        each(v);
        i = end;
    }
}

/// The MOTION numbers of every BVH under `dir`, one buffer.
fn motion_text(dir: &Path) -> (Vec<u8>, usize) {
    let files: Vec<PathBuf> = mocap_parse::cli::collect_inputs(&[dir.to_path_buf()])
        .unwrap_or_else(|e| panic!("{e}"))
        .into_iter()
        .filter(|f| f.extension().is_some_and(|e| e.eq_ignore_ascii_case("bvh")))
        .collect();
    let mut buf = Vec::new();
    for f in &files {
        let text = std::fs::read(f).unwrap();
        let at = text.windows(11).position(|w| w == b"Frame Time:").unwrap_or_else(|| panic!("{}", f.display()));
        let line_end = text[at..].iter().position(|&c| c == b'\n').map_or(text.len(), |k| at + k);
        buf.extend_from_slice(&text[line_end..]);
        buf.push(b'\n');
    }
    (buf, files.len())
}

fn thread_cpu_s() -> f64 {
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .ok()
        .and_then(|s| s.split_whitespace().next().and_then(|v| v.parse::<f64>().ok()))
        .map_or(0.0, |ns| ns * 1e-9)
}

fn cpu_name() -> String {
    std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .map(|l| l.split(':').nth(1).unwrap_or("").trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into())
}

fn main() {
    let dirs: Vec<PathBuf> = std::env::args().skip(1).map(PathBuf::from).collect();
    assert!(!dirs.is_empty(), "usage: float_bench DIR…");
    println!("CPU: {}, one thread, best of {PASSES} interleaved passes", cpu_name());
    println!("| data | MB | numbers | {} |", PARSERS.map(|n| format!("{n} MB/s (per CPU-s)")).join(" | "));
    println!("|---|---|---|{}", "---|".repeat(PARSERS.len()));
    for dir in &dirs {
        let (buf, files) = motion_text(dir);
        let mut reference = Vec::new();
        walk(&buf, 0, |v| reference.push(v.to_bits()));
        for (p, name) in PARSERS.iter().enumerate().skip(1) {
            let mut k = 0;
            walk(&buf, p, |v| {
                assert_eq!(v.to_bits(), reference[k], "{name}: number {k} of {} differs", dir.display());
                k += 1;
            });
            assert_eq!(k, reference.len(), "{name}: count");
        }
        // A pass of at least 32 MB: the kernel's CPU-time count is too
        // coarse for a few milliseconds.
        let reps = (32e6 / buf.len() as f64).ceil().max(1.0) as usize;
        let mut best = [(f64::INFINITY, f64::INFINITY); PARSERS.len()];
        for _ in 0..PASSES {
            for p in 0..PARSERS.len() {
                let (t, c) = (Instant::now(), thread_cpu_s());
                let mut sum = 0u64;
                for _ in 0..reps {
                    walk(&buf, p, |v| sum = sum.wrapping_add(v.to_bits()));
                }
                std::hint::black_box(sum);
                best[p].0 = best[p].0.min(t.elapsed().as_secs_f64());
                best[p].1 = best[p].1.min(thread_cpu_s() - c);
            }
        }
        let mb = buf.len() as f64 / 1e6;
        let pass_mb = mb * reps as f64;
        let cells: Vec<String> =
            best.iter().map(|&(w, c)| format!("{:.0} ({:.0})", pass_mb / w, pass_mb / c)).collect();
        let name = dir.file_name().map_or_else(|| dir.display().to_string(), |n| n.to_string_lossy().into_owned());
        println!("| {name} ({files} files) | {mb:.1} | {} | {} |", reference.len(), cells.join(" | "));
    }
}
