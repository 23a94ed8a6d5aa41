//! Tells the tests whether this machine runs the scan's AVX lanes, so that
//! the test comparing them with SSE shows as ignored, with the reason, on
//! a CPU without AVX instead of passing silently
//! (`#[cfg_attr(cpu_lacks_avx, ignore = "CPU lacks avx")]`). Only tests read
//! the flag; the library picks its lanes at run time.

fn main() {
    println!("cargo::rerun-if-changed=build.rs");
    println!("cargo::rustc-check-cfg=cfg(cpu_lacks_avx)");
    // The tests run where they are built.
    let native = std::env::var("CARGO_CFG_TARGET_ARCH").unwrap_or_default() == std::env::consts::ARCH;
    if !(native && host_has_avx()) {
        println!("cargo::rustc-cfg=cpu_lacks_avx");
    }
}

fn host_has_avx() -> bool {
    #[cfg(target_arch = "x86_64")]
    return std::arch::is_x86_feature_detected!("avx");
    #[cfg(not(target_arch = "x86_64"))]
    return false;
}
