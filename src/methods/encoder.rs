//! Records one frame's passes and counts them; every method is a sequence of these calls.

use std::ops::Range;

use crate::gpu::pipelines::{BlendOrder, Pipelines};
use crate::gpu::targets::{EyeTarget, LightSet};
use crate::gpu::GpuContext;
use crate::slicer::SliceStack;

/// One frame under construction: what every pass needs, and the pass and draw counts so far.
pub struct FrameEncoder<'a> {
    pub ctx: &'a GpuContext,
    pub pipelines: &'a mut Pipelines,
    pub frame_group: &'a wgpu::BindGroup,
    /// Bound where a pass reads no light buffers.
    pub no_light_group: &'a wgpu::BindGroup,
    pub vertices: &'a wgpu::Buffer,
    pub stack: &'a SliceStack,
    pub eye: &'a EyeTarget,
    pub order: BlendOrder,
    pub encoder: wgpu::CommandEncoder,
    pub passes: u32,
    pub draws: u32,
    /// Texture-to-texture copies (no pass, no draw).
    pub copies: u32,
    /// Where the frame's first pass writes its start time (index 0) and its last pass its end
    /// (index 1), and how many passes the frame will have.
    pub timestamps: Option<(&'a wgpu::QuerySet, u32)>,
    /// Light-buffer texels in use (light passes draw and copy only these).
    pub light_size: [u32; 2],
    eye_cleared: bool,
}

/// Draws confined to the `size` corner of a larger target.
fn confine(pass: &mut wgpu::RenderPass<'_>, size: [u32; 2]) {
    pass.set_viewport(0.0, 0.0, size[0] as f32, size[1] as f32, 0.0, 1.0);
    pass.set_scissor_rect(0, 0, size[0], size[1]);
}

impl<'a> FrameEncoder<'a> {
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        ctx: &'a GpuContext,
        pipelines: &'a mut Pipelines,
        frame_group: &'a wgpu::BindGroup,
        no_light_group: &'a wgpu::BindGroup,
        vertices: &'a wgpu::Buffer,
        stack: &'a SliceStack,
        eye: &'a EyeTarget,
        order: BlendOrder,
    ) -> Self {
        let encoder = ctx
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("frame encoder"),
            });
        FrameEncoder {
            ctx,
            pipelines,
            frame_group,
            no_light_group,
            vertices,
            stack,
            eye,
            order,
            encoder,
            passes: 0,
            draws: 0,
            copies: 0,
            timestamps: None,
            light_size: [1, 1],
            eye_cleared: false,
        }
    }

    /// Timestamp writes for the pass about to begin: start on the first, end on the last.
    fn stamp(&self) -> Option<wgpu::RenderPassTimestampWrites<'a>> {
        let (qs, expected) = self.timestamps?;
        let first = (self.passes == 0).then_some(0);
        let last = (self.passes + 1 == expected).then_some(1);
        (first.is_some() || last.is_some()).then_some(wgpu::RenderPassTimestampWrites {
            query_set: qs,
            beginning_of_pass_write_index: first,
            end_of_pass_write_index: last,
        })
    }

    /// Vertices of slices `a..b`.
    pub fn range(&self, a: u32, b: u32) -> Range<u32> {
        self.stack.vertex_range(a, b)
    }

    /// The eye buffer's load op: the frame's first eye pass clears.
    fn eye_load(&mut self) -> wgpu::LoadOp<wgpu::Color> {
        let first = !self.eye_cleared;
        self.eye_cleared = true;
        if first {
            wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT)
        } else {
            wgpu::LoadOp::Load
        }
    }

    fn eye_size(&self) -> [u32; 2] {
        [self.eye.width, self.eye.height]
    }

    /// One eye pass drawing slices `a..b` in one draw; the first eye pass of the frame clears.
    pub fn eye_pass(&mut self, lights: Option<&wgpu::BindGroup>, a: u32, b: u32) {
        let pipeline = self
            .pipelines
            .eye(self.ctx, self.order, self.eye.format, None)
            .clone();
        let load = self.eye_load();
        let range = self.range(a, b);
        let size = self.eye_size();
        let stamp = self.stamp();
        let mut pass = self.encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            timestamp_writes: stamp,
            label: Some("eye pass"),
            color_attachments: &[Some(crate::gpu::targets::attachment(&self.eye.view, load))],
            ..Default::default()
        });
        confine(&mut pass, size);
        pass.set_pipeline(&pipeline);
        pass.set_bind_group(0, self.frame_group, &[]);
        pass.set_bind_group(1, lights.unwrap_or(self.no_light_group), &[]);
        pass.set_vertex_buffer(0, self.vertices.slice(..));
        if !range.is_empty() {
            pass.draw(range, 0..1);
            self.draws += 1;
        }
        self.passes += 1;
    }

    /// One light pass into every layer of `target`: optionally cleared to full light, then
    /// optionally seeded from the bound previous set (one full-screen draw), then slices `a..b`.
    pub fn light_pass(
        &mut self,
        target: &LightSet,
        group: &wgpu::BindGroup,
        clear: bool,
        seed: bool,
        slices: Option<(u32, u32)>,
    ) {
        let k = target.attachments.len() as u32;
        let format = target.texture.format();
        let draw_pipe = self
            .pipelines
            .light(self.ctx, k, format, false, None)
            .clone();
        let seed_pipe = seed.then(|| {
            self.pipelines
                .light(self.ctx, k, format, true, None)
                .clone()
        });
        let load = if clear {
            wgpu::LoadOp::Clear(wgpu::Color::WHITE)
        } else {
            wgpu::LoadOp::Load
        };
        let attachments: Vec<_> = target
            .attachments
            .iter()
            .map(|view| Some(crate::gpu::targets::attachment(view, load)))
            .collect();
        let light_size = self.light_size;
        let stamp = self.stamp();
        let mut pass = self.encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            timestamp_writes: stamp,
            label: Some("light pass"),
            color_attachments: &attachments,
            ..Default::default()
        });
        confine(&mut pass, light_size);
        pass.set_bind_group(0, self.frame_group, &[]);
        pass.set_bind_group(1, group, &[]);
        if let Some(p) = seed_pipe {
            pass.set_pipeline(&p);
            pass.draw(0..3, 0..1);
            self.draws += 1;
        }
        if let Some((a, b)) = slices {
            let range = self.stack.vertex_range(a, b);
            pass.set_pipeline(&draw_pipe);
            pass.set_vertex_buffer(0, self.vertices.slice(..));
            if !range.is_empty() {
                pass.draw(range, 0..1);
                self.draws += 1;
            }
        }
        self.passes += 1;
    }

    /// One render pass for the eye pass of slices `eye.0..eye.1`, reading `eye_group`, and the
    /// light pass of slices `light.0..light.1` into every attachment of `target` (seeded before),
    /// which the eye pass does not read: half the passes of a light pass and an eye pass each.
    pub fn fused_pass(
        &mut self,
        eye_group: &wgpu::BindGroup,
        eye: (u32, u32),
        target: &LightSet,
        light_group: &wgpu::BindGroup,
        light: (u32, u32),
    ) {
        let k = target.attachments.len() as u32;
        let format = target.texture.format();
        let eye_format = self.eye.format;
        let eye_pipe = self
            .pipelines
            .eye(self.ctx, self.order, eye_format, Some((k, format)))
            .clone();
        let light_pipe = self
            .pipelines
            .light(self.ctx, k, format, false, Some(eye_format))
            .clone();
        let load = self.eye_load();
        let mut attachments = vec![Some(crate::gpu::targets::attachment(&self.eye.view, load))];
        attachments.extend(
            target
                .attachments
                .iter()
                .map(|v| Some(crate::gpu::targets::attachment(v, wgpu::LoadOp::Load))),
        );
        let (eye_range, light_range) = (self.range(eye.0, eye.1), self.range(light.0, light.1));
        let (eye_size, light_size) = (self.eye_size(), self.light_size);
        let stamp = self.stamp();
        let mut pass = self.encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            timestamp_writes: stamp,
            label: Some("eye + light pass"),
            color_attachments: &attachments,
            ..Default::default()
        });
        pass.set_bind_group(0, self.frame_group, &[]);
        pass.set_vertex_buffer(0, self.vertices.slice(..));
        for (pipe, group, range, size) in [
            (&eye_pipe, eye_group, eye_range, eye_size),
            (&light_pipe, light_group, light_range, light_size),
        ] {
            if !range.is_empty() {
                confine(&mut pass, size);
                pass.set_pipeline(pipe);
                pass.set_bind_group(1, group, &[]);
                pass.draw(range, 0..1);
                self.draws += 1;
            }
        }
        self.passes += 1;
    }

    /// Copies the used part of one layer of a light set into a layer of another (seeding a pass
    /// without a draw).
    pub fn copy_layer(&mut self, from: &LightSet, from_layer: u32, to: &LightSet, to_layer: u32) {
        let size = self.light_size;
        self.encoder.copy_texture_to_texture(
            wgpu::TexelCopyTextureInfo {
                texture: &from.texture,
                mip_level: 0,
                origin: wgpu::Origin3d {
                    x: 0,
                    y: 0,
                    z: from_layer,
                },
                aspect: wgpu::TextureAspect::All,
            },
            wgpu::TexelCopyTextureInfo {
                texture: &to.texture,
                mip_level: 0,
                origin: wgpu::Origin3d {
                    x: 0,
                    y: 0,
                    z: to_layer,
                },
                aspect: wgpu::TextureAspect::All,
            },
            wgpu::Extent3d {
                width: size[0],
                height: size[1],
                depth_or_array_layers: 1,
            },
        );
        self.copies += 1;
    }

    /// paper variant: fold this pass's light buffers (and the attenuation so far) into `target`.
    pub fn fold_pass(&mut self, target: &LightSet, group: &wgpu::BindGroup, first: bool) {
        let format = target.texture.format();
        let pipe = self.pipelines.fold(self.ctx, first, format).clone();
        let light_size = self.light_size;
        let stamp = self.stamp();
        let mut pass = self.encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            timestamp_writes: stamp,
            label: Some("fold pass"),
            color_attachments: &[Some(crate::gpu::targets::attachment(
                &target.attachments[0],
                wgpu::LoadOp::Clear(wgpu::Color::WHITE),
            ))],
            ..Default::default()
        });
        confine(&mut pass, light_size);
        pass.set_pipeline(&pipe);
        pass.set_bind_group(0, self.frame_group, &[]);
        pass.set_bind_group(1, group, &[]);
        pass.draw(0..3, 0..1);
        self.draws += 1;
        self.passes += 1;
    }

    /// Ends the frame; a frame with nothing to draw still clears the eye buffer (one pass).
    pub fn finish(self) -> (wgpu::CommandBuffer, u32, u32) {
        let (e, p, d) = self.finish_encoder();
        (e.finish(), p, d)
    }

    /// [`FrameEncoder::finish`], leaving the encoder open for more commands.
    pub fn finish_encoder(mut self) -> (wgpu::CommandEncoder, u32, u32) {
        if !self.eye_cleared {
            let stamp = self.stamp();
            let _ = self.encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                timestamp_writes: stamp,
                label: Some("clear eye buffer"),
                color_attachments: &[Some(crate::gpu::targets::attachment(
                    &self.eye.view,
                    wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT),
                ))],
                ..Default::default()
            });
            self.passes += 1;
        }
        (self.encoder, self.passes, self.draws)
    }
}
