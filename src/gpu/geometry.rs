//! Slice geometry on the GPU: one vertex buffer holding every slice of a [`KeptStack`], uploaded
//! only when the stack was rebuilt.

use crate::gpu::GpuContext;
use crate::slicer::{KeptStack, SliceStack, SliceVertex};

/// The slices of the current frame and the buffer they live in.
pub struct GpuGeometry {
    /// The CPU stack, which frame setup keeps up to date.
    pub kept: KeptStack,
    pub buffer: wgpu::Buffer,
    /// The stack version the buffer holds.
    uploaded: Option<u64>,
}

impl GpuGeometry {
    pub fn new(ctx: &GpuContext) -> Self {
        GpuGeometry {
            kept: KeptStack::default(),
            buffer: Self::alloc(ctx, 1 << 16),
            uploaded: None,
        }
    }

    fn alloc(ctx: &GpuContext, bytes: u64) -> wgpu::Buffer {
        ctx.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("slice vertices"),
            size: bytes,
            usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        })
    }

    pub fn stack(&self) -> &SliceStack {
        &self.kept.stack
    }

    /// Uploads the stack where it changed since the last upload. The buffer only ever grows
    /// (doubling), so a moving camera allocates nothing.
    pub fn upload(&mut self, ctx: &GpuContext) {
        if self.uploaded == Some(self.kept.version) {
            return;
        }
        let vertices = &self.kept.stack.vertices;
        let bytes = std::mem::size_of_val(vertices.as_slice()) as u64;
        if bytes > self.buffer.size() {
            self.buffer = Self::alloc(ctx, bytes.next_power_of_two());
        }
        ctx.queue
            .write_buffer(&self.buffer, 0, bytemuck::cast_slice(vertices));
        self.uploaded = Some(self.kept.version);
    }

    pub fn layout() -> wgpu::VertexBufferLayout<'static> {
        const ATTRS: [wgpu::VertexAttribute; 2] =
            wgpu::vertex_attr_array![0 => Float32x3, 1 => Uint32];
        wgpu::VertexBufferLayout {
            array_stride: std::mem::size_of::<SliceVertex>() as u64,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &ATTRS,
        }
    }

    pub fn bytes(&self) -> u64 {
        self.buffer.size()
    }
}
