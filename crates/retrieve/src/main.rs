fn main() {
    eprintln!("retrieve: not built yet");
    std::process::exit(1);
}
