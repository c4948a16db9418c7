//! The wgpu renderer: device, pipeline of `shaders/flat_btf.wgsl`, uploads, headless
//! rendering to RGBA8 and the frame-rate measurement.

use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use half::f16;
use wgpu::util::DeviceExt;

use crate::error::{GpuError, Result, param};
use crate::image::RgbaImage;
use crate::material::FlatMaterial;
use crate::mesh::{Mesh, Vertex};
use crate::settings::{FrameUniform, MaterialParams, RenderSettings};
use crate::shading::srgb8;
use crate::vdim_texture::{VdimFormat, VdimTexture};

/// The WGSL source of the decoder.
pub const SHADER_SOURCE: &str = include_str!("../../../shaders/flat_btf.wgsl");

/// Depth buffer format.
pub const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

/// Format of the headless colour target (the shader sRGB-encodes).
pub const HEADLESS_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;

/// A mesh in GPU buffers.
#[derive(Debug)]
pub struct GpuMesh {
    /// The mesh name.
    pub name: String,
    vertices: wgpu::Buffer,
    indices: wgpu::Buffer,
    index_count: u32,
}

/// A Flat-BTF material and its VDIM in GPU textures (bind group 1).
#[derive(Debug)]
pub struct GpuMaterial {
    params: MaterialParams,
    bind_group: wgpu::BindGroup,
    _textures: Vec<wgpu::Texture>,
}

/// A frame-rate measurement.
#[derive(Debug, Clone, PartialEq)]
pub struct FpsStat {
    /// Frames the GPU reported finished within `seconds` (after warm-up; the frames asked
    /// for, unless the GPU did not finish them).
    pub frames: usize,
    /// Wall-clock seconds from the first submit to the end of the GPU work.
    pub seconds: f64,
    /// frames / seconds.
    pub fps: f64,
    /// Target width.
    pub width: u32,
    /// Target height.
    pub height: u32,
    /// Adapter name (e.g. "llvmpipe (LLVM 15.0.6, 256 bits)").
    pub adapter: String,
    /// Backend (e.g. "vulkan").
    pub backend: String,
    /// Adapter type (e.g. "Cpu", "DiscreteGpu").
    pub device_type: String,
}

/// The renderer: one device, one pipeline for one colour format.
#[derive(Debug)]
pub struct Renderer {
    device: wgpu::Device,
    queue: wgpu::Queue,
    info: wgpu::AdapterInfo,
    pipeline: wgpu::RenderPipeline,
    material_layout: wgpu::BindGroupLayout,
    uniform: wgpu::Buffer,
    frame_group: wgpu::BindGroup,
    clamp_sampler: wgpu::Sampler,
    repeat_sampler: wgpu::Sampler,
    color_format: wgpu::TextureFormat,
}

/// Opens the first adapter (WGPU_BACKEND selects backends; Vulkan/Metal/DX12 by default).
pub fn open_adapter(
    instance: &wgpu::Instance,
    surface: Option<&wgpu::Surface<'_>>,
) -> Result<wgpu::Adapter> {
    pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
        power_preference: wgpu::PowerPreference::HighPerformance,
        force_fallback_adapter: false,
        compatible_surface: surface,
        apply_limit_buckets: false,
    }))
    .map_err(|e| GpuError::NoAdapter(e.to_string()))
}

/// A new instance with the backends of `WGPU_BACKEND` (default: the primary ones).
pub fn new_instance() -> wgpu::Instance {
    let mut desc = wgpu::InstanceDescriptor::new_without_display_handle();
    desc.backends = wgpu::Backends::from_env().unwrap_or(wgpu::Backends::PRIMARY);
    wgpu::Instance::new(desc)
}

/// Opens the device of `adapter`, with `FLOAT32_FILTERABLE` when the adapter has it.
pub fn open_device(adapter: &wgpu::Adapter) -> Result<(wgpu::Device, wgpu::Queue)> {
    let features = adapter.features() & wgpu::Features::FLOAT32_FILTERABLE;
    pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
        label: Some("btf-gpu"),
        required_features: features,
        required_limits: adapter.limits(),
        ..Default::default()
    }))
    .map_err(|e| GpuError::Device(e.to_string()))
}

impl Renderer {
    /// A headless renderer on the first adapter, drawing to [`HEADLESS_FORMAT`].
    pub fn new() -> Result<Self> {
        let instance = new_instance();
        let adapter = open_adapter(&instance, None)?;
        let (device, queue) = open_device(&adapter)?;
        Ok(Self::from_device(
            adapter.get_info(),
            device,
            queue,
            HEADLESS_FORMAT,
        ))
    }

    /// A renderer on an opened device drawing to `color_format` (for windows: the surface
    /// format; for `*Srgb` formats the hardware encodes and the shader does not).
    pub fn from_device(
        info: wgpu::AdapterInfo,
        device: wgpu::Device,
        queue: wgpu::Queue,
        color_format: wgpu::TextureFormat,
    ) -> Self {
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("flat_btf.wgsl"),
            source: wgpu::ShaderSource::Wgsl(SHADER_SOURCE.into()),
        });
        let frame_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("frame"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
                count: None,
            }],
        });
        let tex = |binding, filterable| wgpu::BindGroupLayoutEntry {
            binding,
            visibility: wgpu::ShaderStages::FRAGMENT,
            ty: wgpu::BindingType::Texture {
                sample_type: wgpu::TextureSampleType::Float { filterable },
                view_dimension: wgpu::TextureViewDimension::D2,
                multisampled: false,
            },
            count: None,
        };
        let smp = |binding| wgpu::BindGroupLayoutEntry {
            binding,
            visibility: wgpu::ShaderStages::FRAGMENT,
            ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
            count: None,
        };
        let material_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("material"),
            entries: &[
                tex(0, true),
                tex(1, false),
                tex(2, true),
                tex(3, true),
                smp(4),
                smp(5),
                tex(6, true),
            ],
        });
        let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("flat_btf"),
            bind_group_layouts: &[Some(&frame_layout), Some(&material_layout)],
            immediate_size: 0,
        });
        let attributes = wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Float32x4, 3 => Float32x2];
        let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("flat_btf"),
            layout: Some(&layout),
            vertex: wgpu::VertexState {
                module: &module,
                entry_point: Some("vs_main"),
                compilation_options: Default::default(),
                buffers: &[Some(wgpu::VertexBufferLayout {
                    array_stride: std::mem::size_of::<Vertex>() as u64,
                    step_mode: wgpu::VertexStepMode::Vertex,
                    attributes: &attributes,
                })],
            },
            primitive: wgpu::PrimitiveState {
                topology: wgpu::PrimitiveTopology::TriangleList,
                cull_mode: None,
                ..Default::default()
            },
            depth_stencil: Some(wgpu::DepthStencilState {
                format: DEPTH_FORMAT,
                depth_write_enabled: Some(true),
                depth_compare: Some(wgpu::CompareFunction::Less),
                stencil: Default::default(),
                bias: Default::default(),
            }),
            multisample: Default::default(),
            fragment: Some(wgpu::FragmentState {
                module: &module,
                entry_point: Some("fs_main"),
                compilation_options: Default::default(),
                targets: &[Some(wgpu::ColorTargetState {
                    format: color_format,
                    blend: None,
                    write_mask: wgpu::ColorWrites::ALL,
                })],
            }),
            multiview_mask: None,
            cache: None,
        });
        let uniform = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("frame uniform"),
            size: std::mem::size_of::<FrameUniform>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let frame_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("frame"),
            layout: &frame_layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: uniform.as_entire_binding(),
            }],
        });
        let sampler = |mode, label| {
            device.create_sampler(&wgpu::SamplerDescriptor {
                label: Some(label),
                address_mode_u: mode,
                address_mode_v: mode,
                address_mode_w: mode,
                mag_filter: wgpu::FilterMode::Linear,
                min_filter: wgpu::FilterMode::Linear,
                ..Default::default()
            })
        };
        let clamp_sampler = sampler(wgpu::AddressMode::ClampToEdge, "clamp");
        let repeat_sampler = sampler(wgpu::AddressMode::Repeat, "repeat");
        Self {
            device,
            queue,
            info,
            pipeline,
            material_layout,
            uniform,
            frame_group,
            clamp_sampler,
            repeat_sampler,
            color_format,
        }
    }

    /// The device.
    pub fn device(&self) -> &wgpu::Device {
        &self.device
    }

    /// The queue.
    pub fn queue(&self) -> &wgpu::Queue {
        &self.queue
    }

    /// The adapter description.
    pub fn adapter_info(&self) -> &wgpu::AdapterInfo {
        &self.info
    }

    /// Whether the shader sRGB-encodes (false for `*Srgb` targets).
    pub fn shader_encodes_srgb(&self) -> bool {
        !self.color_format.is_srgb()
    }

    /// Uploads a mesh.
    pub fn upload_mesh(&self, mesh: &Mesh) -> GpuMesh {
        let buffer = |label: &str, contents: &[u8], usage: wgpu::BufferUsages| {
            let desc = wgpu::util::BufferInitDescriptor {
                label: Some(label),
                contents,
                usage,
            };
            self.device.create_buffer_init(&desc)
        };
        GpuMesh {
            name: mesh.name.clone(),
            vertices: buffer(
                "vertices",
                bytemuck::cast_slice(&mesh.vertices),
                wgpu::BufferUsages::VERTEX,
            ),
            indices: buffer(
                "indices",
                bytemuck::cast_slice(&mesh.indices),
                wgpu::BufferUsages::INDEX,
            ),
            index_count: mesh.indices.len() as u32,
        }
    }

    fn texture(
        &self,
        label: &str,
        (w, h): (usize, usize),
        format: wgpu::TextureFormat,
        data: &[u8],
    ) -> Result<wgpu::Texture> {
        let max = self.device.limits().max_texture_dimension_2d as usize;
        if w > max || h > max || w == 0 || h == 0 {
            return Err(param(
                "texture size",
                format!("{label} {w}x{h}"),
                "1..=max_texture_dimension_2d of the device per side",
            ));
        }
        Ok(self.device.create_texture_with_data(
            &self.queue,
            &texture_2d(
                label,
                w as u32,
                h as u32,
                format,
                wgpu::TextureUsages::TEXTURE_BINDING,
            ),
            wgpu::util::TextureDataOrder::LayerMajor,
            data,
        ))
    }

    /// Uploads a material and its VDIM (normal, diffuse and specular maps as `Rgba16Float`,
    /// the packed VDIM in its [`VdimFormat`], R as `Rg32Float`).
    pub fn upload_material(
        &self,
        material: &FlatMaterial,
        vdim: &VdimTexture,
    ) -> Result<GpuMaterial> {
        material.validate()?;
        let half4 = |v: &[[f32; 3]]| -> Vec<u16> {
            v.iter()
                .flat_map(|c| [c[0], c[1], c[2], 0.0].map(|x| f16::from_f32(x).to_bits()))
                .collect()
        };
        let p = &vdim.packed;
        let vdim_tex = match vdim.format {
            VdimFormat::Rgba16Float => self.texture(
                "packed vdim",
                (p.width, p.height),
                wgpu::TextureFormat::Rgba16Float,
                bytemuck::cast_slice(&half4(&p.texels)),
            )?,
            VdimFormat::Rgba32Float => {
                if !self
                    .device
                    .features()
                    .contains(wgpu::Features::FLOAT32_FILTERABLE)
                {
                    return Err(GpuError::MissingFeature(
                        "FLOAT32_FILTERABLE (needed by an Rgba32Float VDIM; use Rgba16Float)",
                    ));
                }
                self.texture(
                    "packed vdim",
                    (p.width, p.height),
                    wgpu::TextureFormat::Rgba32Float,
                    bytemuck::cast_slice(&vdim.rgba_f32()),
                )?
            }
        };
        let n = p.resolution;
        let reference = self.texture(
            "vdim reference",
            (n, n),
            wgpu::TextureFormat::Rg32Float,
            bytemuck::cast_slice(&vdim.reference),
        )?;
        let m = material.resolution;
        let map = |label, values: &[[f32; 3]]| {
            let texels = half4(values);
            let format = wgpu::TextureFormat::Rgba16Float;
            self.texture(label, (m, m), format, bytemuck::cast_slice(&texels))
        };
        let normals = map("normal map", &material.normals)?;
        let diffuse = map("diffuse map", &material.diffuse)?;
        let (side, lobes) = material.specular.texels(m);
        let lobes: Vec<u16> = lobes
            .iter()
            .flat_map(|c| c.map(|x| f16::from_f32(x).to_bits()))
            .collect();
        let specular = self.texture(
            "specular map",
            (side, side),
            wgpu::TextureFormat::Rgba16Float,
            bytemuck::cast_slice(&lobes),
        )?;
        let views: Vec<wgpu::TextureView> = [&vdim_tex, &reference, &normals, &diffuse, &specular]
            .iter()
            .map(|t| t.create_view(&Default::default()))
            .collect();
        // Bindings 0..=3: the first four textures above; 4: clamp sampler; 5: repeat sampler;
        // 6: the specular map.
        let entries: Vec<wgpu::BindGroupEntry> = views[..4]
            .iter()
            .map(wgpu::BindingResource::TextureView)
            .chain([
                wgpu::BindingResource::Sampler(&self.clamp_sampler),
                wgpu::BindingResource::Sampler(&self.repeat_sampler),
                wgpu::BindingResource::TextureView(&views[4]),
            ])
            .enumerate()
            .map(|(binding, resource)| wgpu::BindGroupEntry {
                binding: binding as u32,
                resource,
            })
            .collect();
        let bind_group = self.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("material"),
            layout: &self.material_layout,
            entries: &entries,
        });
        Ok(GpuMaterial {
            params: MaterialParams::of(material, vdim),
            bind_group,
            _textures: vec![vdim_tex, reference, normals, diffuse, specular],
        })
    }

    /// A depth buffer for a `width × height` target.
    pub fn depth_target(&self, width: u32, height: u32) -> wgpu::TextureView {
        self.device
            .create_texture(&texture_2d(
                "depth",
                width,
                height,
                DEPTH_FORMAT,
                wgpu::TextureUsages::RENDER_ATTACHMENT,
            ))
            .create_view(&Default::default())
    }

    /// Writes the frame uniform and records one frame (clear + draw) into `encoder`. The
    /// uniform write takes effect at the next submit, so submit one frame at a time.
    pub fn encode_frame(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        color: &wgpu::TextureView,
        depth: &wgpu::TextureView,
        mesh: &GpuMesh,
        material: &GpuMaterial,
        settings: &RenderSettings,
    ) {
        let encode = self.shader_encodes_srgb();
        let u = FrameUniform::new(settings, &material.params, encode);
        self.queue
            .write_buffer(&self.uniform, 0, bytemuck::bytes_of(&u));
        let bg = if encode {
            settings.background.map(|c| f64::from(srgb8(c)) / 255.0)
        } else {
            settings.background.map(f64::from)
        };
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("flat_btf"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: color,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color {
                        r: bg[0],
                        g: bg[1],
                        b: bg[2],
                        a: 0.0,
                    }),
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: depth,
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(1.0),
                    store: wgpu::StoreOp::Store,
                }),
                stencil_ops: None,
            }),
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, &self.frame_group, &[]);
        pass.set_bind_group(1, &material.bind_group, &[]);
        pass.set_vertex_buffer(0, mesh.vertices.slice(..));
        pass.set_index_buffer(mesh.indices.slice(..), wgpu::IndexFormat::Uint32);
        pass.draw_indexed(0..mesh.index_count, 0, 0..1);
    }

    fn offscreen(&self, width: u32, height: u32) -> Result<wgpu::Texture> {
        if self.color_format != HEADLESS_FORMAT {
            return Err(param(
                "renderer colour format for headless rendering",
                format!("{:?}", self.color_format),
                "Rgba8Unorm (Renderer::new)",
            ));
        }
        Ok(self.device.create_texture(&texture_2d(
            "offscreen colour",
            width,
            height,
            HEADLESS_FORMAT,
            wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
        )))
    }

    fn wait(&self) -> Result<()> {
        self.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map(|_| ())
            .map_err(|e| GpuError::Readback(e.to_string()))
    }

    /// Renders one frame headless and reads it back (alpha = coverage).
    pub fn render(
        &self,
        mesh: &GpuMesh,
        material: &GpuMaterial,
        settings: &RenderSettings,
    ) -> Result<RgbaImage> {
        settings.validate()?;
        let (w, h) = (settings.width, settings.height);
        let target = self.offscreen(w, h)?;
        let view = target.create_view(&Default::default());
        let depth = self.depth_target(w, h);
        let mut encoder = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor { label: None });
        self.encode_frame(&mut encoder, &view, &depth, mesh, material, settings);
        self.queue.submit([encoder.finish()]);
        self.read_texture(&target)
    }

    /// Reads a 2D RGBA8 or BGRA8 texture (unorm or sRGB: the stored codes) with `COPY_SRC`
    /// usage back as RGBA, after the work submitted so far.
    pub fn read_texture(&self, texture: &wgpu::Texture) -> Result<RgbaImage> {
        use wgpu::TextureFormat as F;
        let bgra = match texture.format() {
            F::Rgba8Unorm | F::Rgba8UnormSrgb => false,
            F::Bgra8Unorm | F::Bgra8UnormSrgb => true,
            other => {
                return Err(param(
                    "texture format to read back",
                    format!("{other:?}"),
                    "Rgba8Unorm(Srgb) or Bgra8Unorm(Srgb)",
                ));
            }
        };
        let (w, h) = (texture.width(), texture.height());
        let row = (w * 4).div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT)
            * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
        let buffer = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("readback"),
            size: u64::from(row) * u64::from(h),
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let mut encoder = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor { label: None });
        encoder.copy_texture_to_buffer(
            wgpu::TexelCopyTextureInfo {
                texture,
                mip_level: 0,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            wgpu::TexelCopyBufferInfo {
                buffer: &buffer,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(row),
                    rows_per_image: Some(h),
                },
            },
            wgpu::Extent3d {
                width: w,
                height: h,
                depth_or_array_layers: 1,
            },
        );
        self.queue.submit([encoder.finish()]);
        let slice = buffer.slice(..);
        let (tx, rx) = std::sync::mpsc::channel();
        slice.map_async(wgpu::MapMode::Read, move |r| {
            let _ = tx.send(r);
        });
        self.wait()?;
        rx.recv()
            .map_err(|e| GpuError::Readback(e.to_string()))?
            .map_err(|e| GpuError::Readback(e.to_string()))?;
        let data = slice
            .get_mapped_range()
            .map_err(|e| GpuError::Readback(e.to_string()))?;
        let mut pixels = Vec::with_capacity((w * h) as usize);
        for y in 0..h as usize {
            let line = &data[y * row as usize..y * row as usize + w as usize * 4];
            pixels.extend(line.chunks_exact(4).map(|p| {
                if bgra {
                    [p[2], p[1], p[0], p[3]]
                } else {
                    [p[0], p[1], p[2], p[3]]
                }
            }));
        }
        drop(data);
        buffer.unmap();
        Ok(RgbaImage {
            width: w,
            height: h,
            pixels,
        })
    }

    /// Renders one frame and writes it as PNG to `path`.
    pub fn render_png(
        &self,
        mesh: &GpuMesh,
        material: &GpuMaterial,
        settings: &RenderSettings,
        path: &Path,
    ) -> Result<RgbaImage> {
        let img = self.render(mesh, material, settings)?;
        img.save_png(path)?;
        Ok(img)
    }

    /// Renders `frames` frames (one submit each, after 3 warm-up frames) to an offscreen
    /// target and waits for the GPU: fps = frames finished / seconds.
    pub fn measure_fps(
        &self,
        mesh: &GpuMesh,
        material: &GpuMaterial,
        settings: &RenderSettings,
        frames: usize,
    ) -> Result<FpsStat> {
        settings.validate()?;
        if frames == 0 {
            return Err(param("frame count", frames, ">= 1"));
        }
        let (w, h) = (settings.width, settings.height);
        let target = self.offscreen(w, h)?;
        let view = target.create_view(&Default::default());
        let depth = self.depth_target(w, h);
        let frame = |k: usize| {
            let mut encoder = self
                .device
                .create_command_encoder(&wgpu::CommandEncoderDescriptor { label: None });
            let mut s = *settings;
            // a tiny orbit so no frame is a copy of the previous one
            s.camera.azimuth_deg += 1e-3 * k as f32;
            self.encode_frame(&mut encoder, &view, &depth, mesh, material, &s);
            self.queue.submit([encoder.finish()]);
        };
        for k in 0..3 {
            frame(k);
        }
        self.wait()?;
        // Frames are counted as the GPU reports them finished, not echoed from the request.
        let done = Arc::new(AtomicUsize::new(0));
        let start = Instant::now();
        for k in 0..frames {
            frame(k);
            let done = Arc::clone(&done);
            self.queue.on_submitted_work_done(move || {
                done.fetch_add(1, Ordering::Relaxed);
            });
        }
        self.wait()?;
        let seconds = start.elapsed().as_secs_f64();
        let finished = done.load(Ordering::Relaxed);
        Ok(FpsStat {
            frames: finished,
            seconds,
            fps: finished as f64 / seconds.max(1e-12),
            width: w,
            height: h,
            adapter: self.info.name.clone(),
            backend: self.info.backend.to_string(),
            device_type: format!("{:?}", self.info.device_type),
        })
    }
}

/// The descriptor of a `width × height` 2D texture with one mip level and one sample.
fn texture_2d(
    label: &str,
    width: u32,
    height: u32,
    format: wgpu::TextureFormat,
    usage: wgpu::TextureUsages,
) -> wgpu::TextureDescriptor<'_> {
    wgpu::TextureDescriptor {
        label: Some(label),
        size: wgpu::Extent3d {
            width,
            height,
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format,
        usage,
        view_formats: &[],
    }
}
