//! GPU queries a view may run over a frame: two timestamps (the first pass's start, the last
//! pass's end) and one fragment count per draw, with the buffers that bring them back.

use crate::error::Result;
use crate::gpu::readback::read_buffer;
use crate::gpu::GpuContext;

fn query_buffers(d: &wgpu::Device, what: &str, bytes: u64) -> (wgpu::Buffer, wgpu::Buffer) {
    let buffer = |label: String, usage| {
        d.create_buffer(&wgpu::BufferDescriptor {
            label: Some(&label),
            size: bytes,
            usage,
            mapped_at_creation: false,
        })
    };
    (
        buffer(
            format!("{what} resolve"),
            wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC,
        ),
        buffer(
            format!("{what} readback"),
            wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        ),
    )
}

/// Two timestamps per frame.
pub struct GpuTimer {
    pub queries: wgpu::QuerySet,
    resolve: wgpu::Buffer,
    read: wgpu::Buffer,
}

impl GpuTimer {
    pub fn new(d: &wgpu::Device) -> Self {
        let (resolve, read) = query_buffers(d, "timestamp", 16);
        GpuTimer {
            queries: d.create_query_set(&wgpu::QuerySetDescriptor {
                label: Some("frame timestamps"),
                ty: wgpu::QueryType::Timestamp,
                count: 2,
            }),
            resolve,
            read,
        }
    }

    /// Copies the frame's timestamps where [`GpuTimer::read_ms`] reads them.
    pub fn resolve(&self, enc: &mut wgpu::CommandEncoder) {
        enc.resolve_query_set(&self.queries, 0..2, &self.resolve, 0);
        enc.copy_buffer_to_buffer(&self.resolve, 0, &self.read, 0, 16);
    }

    /// Milliseconds from the first pass's start to the last pass's end (waits for the frame).
    pub fn read_ms(&self, ctx: &GpuContext) -> Result<f64> {
        let stamps: [u64; 2] = bytemuck::pod_read_unaligned(&read_buffer(ctx, &self.read)?);
        let period = ctx.queue.get_timestamp_period() as f64;
        Ok(stamps[1].wrapping_sub(stamps[0]) as f64 * period / 1e6)
    }
}

/// wgpu caps a query set at this many queries: frames with more draws are not counted.
pub const MAX_QUERIES: u32 = 4096;

/// One pipeline-statistics query per draw (fragment shader invocations).
pub struct FragmentCounter {
    pub queries: wgpu::QuerySet,
    resolve: wgpu::Buffer,
    read: wgpu::Buffer,
    pub capacity: u32,
}

impl FragmentCounter {
    pub fn new(d: &wgpu::Device, capacity: u32) -> Self {
        let capacity = capacity.clamp(1, MAX_QUERIES);
        let (resolve, read) = query_buffers(d, "fragment count", capacity as u64 * 8);
        FragmentCounter {
            queries: d.create_query_set(&wgpu::QuerySetDescriptor {
                label: Some("fragment counts"),
                ty: wgpu::QueryType::PipelineStatistics(
                    wgpu::PipelineStatisticsTypes::FRAGMENT_SHADER_INVOCATIONS,
                ),
                count: capacity,
            }),
            resolve,
            read,
            capacity,
        }
    }

    /// Copies the counts of the first `draws` draws where [`FragmentCounter::read`] reads them.
    pub fn resolve(&self, enc: &mut wgpu::CommandEncoder, draws: u32) {
        if draws > 0 {
            enc.resolve_query_set(&self.queries, 0..draws, &self.resolve, 0);
            enc.copy_buffer_to_buffer(&self.resolve, 0, &self.read, 0, draws as u64 * 8);
        }
    }

    /// The fragments of the first `draws` draws (waits for the frame).
    pub fn read(&self, ctx: &GpuContext, draws: u32) -> Result<u64> {
        let counts = read_buffer(ctx, &self.read)?;
        Ok(counts[..draws as usize * 8]
            .chunks_exact(8)
            .map(|b| u64::from_le_bytes(b.try_into().expect("8 bytes")))
            .sum())
    }
}
