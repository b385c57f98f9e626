//! Headless rendering with wgpu: Lambert shading with smooth normals, one key light plus
//! ambient, gamma-correct (sRGB) colour, and optional per-pixel instance ids and depth.
//!
//! On a machine without a GPU wgpu picks Mesa's lavapipe (Vulkan) or llvmpipe (GL); the setup
//! installs them. Every frame is uploaded whole: a scene is a few tens of thousands of
//! vertices, skinned on the CPU, so one buffer write per frame is simpler than caching.

use bytemuck::{Pod, Zeroable};
use nalgebra::Vector3;
use wgpu::util::DeviceExt;

use crate::camera::Camera;
use crate::error::{Result, SimError};

/// One vertex of a [`SceneMesh`], in world coordinates.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct Vertex {
    /// Position, m.
    pub position: [f32; 3],
    /// Unit normal.
    pub normal: [f32; 3],
    /// Linear RGB albedo in [0, 1].
    pub color: [f32; 3],
}

/// A triangle mesh to draw, already placed in the world.
#[derive(Debug, Clone, Default)]
pub struct SceneMesh {
    /// Vertices.
    pub vertices: Vec<Vertex>,
    /// Triangles, counter-clockwise seen from the side that is drawn: back faces are culled
    /// (half the rasteriser's work on closed bodies), so a room's walls face inward.
    pub indices: Vec<u32>,
    /// Written to the instance-id buffer; `0` means background (room, props, the arm).
    pub instance_id: u32,
}

/// What to draw and how it is lit.
#[derive(Debug, Clone)]
pub struct Scene {
    /// Meshes.
    pub meshes: Vec<SceneMesh>,
    /// Direction the key light travels (towards the scene), world frame.
    pub light_direction: Vector3<f32>,
    /// Key light linear RGB intensity.
    pub light_color: [f32; 3],
    /// Ambient linear RGB intensity.
    pub ambient: [f32; 3],
    /// Linear RGB of pixels nothing covers.
    pub background: [f32; 3],
}

impl Default for Scene {
    fn default() -> Self {
        Self {
            meshes: Vec::new(),
            light_direction: Vector3::new(-0.4, 0.3, -1.0),
            light_color: [0.85, 0.83, 0.8],
            ambient: [0.28, 0.29, 0.31],
            background: [0.55, 0.6, 0.65],
        }
    }
}

/// Which buffers to read back besides colour.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct RenderOptions {
    /// Read the per-pixel instance ids.
    pub instance_ids: bool,
    /// Read the per-pixel depth along the optical axis, m (`f32::INFINITY` where empty).
    pub depth: bool,
}

/// A rendered frame.
#[derive(Debug, Clone, PartialEq)]
pub struct RenderedFrame {
    /// Width, px.
    pub width: u32,
    /// Height, px.
    pub height: u32,
    /// sRGB colour, 3 bytes per pixel, rows top to bottom.
    pub rgb: Vec<u8>,
    /// Instance id per pixel, when asked for (at most [`MAX_INSTANCE_ID`], so one byte).
    pub instance_ids: Option<Vec<u8>>,
    /// Depth per pixel, m, when asked for.
    pub depth: Option<Vec<f32>>,
}

#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
struct Uniforms {
    clip_from_world: [[f32; 4]; 4],
    light_direction: [f32; 4],
    light_color: [f32; 4],
    ambient: [f32; 4],
}

#[repr(C)]
#[derive(Debug, Clone, Copy, Pod, Zeroable)]
struct DrawConstants {
    instance_id: u32,
    padding: [u32; 3],
}

const SHADER: &str = r"
struct Uniforms {
    clip_from_world: mat4x4<f32>,
    light_direction: vec4<f32>,
    light_color: vec4<f32>,
    ambient: vec4<f32>,
};
struct Draw { instance_id: u32, p0: u32, p1: u32, p2: u32 };
@group(0) @binding(0) var<uniform> u: Uniforms;
@group(1) @binding(0) var<uniform> draw: Draw;

struct VsOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) color: vec3<f32>,
};

// Lambert per vertex (Gouraud) with the smooth vertex normals: exact for the flat room, and
// on a body whose triangles cover a few pixels each the same as per pixel to within a grey
// level, while the rasteriser interpolates one colour instead of a normal and a colour and
// the fragment shader does no lighting (lavapipe spends most of a frame per pixel).
@vertex
fn vs_main(@location(0) position: vec3<f32>, @location(1) normal: vec3<f32>, @location(2) color: vec3<f32>) -> VsOut {
    var out: VsOut;
    out.clip = u.clip_from_world * vec4<f32>(position, 1.0);
    let lambert = max(dot(normalize(normal), -normalize(u.light_direction.xyz)), 0.0);
    let shade = u.ambient.rgb + u.light_color.rgb * lambert;
    out.color = srgb(clamp(color * shade, vec3<f32>(0.0), vec3<f32>(1.0)));
    return out;
}

// The sRGB transfer function, per vertex: the target is plain 8-bit, so the rasteriser writes
// the interpolated code values as they are instead of encoding every fragment (lavapipe's
// per-fragment encode was a large share of its per-pixel work).
fn srgb(linear: vec3<f32>) -> vec3<f32> {
    let low = linear * 12.92;
    let high = 1.055 * pow(linear, vec3<f32>(1.0 / 2.4)) - 0.055;
    return select(high, low, linear <= vec3<f32>(0.0031308));
}

// The instance id rides in alpha (exact: alpha is linear and 8-bit, ids are at most 255), so
// one target holds colour and ids; depth comes from the depth attachment. Back faces are
// culled, so every fragment is the outside of a surface.
@fragment
fn fs_main(in: VsOut) -> @location(0) vec4<f32> {
    return vec4<f32>(in.color, f32(draw.instance_id) / 255.0);
}
";

const COLOR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;
const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

/// Largest instance id a scene may use: ids are stored in the colour target's 8-bit alpha.
pub const MAX_INSTANCE_ID: u32 = 255;

/// Render targets of one size, kept between frames.
struct Targets {
    width: u32,
    height: u32,
    color: wgpu::Texture,
    depth: wgpu::Texture,
    readback: wgpu::Buffer,
    padded_row: u32,
}

/// A headless renderer on one wgpu device.
pub struct Renderer {
    device: wgpu::Device,
    queue: wgpu::Queue,
    pipeline: wgpu::RenderPipeline,
    frame_layout: wgpu::BindGroupLayout,
    draw_layout: wgpu::BindGroupLayout,
    adapter: wgpu::AdapterInfo,
    targets: Option<Targets>,
}

/// The first adapter of `backends` (`WGPU_ADAPTER_NAME` honoured); the error names the backends.
fn open_adapter(backends: wgpu::Backends) -> std::result::Result<wgpu::Adapter, String> {
    let mut descriptor = wgpu::InstanceDescriptor::new_without_display_handle_from_env();
    descriptor.backends = backends;
    let instance = wgpu::Instance::new(descriptor);
    pollster::block_on(wgpu::util::initialize_adapter_from_env_or_default(
        &instance, None,
    ))
    .map_err(|e| format!("{backends:?}: {e}"))
}

impl Renderer {
    /// Opens the first adapter wgpu finds (`WGPU_BACKEND`, `WGPU_ADAPTER_NAME` are honoured):
    /// a GPU when there is one, else Mesa's lavapipe or llvmpipe.
    pub fn new() -> Result<Self> {
        let adapter = match wgpu::Backends::from_env() {
            Some(chosen) => open_adapter(chosen),
            // Vulkan (lavapipe on a CPU-only machine) first, GL only where it is missing: asking
            // every backend at once makes Mesa's EGL print a driver error on headless machines.
            // When both fail, the error names both attempts.
            None => open_adapter(wgpu::Backends::PRIMARY).or_else(|primary| {
                open_adapter(wgpu::Backends::SECONDARY).map_err(|gl| format!("{primary}; {gl}"))
            }),
        }
        .map_err(SimError::NoAdapter)?;
        let info = adapter.get_info();
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("hri-sim"),
            required_limits: wgpu::Limits::downlevel_defaults().using_resolution(adapter.limits()),
            ..wgpu::DeviceDescriptor::default()
        }))
        .map_err(|e| SimError::Device(e.to_string()))?;

        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("lambert"),
            source: wgpu::ShaderSource::Wgsl(SHADER.into()),
        });
        let uniform_entry = |visibility| wgpu::BindGroupLayoutEntry {
            binding: 0,
            visibility,
            ty: wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Uniform,
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        };
        let frame_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("frame"),
            entries: &[uniform_entry(wgpu::ShaderStages::VERTEX)],
        });
        let draw_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("draw"),
            entries: &[uniform_entry(wgpu::ShaderStages::FRAGMENT)],
        });
        let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("lambert"),
            bind_group_layouts: &[Some(&frame_layout), Some(&draw_layout)],
            immediate_size: 0,
        });
        let attributes = wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Float32x3];
        let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("lambert"),
            layout: Some(&layout),
            vertex: wgpu::VertexState {
                module: &shader,
                entry_point: Some("vs_main"),
                compilation_options: wgpu::PipelineCompilationOptions::default(),
                buffers: &[Some(wgpu::VertexBufferLayout {
                    array_stride: std::mem::size_of::<Vertex>() as u64,
                    step_mode: wgpu::VertexStepMode::Vertex,
                    attributes: &attributes,
                })],
            },
            primitive: wgpu::PrimitiveState {
                topology: wgpu::PrimitiveTopology::TriangleList,
                cull_mode: Some(wgpu::Face::Back),
                ..wgpu::PrimitiveState::default()
            },
            depth_stencil: Some(wgpu::DepthStencilState {
                format: DEPTH_FORMAT,
                depth_write_enabled: Some(true),
                depth_compare: Some(wgpu::CompareFunction::Less),
                stencil: wgpu::StencilState::default(),
                bias: wgpu::DepthBiasState::default(),
            }),
            multisample: wgpu::MultisampleState::default(),
            fragment: Some(wgpu::FragmentState {
                module: &shader,
                entry_point: Some("fs_main"),
                compilation_options: wgpu::PipelineCompilationOptions::default(),
                targets: &[Some(COLOR_FORMAT.into())],
            }),
            multiview_mask: None,
            cache: None,
        });
        if let Some(error) = pollster::block_on(scope.pop()) {
            return Err(SimError::Device(format!(
                "the adapter '{}' ({:?}) cannot build the render pipeline: {error}",
                info.name, info.backend
            )));
        }
        Ok(Self {
            device,
            queue,
            pipeline,
            frame_layout,
            draw_layout,
            adapter: info,
            targets: None,
        })
    }

    /// Name and backend of the adapter in use, e.g. `llvmpipe (LLVM 15.0.6, 256 bits) / Vulkan`.
    #[must_use]
    pub fn adapter_description(&self) -> String {
        format!(
            "{} / {:?} ({:?})",
            self.adapter.name, self.adapter.backend, self.adapter.device_type
        )
    }

    fn targets(&mut self, width: u32, height: u32) -> &Targets {
        let stale = self
            .targets
            .as_ref()
            .is_none_or(|t| t.width != width || t.height != height);
        if stale {
            let texture = |label, format, usage| {
                self.device.create_texture(&wgpu::TextureDescriptor {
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
                })
            };
            let readable = wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC;
            // Both readable planes (colour, depth) have 4 bytes per pixel; rows are padded to
            // 256 bytes.
            let padded_row = (width * 4).div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT)
                * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
            let readback = self.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("readback"),
                size: u64::from(padded_row) * u64::from(height) * 2,
                usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
                mapped_at_creation: false,
            });
            self.targets = Some(Targets {
                width,
                height,
                color: texture("color", COLOR_FORMAT, readable),
                depth: texture("depth", DEPTH_FORMAT, readable),
                readback,
                padded_row,
            });
        }
        // Just filled when missing.
        self.targets.as_ref().expect("render targets exist")
    }

    /// Renders `scene` as seen by `camera`.
    pub fn render(
        &mut self,
        scene: &Scene,
        camera: &Camera,
        options: RenderOptions,
    ) -> Result<RenderedFrame> {
        let (width, height) = (camera.intrinsics.width, camera.intrinsics.height);
        if width == 0 || height == 0 {
            return Err(SimError::InvalidArgument {
                what: "image size",
                reason: format!("{width}×{height}; both sides must be at least 1 px"),
            });
        }
        let max = self.device.limits().max_texture_dimension_2d;
        if width > max || height > max {
            return Err(SimError::InvalidArgument {
                what: "image size",
                reason: format!("{width}×{height} exceeds this adapter's {max} px limit"),
            });
        }
        let clip = camera.clip_from_world().cast::<f32>();
        let light = scene.light_direction.normalize();
        let uniforms = Uniforms {
            clip_from_world: clip.into(),
            light_direction: [light.x, light.y, light.z, 0.0],
            light_color: [
                scene.light_color[0],
                scene.light_color[1],
                scene.light_color[2],
                0.0,
            ],
            ambient: [scene.ambient[0], scene.ambient[1], scene.ambient[2], 0.0],
        };
        let device = self.device.clone();
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let frame_buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("frame uniforms"),
            contents: bytemuck::bytes_of(&uniforms),
            usage: wgpu::BufferUsages::UNIFORM,
        });
        let frame_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("frame"),
            layout: &self.frame_layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: frame_buffer.as_entire_binding(),
            }],
        });
        struct Draw {
            vertices: wgpu::Buffer,
            indices: wgpu::Buffer,
            count: u32,
            group: wgpu::BindGroup,
        }
        let mut draws = Vec::with_capacity(scene.meshes.len());
        // Instances (people) first, background last: the room behind a person then fails the
        // depth test instead of being shaded and overwritten. Only exact depth ties could
        // change, and the order is fixed, so frames stay deterministic.
        let (instances, background): (Vec<&SceneMesh>, Vec<&SceneMesh>) = scene
            .meshes
            .iter()
            .filter(|m| !m.indices.is_empty())
            .partition(|m| m.instance_id != 0);
        for mesh in instances.into_iter().chain(background) {
            let count =
                u32::try_from(mesh.indices.len()).map_err(|_| SimError::InvalidArgument {
                    what: "mesh",
                    reason: "more than 2^32 indices".to_owned(),
                })?;
            if mesh.instance_id > MAX_INSTANCE_ID {
                return Err(SimError::InvalidArgument {
                    what: "mesh instance id",
                    reason: format!(
                        "{}; at most {MAX_INSTANCE_ID} (ids are stored in the colour target's alpha)",
                        mesh.instance_id
                    ),
                });
            }
            let constants = DrawConstants {
                instance_id: mesh.instance_id,
                padding: [0; 3],
            };
            let constants = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("draw uniforms"),
                contents: bytemuck::bytes_of(&constants),
                usage: wgpu::BufferUsages::UNIFORM,
            });
            draws.push(Draw {
                vertices: device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some("vertices"),
                    contents: bytemuck::cast_slice(&mesh.vertices),
                    usage: wgpu::BufferUsages::VERTEX,
                }),
                indices: device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some("indices"),
                    contents: bytemuck::cast_slice(&mesh.indices),
                    usage: wgpu::BufferUsages::INDEX,
                }),
                count,
                group: device.create_bind_group(&wgpu::BindGroupDescriptor {
                    label: Some("draw"),
                    layout: &self.draw_layout,
                    entries: &[wgpu::BindGroupEntry {
                        binding: 0,
                        resource: constants.as_entire_binding(),
                    }],
                }),
            });
        }

        let pipeline = self.pipeline.clone();
        let queue = self.queue.clone();
        let targets = self.targets(width, height);
        let color_view = targets
            .color
            .create_view(&wgpu::TextureViewDescriptor::default());
        let depth_view = targets
            .depth
            .create_view(&wgpu::TextureViewDescriptor::default());
        // The target holds sRGB code values (see the shader), so the clear colour is encoded.
        let bg = scene.background.map(|linear| {
            let linear = f64::from(linear).clamp(0.0, 1.0);
            if linear <= 0.003_130_8 {
                linear * 12.92
            } else {
                1.055 * linear.powf(1.0 / 2.4) - 0.055
            }
        });
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("frame"),
        });
        {
            let attachments = [Some(wgpu::RenderPassColorAttachment {
                view: &color_view,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    // Alpha 0: instance id 0, nothing drawn.
                    load: wgpu::LoadOp::Clear(wgpu::Color {
                        r: bg[0],
                        g: bg[1],
                        b: bg[2],
                        a: 0.0,
                    }),
                    store: wgpu::StoreOp::Store,
                },
            })];
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("scene"),
                color_attachments: &attachments,
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: &depth_view,
                    depth_ops: Some(wgpu::Operations {
                        load: wgpu::LoadOp::Clear(1.0),
                        store: if options.depth {
                            wgpu::StoreOp::Store
                        } else {
                            wgpu::StoreOp::Discard
                        },
                    }),
                    stencil_ops: None,
                }),
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            pass.set_pipeline(&pipeline);
            pass.set_bind_group(0, &frame_group, &[]);
            for draw in &draws {
                pass.set_bind_group(1, &draw.group, &[]);
                pass.set_vertex_buffer(0, draw.vertices.slice(..));
                pass.set_index_buffer(draw.indices.slice(..), wgpu::IndexFormat::Uint32);
                pass.draw_indexed(0..draw.count, 0, 0..1);
            }
        }
        let plane = u64::from(targets.padded_row) * u64::from(height);
        let mut planes = vec![(&targets.color, wgpu::TextureAspect::All)];
        if options.depth {
            planes.push((&targets.depth, wgpu::TextureAspect::DepthOnly));
        }
        for (i, (texture, aspect)) in planes.into_iter().enumerate() {
            encoder.copy_texture_to_buffer(
                wgpu::TexelCopyTextureInfo {
                    texture,
                    mip_level: 0,
                    origin: wgpu::Origin3d::ZERO,
                    aspect,
                },
                wgpu::TexelCopyBufferInfo {
                    buffer: &targets.readback,
                    layout: wgpu::TexelCopyBufferLayout {
                        offset: plane * i as u64,
                        bytes_per_row: Some(targets.padded_row),
                        rows_per_image: Some(height),
                    },
                },
                wgpu::Extent3d {
                    width,
                    height,
                    depth_or_array_layers: 1,
                },
            );
        }
        queue.submit([encoder.finish()]);
        if let Some(error) = pollster::block_on(scope.pop()) {
            return Err(SimError::Device(format!(
                "rendering the frame failed: {error}"
            )));
        }

        let readback = targets.readback.clone();
        let padded_row = targets.padded_row as usize;
        let (sender, receiver) = std::sync::mpsc::channel();
        readback
            .slice(..)
            .map_async(wgpu::MapMode::Read, move |result| {
                // The receiver lives until `recv` below returns.
                let _ = sender.send(result);
            });
        device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| SimError::Device(format!("waiting for the frame: {e}")))?;
        receiver
            .recv()
            .map_err(|e| SimError::Device(format!("readback callback lost: {e}")))?
            .map_err(|e| SimError::Device(format!("mapping the readback buffer: {e}")))?;
        let frame = {
            let mapped = readback
                .slice(..)
                .get_mapped_range()
                .map_err(|e| SimError::Device(format!("reading the readback buffer: {e}")))?;
            let bytes: &[u8] = &mapped;
            let (w, h) = (width as usize, height as usize);
            let plane = padded_row * h;
            let rows = |index: usize| (0..h).map(move |y| index * plane + y * padded_row);
            // Written in place, row by row: a per-pixel `extend` was a tenth of a frame.
            let mut rgb = vec![0u8; w * h * 3];
            for (out, start) in rgb.chunks_exact_mut(w * 3).zip(rows(0)) {
                let row = &bytes[start..start + w * 4];
                for (o, px) in out.chunks_exact_mut(3).zip(row.chunks_exact(4)) {
                    o.copy_from_slice(&px[..3]);
                }
            }
            let ids = options.instance_ids.then(|| {
                let mut ids = vec![0u8; w * h];
                for (out, start) in ids.chunks_exact_mut(w).zip(rows(0)) {
                    let row = &bytes[start..start + w * 4];
                    for (o, px) in out.iter_mut().zip(row.chunks_exact(4)) {
                        *o = px[3];
                    }
                }
                ids
            });
            // Depth along the optical axis from the depth buffer's d = f/(f−n) − f·n/((f−n)·z)
            // (see `Camera::clip_from_world`); the cleared 1.0 is "nothing here".
            let (near, far) = (camera.near as f32, camera.far as f32);
            let depth = options.depth.then(|| {
                let mut out = vec![0f32; w * h];
                for (out, start) in out.chunks_exact_mut(w).zip(rows(1)) {
                    let row = &bytes[start..start + w * 4];
                    for (o, b) in out.iter_mut().zip(row.chunks_exact(4)) {
                        let d = f32::from_le_bytes([b[0], b[1], b[2], b[3]]);
                        // Computed for every pixel and selected, so the loop vectorises.
                        let z = far * near / (far - d * (far - near));
                        *o = if d < 1.0 { z } else { f32::INFINITY };
                    }
                }
                out
            });
            RenderedFrame {
                width,
                height,
                rgb,
                instance_ids: ids,
                depth,
            }
        };
        readback.unmap();
        Ok(frame)
    }
}

impl RenderedFrame {
    /// Writes the colour image as an 8-bit RGB PNG.
    pub fn write_png(&self, path: &std::path::Path) -> Result<()> {
        let io = |source| SimError::Write {
            path: path.to_path_buf(),
            source,
        };
        let file = std::fs::File::create(path).map_err(io)?;
        let mut encoder = png::Encoder::new(std::io::BufWriter::new(file), self.width, self.height);
        encoder.set_color(png::ColorType::Rgb);
        encoder.set_depth(png::BitDepth::Eight);
        let mut writer = encoder
            .write_header()
            .map_err(|e| io(std::io::Error::other(e)))?;
        writer
            .write_image_data(&self.rgb)
            .map_err(|e| io(std::io::Error::other(e)))?;
        writer.finish().map_err(|e| io(std::io::Error::other(e)))
    }
}
