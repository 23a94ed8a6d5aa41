fn main() {
    eprintln!("elastic: not built yet");
    std::process::exit(1);
}
