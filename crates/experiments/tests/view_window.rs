//! Window tests of `experiments view`: a real X window under Xvfb, drawn by the wgpu surface
//! (lavapipe on CPU-only machines).
//!
//! 1. `fit` stores pulli at N = 16; `view --stream` opens the window, draws 3 frames and
//!    writes the last one from the surface texture (`--screenshot`); with `--keys v` the same
//!    with the VDIM toggled off. Each matches the headless renderer's image of the same view
//!    within the golden tolerance (ΔE76 mean < 1, p99 < 5), and VDIM on and off differ where
//!    the headless pair differs (the parallax).
//! 2. Where `xdotool`, `xwd` and `convert` exist: the window as the X server shows it
//!    (`xwd`), then a real `v` key press (XTEST), then `q`: the captured pixels match the
//!    headless images of VDIM on and off.
//!
//! Without an adapter (`btf_gpu::test_support`) or without Xvfb they pass after a note on raw
//! stderr; under CI=true they fail instead (`.ci/run` installs xvfb, x11-apps, xdotool and
//! imagemagick).
#![cfg(feature = "gpu")]

use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use btf_gpu::{ImageDiff, Mesh, Renderer, RgbaImage};
use experiments::view::{read_stream, viewer_settings};

const SIZE: u32 = 192;

fn exe() -> &'static str {
    env!("CARGO_BIN_EXE_experiments")
}

fn out_dir(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn tool(name: &str) -> bool {
    Command::new("sh")
        .args(["-c", &format!("command -v {name}")])
        .stdout(Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
}

/// Skips (note on raw stderr) or, under CI, fails.
fn skip(why: &str) {
    if btf_gpu::test_support::adapter_required() {
        panic!(
            "window test cannot run: {why}, and CI is set (install xvfb x11-apps xdotool imagemagick)"
        );
    }
    let mut err = std::io::stderr().lock();
    let _ = writeln!(err, "note: window test did not run: {why}");
}

/// One Xvfb at a time: the two window tests run in parallel otherwise, and CI saw a viewer
/// fail to connect to its server while the other test's server started or stopped.
static ONE_SERVER: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// An Xvfb server on a free display, terminated on drop.
struct Xvfb {
    child: Child,
    display: String,
    runtime: PathBuf,
    /// Xvfb's stdout, held open so that a later write cannot kill it with SIGPIPE.
    _stdout: BufReader<std::process::ChildStdout>,
    /// Held while the server lives (released after `drop` has stopped it).
    _one_at_a_time: std::sync::MutexGuard<'static, ()>,
}

impl Xvfb {
    fn start(dir: &Path) -> Option<Xvfb> {
        if !tool("Xvfb") {
            skip("no Xvfb (apt-get install xvfb)");
            return None;
        }
        let one_at_a_time = ONE_SERVER.lock().unwrap_or_else(|e| e.into_inner());
        let mut child = Command::new("Xvfb")
            .args([
                "-displayfd",
                "1",
                "-screen",
                "0",
                "640x480x24",
                "-nolisten",
                "tcp",
            ])
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .expect("Xvfb starts");
        let mut line = String::new();
        let mut stdout = BufReader::new(child.stdout.take().unwrap());
        stdout.read_line(&mut line).unwrap();
        let display = format!(":{}", line.trim());
        assert!(line.trim().parse::<u32>().is_ok(), "Xvfb said {line:?}");
        let runtime = dir.join("xdg");
        std::fs::create_dir_all(&runtime).unwrap();
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            let _ = std::fs::set_permissions(&runtime, std::fs::Permissions::from_mode(0o700));
        }
        let mut x = Xvfb {
            child,
            display,
            runtime,
            _stdout: stdout,
            _one_at_a_time: one_at_a_time,
        };
        x.wait_until_it_answers();
        Some(x)
    }

    /// Waits (at most 30 s) until a client can connect: on a loaded machine the first
    /// connection right after `-displayfd` has been seen to fail.
    fn wait_until_it_answers(&mut self) {
        if !tool("xdotool") {
            return;
        }
        let start = Instant::now();
        loop {
            let answered = self
                .command("xdotool")
                .arg("getdisplaygeometry")
                .stdout(Stdio::null())
                .stderr(Stdio::null())
                .status()
                .is_ok_and(|s| s.success());
            if answered {
                return;
            }
            if let Ok(Some(status)) = self.child.try_wait() {
                panic!("Xvfb on {} exited: {status}", self.display);
            }
            assert!(
                start.elapsed() < Duration::from_secs(30),
                "Xvfb on {} accepts no connection after 30 s",
                self.display
            );
            std::thread::sleep(Duration::from_millis(50));
        }
    }

    fn command(&self, program: &str) -> Command {
        let mut c = Command::new(program);
        c.env("DISPLAY", &self.display)
            .env("XDG_RUNTIME_DIR", &self.runtime)
            .env_remove("WAYLAND_DISPLAY");
        c
    }
}

impl Drop for Xvfb {
    /// SIGTERM first, so the server removes its socket and lock file; SIGKILL after 2 s.
    fn drop(&mut self) {
        let _ = Command::new("kill")
            .args(["-TERM", &self.child.id().to_string()])
            .status();
        let start = Instant::now();
        while start.elapsed() < Duration::from_secs(2) {
            if let Ok(Some(_)) = self.child.try_wait() {
                return;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn run_ok(mut c: Command, what: &str) -> String {
    let out = c.output().unwrap_or_else(|e| panic!("{what}: {e}"));
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        out.status.success(),
        "{what} failed ({}): {text}",
        out.status
    );
    text
}

/// The stored fit of pulli and the headless renderer's images of the viewer's first view,
/// VDIM on and off.
fn headless(dir: &Path) -> Option<(PathBuf, RgbaImage, RgbaImage)> {
    let renderer: Renderer = btf_gpu::test_support::renderer_or_skip()?;
    let stream = dir.join("pulli.fbview");
    let mut c = Command::new(exe());
    c.args(["fit", "--model", "pulli", "--resolution", "16", "--out"])
        .arg(&stream);
    let out = run_ok(c, "experiments fit");
    assert!(out.contains("fitted") && out.contains("wrote"), "{out}");
    let stored = read_stream(&stream).unwrap();
    let gm = renderer
        .upload_material(&stored.material, &stored.vdim)
        .unwrap();
    let gmesh = renderer.upload_mesh(&Mesh::figures()[0]);
    let mut s = viewer_settings(SIZE).unwrap();
    let on = renderer.render(&gmesh, &gm, &s).unwrap();
    s.vdim = false;
    let off = renderer.render(&gmesh, &gm, &s).unwrap();
    on.save_png(&dir.join("headless-on.png")).unwrap();
    off.save_png(&dir.join("headless-off.png")).unwrap();
    Some((stream, on, off))
}

fn within_golden(what: &str, d: &ImageDiff) {
    println!("{what}: {d:?}");
    assert!(golden_ok(d), "{what}: {d:?}");
}

/// Pixels covered in both whose ΔE76 between `a` and `b` exceeds 3.
fn changed(a: &RgbaImage, b: &RgbaImage) -> Vec<bool> {
    let (de, _) = a.delta_e_map(b).unwrap();
    de.iter().map(|d| d.is_some_and(|d| d > 3.0)).collect()
}

/// The window's on/off pair changes where the headless pair does (the parallax).
fn vdim_changes_where_parallax_is(win: (&RgbaImage, &RgbaImage), head: (&RgbaImage, &RgbaImage)) {
    let w = changed(win.0, win.1);
    let h = changed(head.0, head.1);
    let (nw, nh) = (
        w.iter().filter(|&&c| c).count(),
        h.iter().filter(|&&c| c).count(),
    );
    let both = w.iter().zip(&h).filter(|(a, b)| **a && **b).count();
    let covered = head.0.coverage();
    println!("VDIM on/off changes: window {nw}, headless {nh}, both {both}, covered {covered}");
    assert!(
        nh > covered / 10,
        "the VDIM hardly changes the headless image: {nh} of {covered}"
    );
    assert!(
        both as f64 > 0.9 * nh as f64 && both as f64 > 0.9 * nw as f64,
        "window {nw} vs headless {nh} changed pixels, {both} in both"
    );
}

/// A window capture with the headless image's coverage as alpha (a window has no alpha to
/// speak of: the presented image is opaque), and how many pixels the headless image leaves
/// uncovered do not show the background colour.
fn with_coverage(mut img: RgbaImage, headless: &RgbaImage) -> (RgbaImage, usize) {
    assert_eq!((img.width, img.height), (headless.width, headless.height));
    let bg = viewer_settings(SIZE)
        .unwrap()
        .background
        .map(btf_gpu::shading::srgb8);
    let mut off = 0;
    for (p, q) in img.pixels.iter_mut().zip(&headless.pixels) {
        if q[3] < 128 && (0..3).any(|c| p[c].abs_diff(bg[c]) > 1) {
            off += 1;
        }
        p[3] = q[3];
    }
    (img, off)
}

/// [`with_coverage`], asserting that the background is the background (silhouette pixels may
/// differ by rasterization; anything more is a wrong image).
fn checked_coverage(img: RgbaImage, headless: &RgbaImage, what: &str) -> RgbaImage {
    let (img, off) = with_coverage(img, headless);
    assert!(
        off < headless.pixels.len() / 200,
        "{what}: {off} background pixels differ"
    );
    img
}

fn golden_ok(d: &ImageDiff) -> bool {
    d.compared > 10_000 && d.mean < 1.0 && d.p99 < 5.0 && d.coverage_mismatch < d.compared / 100
}

fn read_png(path: &Path) -> RgbaImage {
    let img = image::open(path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .to_rgba8();
    RgbaImage {
        width: img.width(),
        height: img.height(),
        pixels: img.pixels().map(|p| p.0).collect(),
    }
}

#[test]
fn viewer_window_screenshot_matches_headless_and_vdim_toggles() {
    let dir = out_dir("view_window");
    let Some((stream, on, off)) = headless(&dir) else {
        return;
    };
    let Some(x) = Xvfb::start(&dir) else {
        return;
    };
    let mut shots = Vec::new();
    for (keys, name) in [("", "window-on.png"), ("v", "window-off.png")] {
        let shot = dir.join(name);
        let mut c = x.command(exe());
        c.args(["view", "--stream"])
            .arg(&stream)
            .args(["--size", &SIZE.to_string(), "--exit-after-frames", "3"])
            .args(["--keys", keys, "--screenshot"])
            .arg(&shot);
        let out = run_ok(c, "experiments view");
        assert!(out.contains("viewer: 3 frames"), "{out}");
        let vdim = if keys.is_empty() {
            "VDIM on"
        } else {
            "VDIM off"
        };
        assert!(
            out.contains(vdim) && out.contains("pulli (stored) on sphere"),
            "{out}"
        );
        let head = if keys.is_empty() { &on } else { &off };
        shots.push(checked_coverage(read_png(&shot), head, name));
    }
    within_golden(
        "window VDIM on vs headless",
        &shots[0].compare(&on).unwrap(),
    );
    within_golden(
        "window VDIM off vs headless",
        &shots[1].compare(&off).unwrap(),
    );
    vdim_changes_where_parallax_is((&shots[0], &shots[1]), (&on, &off));
}

/// The X server's copy of the window (xwd), with the headless coverage.
fn xwd_capture(x: &Xvfb, window: &str, path: &Path, coverage: &RgbaImage) -> (RgbaImage, usize) {
    let xwd = path.with_extension("xwd");
    let mut c = x.command("xwd");
    c.args(["-silent", "-id", window, "-out"]).arg(&xwd);
    run_ok(c, "xwd");
    let mut c = Command::new("convert");
    c.arg(format!("xwd:{}", xwd.display())).arg(path);
    run_ok(c, "convert");
    with_coverage(read_png(path), coverage)
}

/// Captures the window until it shows `expected` (the viewer draws continuously, so a frame
/// after a key press shows it soon), at most `timeout`; returns the last capture, checked.
fn capture_until(
    x: &Xvfb,
    window: &str,
    path: &Path,
    expected: &RgbaImage,
    timeout: Duration,
) -> RgbaImage {
    let start = Instant::now();
    loop {
        let (img, off) = xwd_capture(x, window, path, expected);
        let d = img.compare(expected).unwrap();
        if (golden_ok(&d) && off < expected.pixels.len() / 200) || start.elapsed() > timeout {
            return checked_coverage(img, expected, &path.display().to_string());
        }
        std::thread::sleep(Duration::from_millis(250));
    }
}

#[test]
fn viewer_window_xwd_capture_and_a_real_key_press() {
    let dir = out_dir("view_window_xwd");
    let Some((stream, on, off)) = headless(&dir) else {
        return;
    };
    let missing: Vec<&str> = ["xdotool", "xwd", "convert"]
        .into_iter()
        .filter(|t| !tool(t))
        .collect();
    if !missing.is_empty() {
        skip(&format!("missing {}", missing.join(", ")));
        return;
    }
    let Some(x) = Xvfb::start(&dir) else {
        return;
    };
    let mut c = x.command(exe());
    c.args(["view", "--stream"])
        .arg(&stream)
        .args(["--size", &SIZE.to_string(), "--vsync"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    let mut viewer = c.spawn().unwrap();
    let started = Instant::now();
    let window = loop {
        let out = x
            .command("xdotool")
            .args(["search", "--name", "flatbtf viewer"])
            .output()
            .unwrap();
        let id = String::from_utf8_lossy(&out.stdout)
            .lines()
            .next()
            .map(str::to_string);
        if let Some(id) = id {
            break id;
        }
        if started.elapsed() > Duration::from_secs(60) || viewer.try_wait().unwrap().is_some() {
            let _ = viewer.kill();
            let out = viewer.wait_with_output().unwrap();
            panic!(
                "no viewer window appeared: {}{}",
                String::from_utf8_lossy(&out.stdout),
                String::from_utf8_lossy(&out.stderr)
            );
        }
        std::thread::sleep(Duration::from_millis(100));
    };
    // the window as the X server holds it, once the first frames are drawn
    let wait = Duration::from_secs(60);
    let cap_on = capture_until(&x, &window, &dir.join("xwd-on.png"), &on, wait);
    // A real key press (XTEST) with the pointer over the window and the focus on it; sent
    // again only while the window still shows the VDIM on (a press lost to focus races).
    let press = |key: &str| {
        let mut c = x.command("xdotool");
        c.args(["mousemove", "--window", &window, "20", "20"])
            .args(["windowfocus", "--sync", &window, "key", key]);
        run_ok(c, "xdotool key");
    };
    let mut cap_off = None;
    for _ in 0..5 {
        press("v");
        let img = capture_until(
            &x,
            &window,
            &dir.join("xwd-off.png"),
            &off,
            Duration::from_secs(10),
        );
        if golden_ok(&img.compare(&off).unwrap()) || !golden_ok(&img.compare(&on).unwrap()) {
            cap_off = Some(img);
            break;
        }
    }
    let cap_off = cap_off.expect("the viewer never showed the VDIM off after 5 presses of v");
    press("q");
    let deadline = Instant::now() + Duration::from_secs(30);
    while viewer.try_wait().unwrap().is_none() && Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(100));
    }
    if viewer.try_wait().unwrap().is_none() {
        let _ = viewer.kill();
    }
    let out = viewer.wait_with_output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "viewer: {text}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        text.contains("VDIM off"),
        "the v key did not reach the viewer: {text}"
    );
    within_golden("xwd VDIM on vs headless", &cap_on.compare(&on).unwrap());
    within_golden("xwd VDIM off vs headless", &cap_off.compare(&off).unwrap());
    vdim_changes_where_parallax_is((&cap_on, &cap_off), (&on, &off));
}
