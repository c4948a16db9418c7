//! `experiments` with one more codec: what a user's own binary looks like.

fn main() -> std::process::ExitCode {
    experiments::main_with(external_codec::registry())
}
