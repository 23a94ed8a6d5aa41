fn main() {
    eprintln!("mocap-parse: not built yet");
    std::process::exit(1);
}
