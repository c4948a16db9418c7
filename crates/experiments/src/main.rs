//! The `experiments` binary: the library's command line with the workspace's codecs.

fn main() -> std::process::ExitCode {
    experiments::main_with(experiments::codecs::registry())
}
