//! For tests that need a wgpu adapter (this crate's and other crates' of the workspace):
//! they run where an adapter exists; where none does they pass after one line on stderr
//! saying that the GPU tests did not run and why, except under CI (`CI` set to anything but
//! empty, `0` or `false`), where a missing adapter fails them.
//!
//! ```no_run
//! // in a #[test] function:
//! let Some(renderer) = btf_gpu::test_support::renderer_or_skip() else {
//!     return;
//! };
//! println!("rendering on {}", renderer.adapter_info().name);
//! ```

use std::io::Write;
use std::sync::{Mutex, OnceLock};

use crate::gpu::{Renderer, new_instance, open_adapter};

/// Whether a missing adapter fails the test instead of skipping it: `CI` is set and is not
/// empty, `0` or `false` (CI services set `CI=true`; `.ci/run` exports it).
pub fn adapter_required() -> bool {
    std::env::var("CI")
        .is_ok_and(|v| !(v.is_empty() || v == "0" || v.eq_ignore_ascii_case("false")))
}

/// Probes for an adapter once per process: `Err` holds why none could be opened.
fn probe() -> &'static Result<(), String> {
    static PROBE: OnceLock<Result<(), String>> = OnceLock::new();
    PROBE.get_or_init(|| {
        open_adapter(&new_instance(), None)
            .map(|_| ())
            .map_err(|e| match e {
                crate::GpuError::NoAdapter(why) => why,
                other => other.to_string(),
            })
    })
}

/// The line printed when the GPU tests are skipped.
fn skip_line(reason: &str) -> String {
    let binary = std::env::current_exe()
        .ok()
        .and_then(|p| p.file_stem().map(|s| s.to_string_lossy().into_owned()))
        .map(|s| match s.rsplit_once('-') {
            // cargo names test binaries `<target>-<16 hex digits>`
            Some((name, hash)) if hash.len() == 16 => name.to_string(),
            _ => s,
        })
        .unwrap_or_else(|| "this test binary".into());
    format!(
        "note: GPU tests did not run (test binary `{binary}`): no GPU adapter ({}). Install a \
         Vulkan driver to run them (CPU-only machines: `sudo apt-get install \
         mesa-vulkan-drivers`, Mesa's lavapipe); with CI=true a missing adapter fails them.\n",
        reason.replace(['\n', '\r'], " ")
    )
}

/// For a test that needs an adapter: `true` if one can be opened. Otherwise panics under CI
/// ([`adapter_required`]), else returns `false` after writing one line (once per process) to
/// the raw stderr handle, which libtest does not capture, so that it shows in `cargo test`'s
/// output even though the test passes.
#[track_caller]
pub fn gpu_or_skip() -> bool {
    let Err(reason) = probe() else {
        return true;
    };
    if adapter_required() {
        panic!(
            "no GPU adapter ({reason}), and CI is set, so the GPU tests must run: install a \
             Vulkan driver (CPU-only machines: `apt-get install -y mesa-vulkan-drivers`, lavapipe)"
        );
    }
    static SAID: Mutex<bool> = Mutex::new(false);
    let mut said = SAID.lock().unwrap_or_else(|e| e.into_inner());
    if !*said {
        *said = true;
        // Not eprintln!: libtest captures the print macros of passing tests.
        let mut err = std::io::stderr().lock();
        let _ = err.write_all(skip_line(reason).as_bytes());
        let _ = err.flush();
    }
    false
}

/// A headless [`Renderer`] for a test, or `None` where [`gpu_or_skip`] says to skip. An
/// adapter that exists but fails to open a device is a failure, never a skip.
#[track_caller]
pub fn renderer_or_skip() -> Option<Renderer> {
    if !gpu_or_skip() {
        return None;
    }
    match Renderer::new() {
        Ok(r) => Some(r),
        Err(e) => panic!("an adapter exists but the renderer could not be created: {e}"),
    }
}
