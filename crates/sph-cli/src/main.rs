//! The `sph` command; all logic lives in the `sph_cli` library.
fn main() -> std::process::ExitCode {
    sph_cli::main()
}
