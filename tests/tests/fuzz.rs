//! The fuzz targets of `fuzz/` on stable Rust, as a normal test: every
//! seed of `fuzz/corpus/<target>/` and a fixed number of random mutations
//! of each run through the target under `catch_unwind`; a panic fails the
//! test, showing the input. Deterministic (seeded) and cheap; `cargo +nightly
//! fuzz run <target>` explores further from the same seeds.

#[path = "../../fuzz/targets.rs"]
mod targets;

use motion_model::rng::SplitMix64;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::Path;
use std::sync::Mutex;

/// Mutations per seed.
const MUTATIONS: usize = 1000;

/// Tokens the parsers treat specially, spliced in by the mutator.
const TOKENS: &[&str] = &[
    "1e308",
    "-1e308",
    "1e-308",
    "nan",
    "inf",
    "0",
    "-0",
    "99999999999",
    "4294967296",
    "{",
    "}",
    "\n",
    "\r\n",
    ":",
    " ",
    "\t",
    "ROOT",
    "JOINT",
    "End Site",
    "OFFSET",
    "CHANNELS 3 Xrotation Yrotation Zrotation",
    "MOTION",
    "Frames: 1000000000",
    "Frame Time: 0",
    ":bonedata",
    ":hierarchy",
    "begin",
    "end",
    "root",
    "dof rx ry rz",
    "length -1",
    "\"",
    ",",
    "\u{feff}",
    "\u{1b}[2J",
    "\"fps\":1e308",
    "\"frames\":0",
    "[[1e300]]",
];

/// Numbers that have broken the stages (overflow, zero, huge counts).
const NUMBERS: &[&str] = &["1e308", "-1e308", "1e-308", "1e30", "-0", "0", "4294967297", "1e-5", "123456789"];

/// Replaces the number around `at` (if any) by one of [`NUMBERS`]: the
/// structure of the file survives, so the value reaches the later stages.
fn swap_number(v: &mut Vec<u8>, at: usize, rng: &mut SplitMix64) {
    let is_num = |c: u8| c.is_ascii_digit() || c == b'.' || c == b'-' || c == b'e';
    let (mut a, mut b) = (at.min(v.len()), at.min(v.len()));
    while a > 0 && is_num(v[a - 1]) {
        a -= 1;
    }
    while b < v.len() && is_num(v[b]) {
        b += 1;
    }
    if a < b {
        v.splice(a..b, NUMBERS[rng.below(NUMBERS.len())].bytes());
    }
}

fn mutate(seed: &[u8], rng: &mut SplitMix64) -> Vec<u8> {
    let mut v = seed.to_vec();
    for _ in 0..1 + rng.below(4) {
        let at = rng.below(v.len() + 1);
        match rng.below(9) {
            6..=8 => swap_number(&mut v, at, rng),
            0 if !v.is_empty() => {
                let i = at.min(v.len() - 1);
                v[i] ^= 1 << rng.below(8);
            }
            1 => {
                let t = TOKENS[rng.below(TOKENS.len())];
                v.splice(at..at, t.bytes());
            }
            2 => {
                let end = (at + 1 + rng.below(64)).min(v.len());
                v.drain(at.min(end)..end);
            }
            3 => {
                let end = (at + 1 + rng.below(256)).min(v.len());
                let piece = v[at.min(end)..end].to_vec();
                v.splice(at..at, piece);
            }
            4 => v.truncate(at),
            _ => v.insert(at, rng.below(256) as u8),
        }
    }
    v
}

fn shown(input: &[u8]) -> String {
    let text = String::from_utf8_lossy(&input[..input.len().min(300)]).into_owned();
    format!("{text:?}{}", if input.len() > 300 { " …" } else { "" })
}

#[test]
fn fuzz_targets_survive_their_seeds_and_mutations() {
    // Panics are expected to be caught here; keep their messages for the
    // report instead of printing each (this test binary has only this test).
    static LAST: Mutex<String> = Mutex::new(String::new());
    std::panic::set_hook(Box::new(|info| *LAST.lock().unwrap() = info.to_string()));
    let corpus = Path::new(env!("CARGO_MANIFEST_DIR")).join("../fuzz/corpus");
    let mut failures = Vec::new();
    let mut runs = 0;
    for (name, target) in targets::TARGETS {
        let mut seeds: Vec<_> = std::fs::read_dir(corpus.join(name))
            .unwrap_or_else(|e| panic!("fuzz/corpus/{name}: {e}"))
            .map(|e| e.unwrap().path())
            .filter(|p| p.file_name().is_some_and(|n| n.to_string_lossy().starts_with("seed-")))
            .collect();
        seeds.sort();
        assert!(!seeds.is_empty(), "fuzz/corpus/{name} has no seed-* files");
        let mut rng = SplitMix64::new(12);
        for seed in seeds {
            let seed = std::fs::read(&seed).unwrap();
            let inputs = std::iter::once(seed.clone()).chain((0..MUTATIONS).map(|_| mutate(&seed, &mut rng)));
            for input in inputs {
                runs += 1;
                if catch_unwind(AssertUnwindSafe(|| target(&input))).is_err() {
                    failures.push(format!("{name}: {}\n  on {}", LAST.lock().unwrap(), shown(&input)));
                }
            }
        }
    }
    let _ = std::panic::take_hook();
    assert!(
        failures.is_empty(),
        "{} of {runs} inputs panicked:\n{}",
        failures.len(),
        failures[..failures.len().min(5)].join("\n")
    );
}
