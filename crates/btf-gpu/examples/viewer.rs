//! Interactive viewer: a sphere, vase or bottle covered by a procedural Flat-BTF with an
//! analytic-plane VDIM. Left drag orbits the camera, right drag moves the light, V toggles
//! the VDIM, S toggles the sub-texel offset, M cycles the mesh, Esc quits.
//!
//! `cargo run --release -p btf-gpu --example viewer [height]`

use std::sync::Arc;

use btf_gpu::gpu::{new_instance, open_adapter, open_device};
use btf_gpu::{
    FlatMaterial, GpuMaterial, GpuMesh, Mesh, RenderSettings, Renderer, VdimFormat, VdimTexture,
};
use winit::application::ApplicationHandler;
use winit::dpi::LogicalSize;
use winit::event::{ElementState, MouseButton, WindowEvent};
use winit::event_loop::{ActiveEventLoop, EventLoop};
use winit::keyboard::{Key, NamedKey};
use winit::window::{Window, WindowId};

struct State {
    window: Arc<Window>,
    surface: wgpu::Surface<'static>,
    config: wgpu::SurfaceConfiguration,
    renderer: Renderer,
    meshes: Vec<GpuMesh>,
    mesh: usize,
    material: GpuMaterial,
    depth: wgpu::TextureView,
}

struct App {
    state: Option<State>,
    settings: RenderSettings,
    height: f64,
    drag: Option<MouseButton>,
    cursor: Option<(f64, f64)>,
}

impl App {
    fn init(&mut self, event_loop: &ActiveEventLoop) -> Result<State, String> {
        let window = Arc::new(
            event_loop
                .create_window(
                    Window::default_attributes()
                        .with_title("flatbtf viewer (V: VDIM, S: sub-texel, M: mesh)")
                        .with_inner_size(LogicalSize::new(800.0, 800.0)),
                )
                .map_err(|e| e.to_string())?,
        );
        let instance = new_instance();
        let surface = instance
            .create_surface(window.clone())
            .map_err(|e| e.to_string())?;
        let adapter = open_adapter(&instance, Some(&surface)).map_err(|e| e.to_string())?;
        let (device, queue) = open_device(&adapter).map_err(|e| e.to_string())?;
        let size = window.inner_size();
        let config = surface
            .get_default_config(&adapter, size.width.max(1), size.height.max(1))
            .ok_or("the surface is not supported by the adapter")?;
        surface.configure(&device, &config);
        let renderer = Renderer::from_device(adapter.get_info(), device, queue, config.format);
        let material =
            FlatMaterial::bumpy_checker(128, 0.01, 4, 8, [[0.75, 0.35, 0.2], [0.85, 0.85, 0.8]]);
        let vdim =
            VdimTexture::analytic_plane(128, 16, 16, 80.0, self.height, VdimFormat::Rgba16Float)
                .map_err(|e| e.to_string())?;
        let material = renderer
            .upload_material(&material, &vdim)
            .map_err(|e| e.to_string())?;
        let meshes = [
            Mesh::sphere(1.0, 128, 64),
            Mesh::vase(128, 96),
            Mesh::bottle(128, 128),
        ]
        .iter()
        .map(|m| renderer.upload_mesh(m))
        .collect();
        let depth = renderer.depth_target(config.width, config.height);
        println!(
            "adapter: {} ({})",
            renderer.adapter_info().name,
            renderer.adapter_info().backend
        );
        Ok(State {
            window,
            surface,
            config,
            renderer,
            meshes,
            mesh: 0,
            material,
            depth,
        })
    }
}

impl ApplicationHandler for App {
    fn resumed(&mut self, event_loop: &ActiveEventLoop) {
        if self.state.is_none() {
            match self.init(event_loop) {
                Ok(s) => self.state = Some(s),
                Err(e) => {
                    eprintln!("viewer: {e}");
                    event_loop.exit();
                }
            }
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
                    st.window.request_redraw();
                }
                self.cursor = Some(p);
            }
            WindowEvent::KeyboardInput { event, .. } if event.state == ElementState::Pressed => {
                match event.logical_key.as_ref() {
                    Key::Character("v") | Key::Character("V") => {
                        self.settings.vdim = !self.settings.vdim;
                        println!("VDIM {}", if self.settings.vdim { "on" } else { "off" });
                    }
                    Key::Character("s") | Key::Character("S") => {
                        self.settings.subtexel = !self.settings.subtexel;
                    }
                    Key::Character("m") | Key::Character("M") => {
                        st.mesh = (st.mesh + 1) % st.meshes.len();
                    }
                    Key::Named(NamedKey::Escape) => event_loop.exit(),
                    _ => {}
                }
                st.window.request_redraw();
            }
            WindowEvent::RedrawRequested => {
                let frame = match st.surface.get_current_texture() {
                    wgpu::CurrentSurfaceTexture::Success(f)
                    | wgpu::CurrentSurfaceTexture::Suboptimal(f) => f,
                    _ => {
                        st.surface.configure(st.renderer.device(), &st.config);
                        st.window.request_redraw();
                        return;
                    }
                };
                let view = frame.texture.create_view(&Default::default());
                let mut s = self.settings;
                s.width = st.config.width;
                s.height = st.config.height;
                let mut encoder = st
                    .renderer
                    .device()
                    .create_command_encoder(&wgpu::CommandEncoderDescriptor { label: None });
                st.renderer.encode_frame(
                    &mut encoder,
                    &view,
                    &st.depth,
                    &st.meshes[st.mesh],
                    &st.material,
                    &s,
                );
                st.renderer.queue().submit([encoder.finish()]);
                st.window.pre_present_notify();
                st.renderer.queue().present(frame);
            }
            _ => {}
        }
    }
}

fn main() {
    let height = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(0.05);
    let event_loop = match EventLoop::new() {
        Ok(e) => e,
        Err(e) => {
            eprintln!("viewer: cannot open a window: {e}");
            std::process::exit(1);
        }
    };
    let mut app = App {
        state: None,
        settings: RenderSettings::default(),
        height,
        drag: None,
        cursor: None,
    };
    if let Err(e) = event_loop.run_app(&mut app) {
        eprintln!("viewer: {e}");
        std::process::exit(1);
    }
}
