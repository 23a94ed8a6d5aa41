fn main() {
    eprintln!("nncluster: not built yet");
    std::process::exit(1);
}
