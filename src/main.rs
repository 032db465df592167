fn main() {
    std::process::exit(steertune::cli::main_with_args(std::env::args_os()));
}
