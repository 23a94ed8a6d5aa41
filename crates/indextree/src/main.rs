fn main() {
    eprintln!("indextree: not built yet");
    std::process::exit(1);
}
