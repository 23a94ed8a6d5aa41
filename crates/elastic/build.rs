//! Whether the compiler has the AVX-512 intrinsics, and tells the tests
//! which kernel paths this machine runs, so that a path the
//! CPU lacks shows as ignored, with the reason, instead of passing silently
//! (`#[cfg_attr(cpu_lacks_avx512, ignore = "CPU lacks avx512f")]`). Only
//! tests read these flags; the library picks its path at run time.

fn main() {
    println!("cargo::rerun-if-changed=build.rs");
    // AVX-512 intrinsics and target features are stable since Rust 1.89;
    // the workspace supports older compilers, which build without that path.
    println!("cargo::rustc-check-cfg=cfg(avx512_intrinsics)");
    let avx512_intrinsics = rustc_minor().is_some_and(|m| m >= 89);
    if avx512_intrinsics {
        println!("cargo::rustc-cfg=avx512_intrinsics");
    }
    let flags = [("cpu_lacks_avx512", "avx512f"), ("cpu_lacks_avx2", "avx2"), ("cpu_lacks_neon", "neon")];
    let target = std::env::var("CARGO_CFG_TARGET_ARCH").unwrap_or_default();
    // The tests run where they are built, or under an emulator of the
    // target (aarch64 under qemu, say), which has what the target has.
    let native = target == std::env::consts::ARCH;
    for (flag, feature) in flags {
        println!("cargo::rustc-check-cfg=cfg({flag})");
        let runs = match feature {
            "neon" => target == "aarch64",
            "avx512f" => avx512_intrinsics && target == "x86_64" && native && host_has(feature),
            _ => target == "x86_64" && native && host_has(feature),
        };
        if !runs {
            println!("cargo::rustc-cfg={flag}");
        }
    }
}

/// The minor version of the compiler that builds the crate (`rustc 1.95.0`
/// → 95).
fn rustc_minor() -> Option<u32> {
    let rustc = std::env::var_os("RUSTC").unwrap_or_else(|| "rustc".into());
    let out = std::process::Command::new(rustc).arg("--version").output().ok()?;
    let text = String::from_utf8(out.stdout).ok()?;
    text.split_whitespace().nth(1)?.split('.').nth(1)?.parse().ok()
}

fn host_has(feature: &str) -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        match feature {
            "avx512f" => std::arch::is_x86_feature_detected!("avx512f") && host_has("avx2"),
            "avx2" => std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma"),
            _ => false,
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        let _ = feature;
        false
    }
}
