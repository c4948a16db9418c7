//! The interactive viewer's window (feature `window`): winit + a wgpu surface, drawing with the
//! same [`Renderer`] pipeline as the headless path.
//!
//! Keys: `V` VDIM on/off, `S` sub-texel offset on/off, `M` next mesh, `N` / `B` next /
//! previous material, `1`..`9` material k, `P` screenshot, `Esc` or `Q` quit. Left drag
//! orbits the camera, right drag moves the light. The title shows the material, mesh,
//! VDIM and sub-texel settings and the frames per second over the last half second.
//!
//! Frames are drawn continuously (a new frame is requested after each present), without
//! vsync where the surface allows (`PresentMode::AutoNoVsync`, `vsync` to opt in), so the
//! title's rate is what the decoder and the presentation reach.
//!
//! `keys` applies a scripted key sequence (the same handler as the keyboard) before the first
//! frame, and `screenshot` + `exit_after_frames` capture frame K from the window's own
//! surface texture (when the surface allows `COPY_SRC`; otherwise the same frame drawn
//! offscreen in the surface format) and close the window: that is how the window tests run.

use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;

use winit::application::ApplicationHandler;
use winit::dpi::PhysicalSize;
use winit::event::{ElementState, MouseButton, WindowEvent};
use winit::event_loop::{ActiveEventLoop, EventLoop};
use winit::keyboard::{Key, NamedKey};
use winit::window::{Window, WindowId};

use crate::gpu::{GpuMaterial, GpuMesh, Renderer, new_instance, open_adapter, open_device};
use crate::image::RgbaImage;
use crate::material::FlatMaterial;
use crate::mesh::{FIGURE_MESHES, Mesh};
use crate::settings::RenderSettings;
use crate::vdim_texture::VdimTexture;

/// The materials a viewer can switch between (loaded on first use, then kept).
pub trait Materials {
    /// The names, in key order (`1` is the first).
    fn names(&self) -> Vec<String>;
    /// Material `index` and its VDIM (may take a while, e.g. fitting; print progress).
    fn load(&mut self, index: usize) -> std::result::Result<(FlatMaterial, VdimTexture), String>;
}

/// What the viewer starts with.
#[derive(Debug, Clone)]
pub struct ViewerOptions {
    /// Window inner size in pixels.
    pub width: u32,
    /// Window inner height in pixels.
    pub height: u32,
    /// The frame settings (their width and height follow the window).
    pub settings: RenderSettings,
    /// Index of the first material.
    pub material: usize,
    /// Index of the first mesh in [`FIGURE_MESHES`].
    pub mesh: usize,
    /// Keys applied in order before the first frame (e.g. `"v"`: start with the VDIM off).
    pub keys: String,
    /// Where `P` (and `exit_after_frames`) write the screenshot (PNG).
    pub screenshot: Option<PathBuf>,
    /// Close after this many frames (writing the screenshot of the last one, if asked).
    pub exit_after_frames: Option<u64>,
    /// Wait for vertical sync (`PresentMode::AutoVsync`) instead of drawing as fast as the
    /// surface allows.
    pub vsync: bool,
}

impl Default for ViewerOptions {
    fn default() -> Self {
        Self {
            width: 800,
            height: 800,
            settings: RenderSettings::default(),
            material: 0,
            mesh: 0,
            keys: String::new(),
            screenshot: None,
            exit_after_frames: None,
            vsync: false,
        }
    }
}

/// What a viewer session did.
#[derive(Debug, Clone, PartialEq)]
pub struct ViewerReport {
    /// Frames presented.
    pub frames: u64,
    /// Frames per second from the second frame to the last one (0 with fewer than 2 frames).
    pub fps: f64,
    /// Adapter name and backend.
    pub adapter: String,
    /// Surface format and present mode.
    pub surface: String,
    /// The last title (settings and rate).
    pub title: String,
    /// Whether screenshots came from the surface texture itself (else: drawn offscreen).
    pub screenshot_from_surface: bool,
}

struct State {
    window: Arc<Window>,
    surface: wgpu::Surface<'static>,
    config: wgpu::SurfaceConfiguration,
    renderer: Renderer,
    meshes: Vec<GpuMesh>,
    materials: Vec<Option<GpuMaterial>>,
    depth: wgpu::TextureView,
    surface_copy: bool,
}

struct App<'a> {
    options: ViewerOptions,
    source: &'a mut dyn Materials,
    names: Vec<String>,
    state: Option<State>,
    settings: RenderSettings,
    material: usize,
    mesh: usize,
    drag: Option<MouseButton>,
    cursor: Option<(f64, f64)>,
    frames: u64,
    first_frame: Option<Instant>,
    last_frame: Option<Instant>,
    window_frames: u64,
    window_start: Instant,
    fps: f64,
    shots: u32,
    want_shot: bool,
    error: Option<String>,
    report: ViewerReport,
}

/// Opens the window and runs the viewer until it is closed; `Err` is one line.
pub fn run(
    options: ViewerOptions,
    source: &mut dyn Materials,
) -> std::result::Result<ViewerReport, String> {
    let names = source.names();
    if names.is_empty() {
        return Err("no materials to show".into());
    }
    if options.material >= names.len() {
        return Err(format!(
            "material index {} (expected 0..{})",
            options.material,
            names.len()
        ));
    }
    if options.mesh >= FIGURE_MESHES.len() {
        return Err(format!(
            "mesh index {} (expected 0..{})",
            options.mesh,
            FIGURE_MESHES.len()
        ));
    }
    if !(1..=8192).contains(&options.width) || !(1..=8192).contains(&options.height) {
        return Err(format!(
            "window size {}x{} (expected 1..=8192 per side)",
            options.width, options.height
        ));
    }
    let event_loop = EventLoop::new().map_err(|e| format!("cannot open a window: {e}"))?;
    let mut app = App {
        settings: options.settings,
        material: options.material,
        mesh: options.mesh,
        options,
        source,
        names,
        state: None,
        drag: None,
        cursor: None,
        frames: 0,
        first_frame: None,
        last_frame: None,
        window_frames: 0,
        window_start: Instant::now(),
        fps: 0.0,
        shots: 0,
        want_shot: false,
        error: None,
        report: ViewerReport {
            frames: 0,
            fps: 0.0,
            adapter: String::new(),
            surface: String::new(),
            title: String::new(),
            screenshot_from_surface: false,
        },
    };
    event_loop
        .run_app(&mut app)
        .map_err(|e| format!("window event loop: {e}"))?;
    if let Some(e) = app.error {
        return Err(e);
    }
    let mut report = app.report;
    report.frames = app.frames;
    report.fps = match (app.first_frame, app.last_frame) {
        (Some(a), Some(b)) if app.frames > 1 => {
            (app.frames - 1) as f64 / b.duration_since(a).as_secs_f64().max(1e-9)
        }
        _ => 0.0,
    };
    Ok(report)
}

impl App<'_> {
    fn init(&mut self, event_loop: &ActiveEventLoop) -> std::result::Result<State, String> {
        let window = Arc::new(
            event_loop
                .create_window(
                    Window::default_attributes()
                        .with_title("flatbtf viewer")
                        .with_inner_size(PhysicalSize::new(self.options.width, self.options.height))
                        .with_resizable(true),
                )
                .map_err(|e| format!("cannot open a window: {e}"))?,
        );
        let instance = new_instance();
        let surface = instance
            .create_surface(window.clone())
            .map_err(|e| format!("cannot create a surface for the window: {e}"))?;
        let adapter = open_adapter(&instance, Some(&surface)).map_err(|e| e.to_string())?;
        let (device, queue) = open_device(&adapter).map_err(|e| e.to_string())?;
        let size = window.inner_size();
        let mut config = surface
            .get_default_config(&adapter, size.width.max(1), size.height.max(1))
            .ok_or("the window's surface is not supported by the adapter")?;
        let caps = surface.get_capabilities(&adapter);
        let surface_copy = caps.usages.contains(wgpu::TextureUsages::COPY_SRC)
            && matches!(
                config.format,
                wgpu::TextureFormat::Rgba8Unorm
                    | wgpu::TextureFormat::Rgba8UnormSrgb
                    | wgpu::TextureFormat::Bgra8Unorm
                    | wgpu::TextureFormat::Bgra8UnormSrgb
            );
        if surface_copy {
            config.usage |= wgpu::TextureUsages::COPY_SRC;
        }
        config.present_mode = if self.options.vsync {
            wgpu::PresentMode::AutoVsync
        } else {
            wgpu::PresentMode::AutoNoVsync
        };
        surface.configure(&device, &config);
        let info = adapter.get_info();
        self.report.adapter = format!("{} ({})", info.name, info.backend);
        self.report.surface = format!("{:?}, {:?}", config.format, config.present_mode);
        self.report.screenshot_from_surface = surface_copy;
        let renderer = Renderer::from_device(info, device, queue, config.format);
        let meshes = Mesh::figures()
            .iter()
            .map(|m| renderer.upload_mesh(m))
            .collect();
        let depth = renderer.depth_target(config.width, config.height);
        println!(
            "viewer: adapter {}, surface {}",
            self.report.adapter, self.report.surface
        );
        let materials = (0..self.names.len()).map(|_| None).collect();
        Ok(State {
            window,
            surface,
            config,
            renderer,
            meshes,
            materials,
            depth,
            surface_copy,
        })
    }

    /// Makes sure material `index` is on the GPU.
    fn ensure_material(&mut self, index: usize) -> std::result::Result<(), String> {
        let Some(st) = self.state.as_mut() else {
            return Ok(());
        };
        if st.materials[index].is_none() {
            let (mat, vdim) = self.source.load(index)?;
            let gm = st
                .renderer
                .upload_material(&mat, &vdim)
                .map_err(|e| format!("{}: {e}", self.names[index]))?;
            st.materials[index] = Some(gm);
        }
        Ok(())
    }

    /// Applies one key; `false` asks to quit.
    fn key(&mut self, key: &str) -> std::result::Result<bool, String> {
        let n = self.names.len();
        match key.to_ascii_lowercase().as_str() {
            "v" => self.settings.vdim = !self.settings.vdim,
            "s" => self.settings.subtexel = !self.settings.subtexel,
            "m" => self.mesh = (self.mesh + 1) % FIGURE_MESHES.len(),
            "n" => self.material = (self.material + 1) % n,
            "b" => self.material = (self.material + n - 1) % n,
            "p" => self.want_shot = true,
            "q" | "escape" => return Ok(false),
            k => {
                if let Some(d) = k.parse::<usize>().ok().filter(|d| (1..=n).contains(d)) {
                    self.material = d - 1;
                }
            }
        }
        self.ensure_material(self.material)?;
        Ok(true)
    }

    fn title(&self) -> String {
        let on = |b: bool| if b { "on" } else { "off" };
        let (w, h) = self
            .state
            .as_ref()
            .map_or((0, 0), |s| (s.config.width, s.config.height));
        format!(
            "flatbtf viewer: {} on {} | VDIM {} | sub-texel {} | {w}x{h} | {:.1} fps",
            self.names[self.material],
            FIGURE_MESHES[self.mesh],
            on(self.settings.vdim),
            on(self.settings.subtexel),
            self.fps
        )
    }

    fn fail(&mut self, event_loop: &ActiveEventLoop, e: String) {
        self.error = Some(e);
        event_loop.exit();
    }

    fn screenshot_path(&self) -> PathBuf {
        match &self.options.screenshot {
            Some(p) if self.shots == 0 => p.clone(),
            Some(p) => {
                let stem = p
                    .file_stem()
                    .map_or("screenshot".into(), |s| s.to_string_lossy().into_owned());
                p.with_file_name(format!("{stem}-{}.png", self.shots))
            }
            None => PathBuf::from(format!("viewer-screenshot-{}.png", self.shots)),
        }
    }

    fn redraw(&mut self, event_loop: &ActiveEventLoop) -> std::result::Result<(), String> {
        let shot_now = self.want_shot
            || (self.options.screenshot.is_some()
                && self.options.exit_after_frames == Some(self.frames + 1));
        let Some(st) = self.state.as_mut() else {
            return Ok(());
        };
        let frame = match st.surface.get_current_texture() {
            wgpu::CurrentSurfaceTexture::Success(f)
            | wgpu::CurrentSurfaceTexture::Suboptimal(f) => f,
            _ => {
                st.surface.configure(st.renderer.device(), &st.config);
                st.window.request_redraw();
                return Ok(());
            }
        };
        let Some(material) = st.materials[self.material].as_ref() else {
            return Ok(());
        };
        let mut s = self.settings;
        s.width = st.config.width;
        s.height = st.config.height;
        let view = frame.texture.create_view(&Default::default());
        let mut encoder = st
            .renderer
            .device()
            .create_command_encoder(&wgpu::CommandEncoderDescriptor { label: None });
        let mesh = &st.meshes[self.mesh];
        st.renderer
            .encode_frame(&mut encoder, &view, &st.depth, mesh, material, &s);
        st.renderer.queue().submit([encoder.finish()]);
        let shot = if !shot_now {
            None
        } else if st.surface_copy {
            Some(st.renderer.read_texture(&frame.texture))
        } else {
            Some(offscreen_copy(&st.renderer, &st.config, mesh, material, &s))
        };
        st.window.pre_present_notify();
        st.renderer.queue().present(frame);
        let now = Instant::now();
        self.frames += 1;
        self.first_frame.get_or_insert(now);
        self.last_frame = Some(now);
        self.window_frames += 1;
        let dt = now.duration_since(self.window_start).as_secs_f64();
        if dt >= 0.5 || self.frames == 1 {
            if self.frames > 1 {
                self.fps = self.window_frames as f64 / dt;
            }
            self.window_frames = 0;
            self.window_start = now;
            let title = self.title();
            if let Some(st) = self.state.as_ref() {
                st.window.set_title(&title);
            }
            self.report.title = title;
        }
        if let Some(shot) = shot {
            let img: RgbaImage = shot.map_err(|e| format!("screenshot: {e}"))?;
            let path = self.screenshot_path();
            img.save_png(&path)
                .map_err(|e| format!("screenshot {}: {e}", path.display()))?;
            println!("viewer: screenshot {} ({})", path.display(), self.title());
            self.shots += 1;
            self.want_shot = false;
        }
        if self
            .options
            .exit_after_frames
            .is_some_and(|k| self.frames >= k)
        {
            if let (Some(a), true) = (self.first_frame, self.frames > 1) {
                // runs shorter than one title period: the rate over the whole run
                let secs = now.duration_since(a).as_secs_f64().max(1e-9);
                self.fps = (self.frames - 1) as f64 / secs;
            }
            self.report.title = self.title();
            event_loop.exit();
        } else if let Some(st) = self.state.as_ref() {
            st.window.request_redraw();
        }
        Ok(())
    }
}

/// The frame drawn again into an offscreen texture of the surface format (for surfaces
/// without `COPY_SRC`).
fn offscreen_copy(
    renderer: &Renderer,
    config: &wgpu::SurfaceConfiguration,
    mesh: &GpuMesh,
    material: &GpuMaterial,
    settings: &RenderSettings,
) -> crate::Result<RgbaImage> {
    let texture = renderer.device().create_texture(&wgpu::TextureDescriptor {
        label: Some("screenshot"),
        size: wgpu::Extent3d {
            width: config.width,
            height: config.height,
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: config.format,
        usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
        view_formats: &[],
    });
    let view = texture.create_view(&Default::default());
    let depth = renderer.depth_target(config.width, config.height);
    let mut encoder = renderer
        .device()
        .create_command_encoder(&wgpu::CommandEncoderDescriptor { label: None });
    renderer.encode_frame(&mut encoder, &view, &depth, mesh, material, settings);
    renderer.queue().submit([encoder.finish()]);
    renderer.read_texture(&texture)
}

impl ApplicationHandler for App<'_> {
    fn resumed(&mut self, event_loop: &ActiveEventLoop) {
        if self.state.is_some() {
            return;
        }
        let result = self.init(event_loop).and_then(|st| {
            self.state = Some(st);
            self.ensure_material(self.material)?;
            let keys: Vec<char> = self.options.keys.chars().collect();
            for k in keys {
                if !self.key(&k.to_string())? {
                    return Ok(false);
                }
            }
            Ok(true)
        });
        match result {
            Ok(true) => {
                let title = self.title();
                if let Some(st) = self.state.as_ref() {
                    st.window.set_title(&title);
                    st.window.request_redraw();
                }
            }
            Ok(false) => event_loop.exit(),
            Err(e) => self.fail(event_loop, e),
        }
    }

    fn window_event(&mut self, event_loop: &ActiveEventLoop, _id: WindowId, event: WindowEvent) {
        let Some(st) = self.state.as_mut() else {
            return;
        };
        match event {
            WindowEvent::CloseRequested => event_loop.exit(),
            WindowEvent::Resized(size) => {
                st.config.width = size.width.max(1);
                st.config.height = size.height.max(1);
                st.surface.configure(st.renderer.device(), &st.config);
                st.depth = st.renderer.depth_target(st.config.width, st.config.height);
                st.window.request_redraw();
            }
            WindowEvent::MouseInput { state, button, .. } => {
                self.drag = (state == ElementState::Pressed).then_some(button);
            }
            WindowEvent::CursorMoved { position, .. } => {
                let p = (position.x, position.y);
                if let (Some(b), Some(c)) = (self.drag, self.cursor) {
                    let (dx, dy) = ((p.0 - c.0) as f32 * 0.4, (p.1 - c.1) as f32 * 0.4);
                    match b {
                        MouseButton::Left => {
                            let cam = &mut self.settings.camera;
                            cam.azimuth_deg -= dx;
                            cam.elevation_deg = (cam.elevation_deg + dy).clamp(-89.0, 89.0);
                        }
                        MouseButton::Right => {
                            let l = &mut self.settings.light;
                            l.phi_deg -= dx;
                            l.theta_deg = (l.theta_deg + dy).clamp(0.0, 180.0);
                        }
                        _ => {}
                    }
                }
                self.cursor = Some(p);
            }
            WindowEvent::KeyboardInput { event, .. } if event.state == ElementState::Pressed => {
                let key = match event.logical_key.as_ref() {
                    Key::Character(c) => c.to_string(),
                    Key::Named(NamedKey::Escape) => "escape".into(),
                    _ => return,
                };
                match self.key(&key) {
                    Ok(true) => {
                        let title = self.title();
                        if let Some(st) = self.state.as_ref() {
                            st.window.set_title(&title);
                        }
                        println!("viewer: {title}");
                    }
                    Ok(false) => event_loop.exit(),
                    Err(e) => self.fail(event_loop, e),
                }
            }
            WindowEvent::RedrawRequested => {
                if let Err(e) = self.redraw(event_loop) {
                    self.fail(event_loop, e);
                }
            }
            _ => {}
        }
    }
}
