//! Slice geometry on the GPU: one vertex buffer holding every slice, rebuilt only when the axis, N or
//! the visible boxes change.

use glam::DVec3;

use crate::gpu::GpuContext;
use crate::slicer::{BoxSet, SliceStack, SliceVertex};

/// The slices of the current frame and the buffer they live in.
pub struct GpuGeometry {
    pub stack: SliceStack,
    pub buffer: wgpu::Buffer,
    /// What the stack was built for; equal keys mean the buffer is already right.
    key: Option<GeometryKey>,
}

/// Bit patterns of (box, sweep, count) and the box set's id: equal keys, equal geometry.
type GeometryKey = ([u64; 3], [u64; 3], u32, u64);

fn bits(v: DVec3) -> [u64; 3] {
    [v.x.to_bits(), v.y.to_bits(), v.z.to_bits()]
}

impl GpuGeometry {
    pub fn new(ctx: &GpuContext) -> Self {
        GpuGeometry {
            stack: SliceStack::new(DVec3::ONE, DVec3::Z, 1),
            buffer: Self::alloc(ctx, 1 << 16),
            key: None,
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

    /// Makes the buffer hold `count` slices of the box `e` along `sweep`, cut from the boxes of
    /// `visible`; a no-op when nothing changed. The buffer only ever grows (doubling), so a
    /// moving camera allocates nothing.
    pub fn update(
        &mut self,
        ctx: &GpuContext,
        e: DVec3,
        visible: &BoxSet,
        sweep: DVec3,
        count: u32,
    ) {
        let key = (bits(e), bits(sweep), count, visible.id);
        if self.key == Some(key) {
            return;
        }
        self.stack.rebuild_boxes(e, &visible.boxes, sweep, count);
        let bytes = std::mem::size_of_val(self.stack.vertices.as_slice()) as u64;
        if bytes > self.buffer.size() {
            self.buffer = Self::alloc(ctx, bytes.next_power_of_two());
        }
        ctx.queue
            .write_buffer(&self.buffer, 0, bytemuck::cast_slice(&self.stack.vertices));
        self.key = Some(key);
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
