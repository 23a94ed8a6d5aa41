//! Why the kernel is written with intrinsics: the same tile (8 rows × 16
//! columns of squared frame distances, the dimensions summed in order) in
//! plain Rust, vectorised by the compiler and dispatched at run time by the
//! `multiversion` crate, timed against the crate's hand-written AVX-512 and
//! AVX2 paths on the same sequences. Both give the same bits (checked
//! here); the figure is the tiles per second alone.
//!
//! ```text
//! cargo run --release -p elastic --example simd_choice
//! ```

use elastic::kernel::{tile_on, Path, TILE};
use elastic::Seq;
use multiversion::multiversion;
use std::time::Instant;

/// 8 rows of `a` (row-major, `dim` wide) against `lp` columns (`cols`,
/// dimension-major, `lp` a multiple of 16): `out[r * lp + j]`.
#[multiversion(targets("x86_64+avx512f+avx2+fma", "x86_64+avx2+fma", "aarch64+neon"))]
fn tile_portable(a: &[f32], dim: usize, cols: &[f32], lp: usize, out: &mut [f32]) {
    for j in (0..lp).step_by(16) {
        let mut acc = [[0.0f32; 16]; 8];
        for k in 0..dim {
            let y: &[f32; 16] = cols[k * lp + j..k * lp + j + 16].try_into().unwrap();
            for (r, row) in acc.iter_mut().enumerate() {
                let x = a[r * dim + k];
                for (v, &c) in row.iter_mut().zip(y) {
                    let d = x - c;
                    *v = d.mul_add(d, *v);
                }
            }
        }
        for (r, row) in acc.iter().enumerate() {
            out[r * lp + j..r * lp + j + 16].copy_from_slice(row);
        }
    }
}

fn main() {
    let mut rng = motion_model::rng::SplitMix64::new(3);
    let dim = 51;
    println!("8-row tiles of squared distances, {dim} dims, cells per second (best of 7):");
    for len in [16usize, 48, 144] {
        let mk = |rng: &mut motion_model::rng::SplitMix64| {
            let rows: Vec<Vec<f64>> = (0..len).map(|_| (0..dim).map(|_| rng.normal()).collect()).collect();
            Seq::from_rows(&rows)
        };
        let seqs: Vec<Seq> = (0..16).map(|_| mk(&mut rng)).collect();
        // The portable version reads the same values in its own layout.
        let rows: Vec<Vec<f32>> =
            seqs.iter().map(|s| (0..len).flat_map(|i| s.row(i).to_vec()).collect::<Vec<f32>>()).collect();
        let cols: Vec<Vec<f32>> = rows
            .iter()
            .map(|r| (0..dim).flat_map(|k| (0..len).map(move |j| r[j * dim + k])).collect::<Vec<f32>>())
            .collect();
        let cells = (16 * 16 * len * len) as f64;
        let mut out = vec![0.0f32; TILE * len];
        let mut check = vec![0.0f32; TILE * len];
        let time = |f: &mut dyn FnMut()| {
            (0..7)
                .map(|_| {
                    let t = Instant::now();
                    f();
                    t.elapsed().as_secs_f64()
                })
                .fold(f64::INFINITY, f64::min)
        };
        let portable = time(&mut || {
            for a in &rows {
                for b in &cols {
                    for i0 in (0..len).step_by(TILE) {
                        tile_portable(&a[i0 * dim..], dim, b, len, &mut out);
                    }
                }
            }
        });
        print!("  {len:>3} × {len:<3} frames: multiversion (portable) {:.3e}", cells / portable);
        for path in [Path::Avx512, Path::Avx2] {
            if !path.available() {
                print!(", {path} not run ({})", path.missing().unwrap_or(""));
                continue;
            }
            let t = time(&mut || {
                for a in &seqs {
                    for b in &seqs {
                        for i0 in (0..len).step_by(TILE) {
                            tile_on(path, false, a, i0, TILE, b, &mut check);
                        }
                    }
                }
            });
            print!(", hand-written {path} {:.3e}", cells / t);
        }
        println!();
        // Same bits.
        tile_portable(&rows[1][..], dim, &cols[2], len, &mut out);
        tile_on(Path::best(), false, &seqs[1], 0, TILE, &seqs[2], &mut check);
        assert!(out.iter().zip(&check).all(|(x, y)| x.to_bits() == y.to_bits()), "portable tile differs");
    }
}
