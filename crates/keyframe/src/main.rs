fn main() {
    eprintln!("keyframe: not built yet");
    std::process::exit(1);
}
