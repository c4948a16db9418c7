//! Camera, light and per-frame settings, and their packing into the shader's uniform block.

use glam::{Mat4, Vec3, Vec4};

use crate::error::{Result, param};
use crate::material::FlatMaterial;
use crate::vdim_texture::VdimTexture;

/// An orbit camera looking at the origin, z up.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    /// Azimuth of the eye around z, degrees from +x towards +y.
    pub azimuth_deg: f32,
    /// Elevation of the eye above the xy plane, degrees (−89..=89).
    pub elevation_deg: f32,
    /// Distance of the eye from the origin (> 0).
    pub distance: f32,
    /// Vertical field of view, degrees (1..=150).
    pub fov_deg: f32,
}

impl Default for Camera {
    fn default() -> Self {
        Self {
            azimuth_deg: 30.0,
            elevation_deg: 20.0,
            distance: 3.2,
            fov_deg: 40.0,
        }
    }
}

impl Camera {
    /// The eye position.
    pub fn eye(&self) -> Vec3 {
        let (az, el) = (
            self.azimuth_deg.to_radians(),
            self.elevation_deg.to_radians(),
        );
        self.distance * Vec3::new(el.cos() * az.cos(), el.cos() * az.sin(), el.sin())
    }

    /// Projection × view (wgpu clip space: depth 0..1).
    pub fn view_proj(&self, aspect: f32) -> Mat4 {
        let eye = self.eye();
        // right-handed look-at towards the origin, z up
        let f = (-eye).normalize_or(Vec3::X);
        let s = f.cross(Vec3::Z).normalize_or(Vec3::Y);
        let u = s.cross(f);
        let view = Mat4::from_cols(
            Vec4::new(s.x, u.x, -f.x, 0.0),
            Vec4::new(s.y, u.y, -f.y, 0.0),
            Vec4::new(s.z, u.z, -f.z, 0.0),
            Vec4::new(-s.dot(eye), -u.dot(eye), f.dot(eye), 1.0),
        );
        let near = (self.distance * 0.05).max(1e-3);
        let far = self.distance * 4.0 + 10.0;
        // right-handed perspective, clip depth 0..1
        let g = 1.0 / (0.5 * self.fov_deg.to_radians()).tan();
        let r = far / (near - far);
        let proj = Mat4::from_cols(
            Vec4::new(g / aspect, 0.0, 0.0, 0.0),
            Vec4::new(0.0, g, 0.0, 0.0),
            Vec4::new(0.0, 0.0, r, -1.0),
            Vec4::new(0.0, 0.0, r * near, 0.0),
        );
        proj * view
    }
}

/// A directional light in the world frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Light {
    /// Polar angle from +z, degrees.
    pub theta_deg: f32,
    /// Azimuth from +x towards +y, degrees.
    pub phi_deg: f32,
    /// Intensity (a white Lambertian facing the light shows its albedo times this).
    pub intensity: f32,
}

impl Default for Light {
    fn default() -> Self {
        Self {
            theta_deg: 40.0,
            phi_deg: 60.0,
            intensity: 1.0,
        }
    }
}

impl Light {
    /// A light of intensity 1 at polar angle `theta_deg` and azimuth `phi_deg` (degrees).
    pub const fn at(theta_deg: f32, phi_deg: f32) -> Self {
        Light {
            theta_deg,
            phi_deg,
            intensity: 1.0,
        }
    }

    /// Unit vector towards the light.
    pub fn direction(&self) -> Vec3 {
        let (t, p) = (self.theta_deg.to_radians(), self.phi_deg.to_radians());
        Vec3::new(t.sin() * p.cos(), t.sin() * p.sin(), t.cos())
    }
}

/// Everything that defines one frame besides the mesh and the material.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RenderSettings {
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// The camera.
    pub camera: Camera,
    /// The light.
    pub light: Light,
    /// Tile repetitions along (u, v): tile position = fract(uv · repeat + uv_offset).
    pub repeat: [f32; 2],
    /// Offset added to the tile position before `fract` (tile units).
    pub uv_offset: [f32; 2],
    /// Use the VDIM (true) or plain normal mapping `(s, t) = (x, y)` (false).
    pub vdim: bool,
    /// Add the sub-texel offset `(x, y) − texel centre` to R (true, default), so that an
    /// identity R reproduces `(x, y)` exactly; false gives the report's literal
    /// `(s, t) = R(⌊xN⌋, ⌊yN⌋) + Δ`, constant over a reference texel but for Δ.
    pub subtexel: bool,
    /// Background colour (linear RGB).
    pub background: [f32; 3],
}

impl Default for RenderSettings {
    fn default() -> Self {
        Self {
            width: 800,
            height: 800,
            camera: Camera::default(),
            light: Light::default(),
            repeat: [8.0, 4.0],
            uv_offset: [0.0, 0.0],
            vdim: true,
            subtexel: true,
            background: [0.02, 0.02, 0.025],
        }
    }
}

impl RenderSettings {
    /// Checks the ranges of every field.
    pub fn validate(&self) -> Result<()> {
        if !(1..=8192).contains(&self.width) || !(1..=8192).contains(&self.height) {
            return Err(param(
                "image size",
                format!("{}x{}", self.width, self.height),
                "1..=8192 per side",
            ));
        }
        let c = &self.camera;
        if !(c.distance.is_finite() && c.distance > 0.0) {
            return Err(param("camera distance", c.distance, "finite > 0"));
        }
        if !(1.0..=150.0).contains(&c.fov_deg) {
            return Err(param("camera fov (deg)", c.fov_deg, "1..=150"));
        }
        if !(-89.0..=89.0).contains(&c.elevation_deg) || !c.azimuth_deg.is_finite() {
            return Err(param(
                "camera elevation/azimuth (deg)",
                format!("{}/{}", c.elevation_deg, c.azimuth_deg),
                "elevation in -89..=89, finite azimuth",
            ));
        }
        let l = &self.light;
        if !(l.theta_deg.is_finite() && l.phi_deg.is_finite() && l.intensity.is_finite())
            || l.intensity < 0.0
        {
            return Err(param(
                "light",
                format!("{l:?}"),
                "finite angles, intensity >= 0",
            ));
        }
        if self
            .repeat
            .iter()
            .chain(&self.uv_offset)
            .any(|x| !x.is_finite())
            || self.repeat.iter().any(|r| *r <= 0.0)
        {
            return Err(param(
                "tile repeat/offset",
                format!("{:?}/{:?}", self.repeat, self.uv_offset),
                "finite, repeat > 0",
            ));
        }
        Ok(())
    }
}

/// The uniform block of `shaders/flat_btf.wgsl` (`struct Frame`, 176 bytes).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct FrameUniform {
    /// Clip from world.
    pub view_proj: [[f32; 4]; 4],
    /// Eye position (xyz).
    pub eye: [f32; 4],
    /// Unit vector towards the light (xyz), intensity (w).
    pub light: [f32; 4],
    /// Reserved (zero): the Phong lobe is read from the specular texture (binding 6).
    pub reserved: [f32; 4],
    /// repeat (xy), uv offset (zw).
    pub tile: [f32; 4],
    /// N, θmax (rad), α_u, β_u.
    pub vdim_a: [f32; 4],
    /// α_v, β_v, 0, 0.
    pub vdim_b: [f32; 4],
    /// vdim on, specular on, subtexel on, encode sRGB in the shader.
    pub flags: [u32; 4],
}

/// What the uniform block needs from a material and its VDIM.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MaterialParams {
    /// Whether the material has a Phong lobe (its texture is sampled per fragment).
    pub specular: bool,
    /// N of the VDIM.
    pub vdim_resolution: usize,
    /// θmax of the packed VDIM (rad).
    pub theta_max: f64,
    /// α_u, β_u, α_v, β_v of the packed VDIM.
    pub alpha_beta: [f64; 4],
}

impl MaterialParams {
    /// The parameters of `material` and `vdim`.
    pub fn of(material: &FlatMaterial, vdim: &VdimTexture) -> Self {
        Self {
            specular: material.specular.is_some(),
            vdim_resolution: vdim.packed.resolution,
            theta_max: vdim.packed.theta_max,
            alpha_beta: vdim.packed.alpha_beta(),
        }
    }
}

impl FrameUniform {
    /// Packs the settings for a material and VDIM. `encode_srgb` is false when the render
    /// target is an `*Srgb` format (the hardware encodes).
    pub fn new(settings: &RenderSettings, material: &MaterialParams, encode_srgb: bool) -> Self {
        let aspect = settings.width as f32 / settings.height as f32;
        let vp = settings.camera.view_proj(aspect);
        let eye = settings.camera.eye();
        let l = settings.light.direction();
        let [au, bu, av, bv] = material.alpha_beta.map(|x| x as f32);
        Self {
            view_proj: vp.to_cols_array_2d(),
            eye: [eye.x, eye.y, eye.z, 1.0],
            light: [l.x, l.y, l.z, settings.light.intensity],
            reserved: [0.0; 4],
            tile: [
                settings.repeat[0],
                settings.repeat[1],
                settings.uv_offset[0],
                settings.uv_offset[1],
            ],
            vdim_a: [
                material.vdim_resolution as f32,
                material.theta_max as f32,
                au,
                bu,
            ],
            vdim_b: [av, bv, 0.0, 0.0],
            flags: [
                settings.vdim as u32,
                material.specular as u32,
                settings.subtexel as u32,
                encode_srgb as u32,
            ],
        }
    }
}
