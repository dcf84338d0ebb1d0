//! The wgpu renderer: the scene drawn into its own colour and depth target, which egui shows
//! as an image. Each patch has its own corners on the GPU, so a patch can be drawn flat or
//! smooth and outlined; positions never change, and of the per-corner colours only those whose
//! patch or vertex changed are uploaded.

use bytemuck::{Pod, Zeroable};
use eframe::wgpu;
use glam::Mat4;

use crate::scene::Scene;

/// The shader, validated by a test.
pub const SHADER: &str = include_str!("../../shaders/scene.wgsl");

const COLOUR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8UnormSrgb;
const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
struct FixedCorner {
    position: [f32; 3],
    corner: [f32; 3],
}

/// What a corner shows: its radiosity (linear, before exposure) and an overlay colour.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct Shade {
    pub radiosity: [f32; 3],
    pub overlay: [f32; 4],
}

#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
struct ViewUniform {
    view_projection: [[f32; 4]; 4],
    params: [f32; 4],
}

/// The scene's patches as GPU corners: for each corner, its patch and its scene vertex.
#[derive(Clone, Debug)]
pub struct CornerLayout {
    fixed: Vec<FixedCorner>,
    indices: Vec<u32>,
    /// Per corner, (patch, scene vertex).
    pub corners: Vec<(u32, u32)>,
    /// Per patch, its first corner; the patch's corners follow contiguously.
    pub first_corner: Vec<u32>,
    /// Per scene vertex, the corners that are it (CSR: `vertex_offsets[v]..vertex_offsets[v+1]`).
    vertex_offsets: Vec<u32>,
    vertex_corners: Vec<u32>,
}

impl CornerLayout {
    pub fn new(scene: &Scene) -> CornerLayout {
        let mut fixed = Vec::new();
        let mut indices = Vec::new();
        let mut corners = Vec::new();
        let mut first_corner = Vec::with_capacity(scene.patches.len());
        for (i, patch) in scene.patches.iter().enumerate() {
            let first = fixed.len() as u32;
            first_corner.push(first);
            let uv: &[[f32; 3]] = if patch.is_quad() {
                &[[0.0, 0.0, 1.0], [1.0, 0.0, 1.0], [1.0, 1.0, 1.0], [0.0, 1.0, 1.0]]
            } else {
                &[[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]
            };
            for (v, corner) in patch.vertices().iter().zip(uv) {
                fixed.push(FixedCorner { position: scene.vertex(*v).position.to_array(), corner: *corner });
                corners.push((i as u32, v.0));
            }
            indices.extend([first, first + 1, first + 2]);
            if patch.is_quad() {
                indices.extend([first, first + 2, first + 3]);
            }
        }
        let mut vertex_offsets = vec![0u32; scene.vertices.len() + 1];
        for &(_, v) in &corners {
            vertex_offsets[v as usize + 1] += 1;
        }
        for i in 1..vertex_offsets.len() {
            vertex_offsets[i] += vertex_offsets[i - 1];
        }
        let mut fill = vertex_offsets.clone();
        let mut vertex_corners = vec![0u32; corners.len()];
        for (c, &(_, v)) in corners.iter().enumerate() {
            vertex_corners[fill[v as usize] as usize] = c as u32;
            fill[v as usize] += 1;
        }
        CornerLayout { fixed, indices, corners, first_corner, vertex_offsets, vertex_corners }
    }

    pub fn corner_count(&self) -> usize {
        self.corners.len()
    }

    /// The corners of a patch.
    pub fn patch_corners(&self, patch: u32) -> std::ops::Range<u32> {
        let start = self.first_corner[patch as usize];
        let end = self.first_corner.get(patch as usize + 1).copied().unwrap_or(self.corners.len() as u32);
        start..end
    }

    /// The corners that are scene vertex `v`.
    pub fn vertex_corners(&self, v: u32) -> &[u32] {
        &self.vertex_corners[self.vertex_offsets[v as usize] as usize..self.vertex_offsets[v as usize + 1] as usize]
    }
}

/// How a view is drawn this frame.
#[derive(Clone, Copy, Debug)]
pub struct DrawParams {
    pub view_projection: Mat4,
    pub exposure: f32,
    pub edges: bool,
    pub overlay_strength: f32,
}

/// What every view of a scene draws with: the pipeline and the scene's fixed corners and
/// indices, made once and shared by the panes.
pub struct SceneRenderer {
    pipeline: wgpu::RenderPipeline,
    bind_group_layout: wgpu::BindGroupLayout,
    fixed: wgpu::Buffer,
    indices: wgpu::Buffer,
    index_count: u32,
    corner_count: usize,
}

/// One view of the scene: its corners' shades, its camera, its target, and the egui texture
/// showing it.
pub struct SceneView {
    shades: wgpu::Buffer,
    uniform: wgpu::Buffer,
    bind_group: wgpu::BindGroup,
    target: Option<Target>,
}

struct Target {
    size: [u32; 2],
    colour: wgpu::TextureView,
    depth: wgpu::TextureView,
    texture_id: egui::TextureId,
}

impl SceneRenderer {
    pub fn new(device: &wgpu::Device, layout: &CornerLayout) -> SceneRenderer {
        use wgpu::util::DeviceExt;
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("grouprad scene"),
            source: wgpu::ShaderSource::Wgsl(SHADER.into()),
        });
        let bind_group_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("grouprad view"),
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
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("grouprad scene"),
            bind_group_layouts: &[Some(&bind_group_layout)],
            immediate_size: 0,
        });
        let fixed_attributes = wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3];
        let shade_attributes = wgpu::vertex_attr_array![2 => Float32x3, 3 => Float32x4];
        let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("grouprad scene"),
            layout: Some(&pipeline_layout),
            vertex: wgpu::VertexState {
                module: &module,
                entry_point: Some("vs_main"),
                compilation_options: Default::default(),
                buffers: &[
                    Some(wgpu::VertexBufferLayout {
                        array_stride: std::mem::size_of::<FixedCorner>() as u64,
                        step_mode: wgpu::VertexStepMode::Vertex,
                        attributes: &fixed_attributes,
                    }),
                    Some(wgpu::VertexBufferLayout {
                        array_stride: std::mem::size_of::<Shade>() as u64,
                        step_mode: wgpu::VertexStepMode::Vertex,
                        attributes: &shade_attributes,
                    }),
                ],
            },
            // Patches are one-sided, but the back of a wall is still in the way: draw both.
            primitive: wgpu::PrimitiveState { cull_mode: None, ..Default::default() },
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
                    format: COLOUR_FORMAT,
                    blend: None,
                    write_mask: wgpu::ColorWrites::ALL,
                })],
            }),
            multiview_mask: None,
            cache: None,
        });
        let fixed = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("grouprad corners"),
            contents: bytemuck::cast_slice(&layout.fixed),
            usage: wgpu::BufferUsages::VERTEX,
        });
        let indices = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("grouprad indices"),
            contents: bytemuck::cast_slice(&layout.indices),
            usage: wgpu::BufferUsages::INDEX,
        });
        SceneRenderer {
            pipeline,
            bind_group_layout,
            fixed,
            indices,
            index_count: layout.indices.len() as u32,
            corner_count: layout.corner_count(),
        }
    }
}

impl SceneView {
    pub fn new(device: &wgpu::Device, renderer: &SceneRenderer) -> SceneView {
        let shades = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("grouprad shades"),
            size: (renderer.corner_count.max(1) * std::mem::size_of::<Shade>()) as u64,
            usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let uniform = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("grouprad view"),
            size: std::mem::size_of::<ViewUniform>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("grouprad view"),
            layout: &renderer.bind_group_layout,
            entries: &[wgpu::BindGroupEntry { binding: 0, resource: uniform.as_entire_binding() }],
        });
        SceneView { shades, uniform, bind_group, target: None }
    }

    /// Uploads the shades of corners `start..start + shades.len()`.
    pub fn upload(&self, queue: &wgpu::Queue, start: u32, shades: &[Shade]) {
        if !shades.is_empty() {
            let offset = start as u64 * std::mem::size_of::<Shade>() as u64;
            queue.write_buffer(&self.shades, offset, bytemuck::cast_slice(shades));
        }
    }

    /// Draws the view with `renderer` at `size` pixels and returns the egui texture that shows
    /// it.
    pub fn draw(
        &mut self,
        renderer: &SceneRenderer,
        render_state: &eframe::egui_wgpu::RenderState,
        size: [u32; 2],
        params: &DrawParams,
    ) -> egui::TextureId {
        let device = &render_state.device;
        let size = [size[0].clamp(1, 8192), size[1].clamp(1, 8192)];
        if self.target.as_ref().is_none_or(|t| t.size != size) {
            let texture = |format, usage| {
                device
                    .create_texture(&wgpu::TextureDescriptor {
                        label: Some("grouprad view target"),
                        size: wgpu::Extent3d { width: size[0], height: size[1], depth_or_array_layers: 1 },
                        mip_level_count: 1,
                        sample_count: 1,
                        dimension: wgpu::TextureDimension::D2,
                        format,
                        usage,
                        view_formats: &[],
                    })
                    .create_view(&Default::default())
            };
            let colour =
                texture(COLOUR_FORMAT, wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING);
            let depth = texture(DEPTH_FORMAT, wgpu::TextureUsages::RENDER_ATTACHMENT);
            let mut egui_renderer = render_state.renderer.write();
            let texture_id = match &self.target {
                Some(old) => {
                    egui_renderer.update_egui_texture_from_wgpu_texture(
                        device,
                        &colour,
                        wgpu::FilterMode::Linear,
                        old.texture_id,
                    );
                    old.texture_id
                }
                None => egui_renderer.register_native_texture(device, &colour, wgpu::FilterMode::Linear),
            };
            self.target = Some(Target { size, colour, depth, texture_id });
        }
        let target = self.target.as_ref().expect("made above");
        let uniform = ViewUniform {
            view_projection: params.view_projection.to_cols_array_2d(),
            params: [params.exposure, if params.edges { 1.0 } else { 0.0 }, params.overlay_strength, 0.0],
        };
        render_state.queue.write_buffer(&self.uniform, 0, bytemuck::bytes_of(&uniform));
        let mut encoder = device.create_command_encoder(&Default::default());
        {
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("grouprad scene"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: &target.colour,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color { r: 0.02, g: 0.02, b: 0.025, a: 1.0 }),
                        store: wgpu::StoreOp::Store,
                    },
                })],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: &target.depth,
                    depth_ops: Some(wgpu::Operations { load: wgpu::LoadOp::Clear(1.0), store: wgpu::StoreOp::Store }),
                    stencil_ops: None,
                }),
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            pass.set_pipeline(&renderer.pipeline);
            pass.set_bind_group(0, &self.bind_group, &[]);
            pass.set_vertex_buffer(0, renderer.fixed.slice(..));
            pass.set_vertex_buffer(1, self.shades.slice(..));
            pass.set_index_buffer(renderer.indices.slice(..), wgpu::IndexFormat::Uint32);
            pass.draw_indexed(0..renderer.index_count, 0, 0..1);
        }
        render_state.queue.submit([encoder.finish()]);
        target.texture_id
    }
}
