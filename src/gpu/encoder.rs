//! Records a frame plan: one render pass or copy per step, in order, counting what it records so
//! tests can hold it against the plan.

use crate::gpu::light_volume::{Entry, LightVolume, GROUP, SOFT_GROUP};
use crate::gpu::pipelines::{Axis, LightKey, Mask, Pipelines, Variant};
use crate::gpu::targets::{attachment, EyeTarget, ShadowTargets};
use crate::gpu::GpuContext;
use crate::plan::{BlendOrder, FramePlan, LayerRef, Pass, Reads, SeedFrom, Step};
use crate::slicer::SliceStack;

use crate::gpu::shaders::BLUR_LINES;

/// What recording a frame needs: the shared pipelines and bind groups, and one view's targets.
pub struct Recorder<'a> {
    pub ctx: &'a GpuContext,
    pub pipelines: &'a mut Pipelines,
    /// Group 0: the view's frame uniforms.
    pub frame_group: &'a wgpu::BindGroup,
    /// The light volume's build: its group 0 (the light volume a stand-in), its group 2 (the
    /// texture it writes, the grid) and its texels; where the view has one.
    pub light_build: Option<(&'a wgpu::BindGroup, &'a LightVolume)>,
    /// Group 1: the shared volume, TF and samplers.
    pub volume_group: &'a wgpu::BindGroup,
    /// Group 2 where a pass reads no light buffers.
    pub no_light_group: &'a wgpu::BindGroup,
    pub vertices: &'a wgpu::Buffer,
    pub stack: &'a SliceStack,
    pub eye: &'a EyeTarget,
    pub order: BlendOrder,
    /// What the slice shaders are specialised for.
    pub variant: Variant,
    pub shadows: Option<&'a ShadowTargets>,
    /// Where the first pass writes its start time (index 0) and the last its end (index 1).
    pub timestamps: Option<&'a wgpu::QuerySet>,
    /// Where each draw writes its fragment shader invocations (one query per draw, in order).
    pub statistics: Option<&'a wgpu::QuerySet>,
    /// Pixels the volume can cover (the plan's), `[x0, y0, x1, y1)`.
    pub footprint: [u32; 4],
    /// The termination mask and the bind group that reads the eye buffer, where the plan
    /// terminates rays.
    pub mask: Option<(&'a wgpu::TextureView, &'a wgpu::BindGroup)>,
}

/// Passes and draw calls recorded.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Recorded {
    pub passes: u32,
    pub draws: u32,
}

/// A light pass's own inputs: the set it writes, the sets it reads, whether it clears them to
/// full light first, and whether a full-screen draw seeds them.
#[derive(Clone, Copy)]
struct LightDraw {
    into: usize,
    reads: Reads,
    clear: bool,
    seed_draw: bool,
}

/// The draws of one pass, counted, each inside its fragment query where the frame counts them.
struct Draws<'a> {
    statistics: Option<&'a wgpu::QuerySet>,
    /// Draws of the frame before this pass (the index of this pass's first query).
    first: u32,
    made: u32,
}

impl Draws<'_> {
    /// Draws `range` (an empty range draws nothing, as the plan counts it).
    fn draw(&mut self, pass: &mut wgpu::RenderPass<'_>, range: std::ops::Range<u32>) {
        if range.is_empty() {
            return;
        }
        match self.statistics {
            Some(qs) => {
                pass.begin_pipeline_statistics_query(qs, self.first + self.made);
                pass.draw(range, 0..1);
                pass.end_pipeline_statistics_query();
            }
            None => pass.draw(range, 0..1),
        }
        self.made += 1;
    }
}

/// Draws confined to the `size` corner of a larger target.
fn confine(pass: &mut wgpu::RenderPass<'_>, size: [u32; 2]) {
    pass.set_viewport(0.0, 0.0, size[0] as f32, size[1] as f32, 0.0, 1.0);
    pass.set_scissor_rect(0, 0, size[0], size[1]);
}

fn load(clear: bool, to: wgpu::Color) -> wgpu::LoadOp<wgpu::Color> {
    if clear {
        wgpu::LoadOp::Clear(to)
    } else {
        wgpu::LoadOp::Load
    }
}

impl<'a> Recorder<'a> {
    /// Records the plan's steps `steps` (all of them, or a piece of the frame at a time) into a
    /// new command encoder; `passes_before`: the passes of the steps before these (which pass
    /// is the frame's first and last decides the timestamps).
    pub fn record(
        mut self,
        plan: &FramePlan,
        steps: std::ops::Range<usize>,
        passes_before: u32,
    ) -> (wgpu::CommandEncoder, Recorded) {
        let mut enc = self
            .ctx
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("frame encoder"),
            });
        let mut rec = Recorded::default();
        let last = plan.pass_count().saturating_sub(1);
        for step in &plan.steps[steps] {
            match step {
                Step::Pass(p) => {
                    let index = passes_before + rec.passes;
                    let stamp = self.timestamps.and_then(|qs| {
                        // A light volume's build, always the first step, stamps the start.
                        let first = (index == 0 && !plan.builds_light()).then_some(0);
                        let end = (index == last).then_some(1);
                        (first.is_some() || end.is_some()).then_some(
                            wgpu::RenderPassTimestampWrites {
                                query_set: qs,
                                beginning_of_pass_write_index: first,
                                end_of_pass_write_index: end,
                            },
                        )
                    });
                    rec.draws += self.pass(&mut enc, p, stamp, rec.draws);
                    rec.passes += 1;
                }
                Step::Copy { from, to } => self.copy(&mut enc, *from, *to),
                Step::Blur { from } => self.blur(&mut enc, *from),
                Step::BuildLight => self.build_light(&mut enc),
            }
        }
        (enc, rec)
    }

    fn targets(&self) -> &'a ShadowTargets {
        self.shadows
            .expect("a plan that reads light buffers has them")
    }

    fn reads(&self, r: Reads) -> &'a wgpu::BindGroup {
        match r {
            Some(pair) => self.targets().group(pair),
            None => self.no_light_group,
        }
    }

    /// The mask attachment of an eye-writing pass (cleared to "still open" by the first), and how
    /// its eye draws meet it.
    fn mask(&self, clear: bool) -> (Option<wgpu::RenderPassDepthStencilAttachment<'a>>, Mask) {
        match self.mask {
            Some((view, _)) => (
                Some(wgpu::RenderPassDepthStencilAttachment {
                    view,
                    depth_ops: Some(wgpu::Operations {
                        load: if clear {
                            wgpu::LoadOp::Clear(1.0)
                        } else {
                            wgpu::LoadOp::Load
                        },
                        store: wgpu::StoreOp::Store,
                    }),
                    stencil_ops: None,
                }),
                Mask::Test,
            ),
            None => (None, Mask::None),
        }
    }

    fn light_key(
        &self,
        attachments: u32,
        format: wgpu::TextureFormat,
        seed: bool,
        eye: Option<wgpu::TextureFormat>,
        mask: Mask,
    ) -> LightKey {
        LightKey {
            attachments,
            format,
            seed,
            incoming: false,
            blurred: false,
            eye,
            mask,
            variant: self.variant,
        }
    }

    /// Records one pass; returns its draw calls.
    fn pass(
        &mut self,
        enc: &mut wgpu::CommandEncoder,
        p: &Pass,
        stamp: Option<wgpu::RenderPassTimestampWrites<'_>>,
        draws_before: u32,
    ) -> u32 {
        let mut d = Draws {
            statistics: self.statistics,
            first: draws_before,
            made: 0,
        };
        match p {
            Pass::Clear => {
                let _ = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
                    timestamp_writes: stamp,
                    label: Some("clear eye buffer"),
                    color_attachments: &[Some(attachment(
                        &self.eye.view,
                        wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT),
                    ))],
                    ..Default::default()
                });
            }
            Pass::Eye {
                slices,
                reads,
                clear,
            } => self.eye_pass(enc, stamp, &mut d, slices, *reads, *clear),
            Pass::Rays => self.rays_pass(enc, stamp, &mut d),
            Pass::Light {
                into,
                reads,
                clear,
                seed_draw,
                slices,
            } => {
                let light = LightDraw {
                    into: *into,
                    reads: *reads,
                    clear: *clear,
                    seed_draw: *seed_draw,
                };
                self.light_pass(enc, stamp, &mut d, light, slices);
            }
            Pass::EyeAndLight {
                eye,
                eye_reads,
                clear_eye,
                light_into,
                light_reads,
                light,
            } => self.shared_pass(
                enc,
                stamp,
                &mut d,
                (eye, *eye_reads, *clear_eye),
                (*light_into, *light_reads, light),
            ),
            Pass::Terminate => self.terminate_pass(enc, stamp, &mut d),
            Pass::Seed { into, from } => self.seed_pass(enc, stamp, &mut d, *into, *from),
            Pass::Fold { into, reads, first } => {
                self.fold_pass(enc, stamp, &mut d, *into, *reads, *first)
            }
        }
        d.made
    }

    fn eye_pass(
        &mut self,
        enc: &mut wgpu::CommandEncoder,
        stamp: Option<wgpu::RenderPassTimestampWrites<'_>>,
        d: &mut Draws,
        slices: &std::ops::Range<u32>,
        reads: Reads,
        clear: bool,
    ) {
        let (ctx, eye) = (self.ctx, self.eye);
        let (depth, mask) = self.mask(clear);
        let pipe = self
            .pipelines
            .eye(ctx, self.order, eye.format, None, mask, self.variant)
            .clone();
        let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
            timestamp_writes: stamp,
            label: Some("eye pass"),
            color_attachments: &[Some(attachment(
                &eye.view,
                load(clear, wgpu::Color::TRANSPARENT),
            ))],
            depth_stencil_attachment: depth,
            ..Default::default()
        });
        confine(&mut pass, [eye.width, eye.height]);
        pass.set_pipeline(&pipe);
        self.bind(&mut pass, self.reads(reads));
        d.draw(&mut pass, self.stack.vertex_range(slices.start, slices.end));
    }

    /// The light volume's rays: a full-screen triangle over the eye buffer, written whole.
    fn rays_pass(
        &mut self,
        enc: &mut wgpu::CommandEncoder,
        stamp: Option<wgpu::RenderPassTimestampWrites<'_>>,
        d: &mut Draws,
    ) {
        let (ctx, eye) = (self.ctx, self.eye);
        let pipe = self.pipelines.rays(ctx, eye.format, self.variant).clone();
        let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
            timestamp_writes: stamp,
            label: Some("rays pass"),
            color_attachments: &[Some(attachment(
                &eye.view,
                wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT),
            ))],
            ..Default::default()
        });
        confine(&mut pass, [eye.width, eye.height]);
        pass.set_pipeline(&pipe);
        self.bind(&mut pass, self.no_light_group);
        d.draw(&mut pass, 0..3);
    }

    fn light_pass(
        &mut self,
        enc: &mut wgpu::CommandEncoder,
        stamp: Option<wgpu::RenderPassTimestampWrites<'_>>,
        d: &mut Draws,
        light: LightDraw,
        slices: &std::ops::Range<u32>,
    ) {
        let ctx = self.ctx;
        let t = self.targets();
        let target = &t.sets[light.into];
        let k = target.attachments.len() as u32;
        let format = target.texture.format();
        let draw_pipe = self
            .pipelines
            .light(ctx, self.light_key(k, format, false, None, Mask::None))
            .clone();
        let seed_pipe = light.seed_draw.then(|| {
            self.pipelines
                .light(ctx, self.light_key(k, format, true, None, Mask::None))
                .clone()
        });
        let attachments: Vec<_> = target
            .attachments
            .iter()
            .map(|v| Some(attachment(v, load(light.clear, wgpu::Color::WHITE))))
            .collect();
        let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
            timestamp_writes: stamp,
            label: Some("light pass"),
            color_attachments: &attachments,
            ..Default::default()
        });
        confine(&mut pass, t.size);
        self.bind(&mut pass, self.reads(light.reads));
        if let Some(p) = seed_pipe {
            pass.set_pipeline(&p);
            d.draw(&mut pass, 0..3);
        }
        pass.set_pipeline(&draw_pipe);
        d.draw(&mut pass, self.stack.vertex_range(slices.start, slices.end));
    }

    /// An eye pass `(slices, reads, clear)` and a light pass `(into, reads, slices)` in one
    /// render pass whose attachments are the eye buffer and the light set's layers.
    fn shared_pass(
        &mut self,
        enc: &mut wgpu::CommandEncoder,
        stamp: Option<wgpu::RenderPassTimestampWrites<'_>>,
        d: &mut Draws,
        (eye_slices, eye_reads, clear_eye): (&std::ops::Range<u32>, Reads, bool),
        (light_into, light_reads, light): (usize, Reads, &std::ops::Range<u32>),
    ) {
        let (ctx, eye) = (self.ctx, self.eye);
        let t = self.targets();
        let target = &t.sets[light_into];
        let k = target.attachments.len() as u32;
        let format = target.texture.format();
        let (depth, mask) = self.mask(clear_eye);
        let eye_pipe = self
            .pipelines
            .eye(
                ctx,
                self.order,
                eye.format,
                Some((k, format)),
                mask,
                self.variant,
            )
            .clone();
        // The light draw shares the pass's mask attachment and ignores it.
        let light_mask = if mask == Mask::Test {
            Mask::Ignore
        } else {
            Mask::None
        };
        let light_pipe = self
            .pipelines
            .light(
                ctx,
                self.light_key(k, format, false, Some(eye.format), light_mask),
            )
            .clone();
        let mut attachments = vec![Some(attachment(
            &eye.view,
            load(clear_eye, wgpu::Color::TRANSPARENT),
        ))];
        attachments.extend(
            target
                .attachments
                .iter()
                .map(|v| Some(attachment(v, wgpu::LoadOp::Load))),
        );
        let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
            timestamp_writes: stamp,
            label: Some("eye + light pass"),
            color_attachments: &attachments,
            depth_stencil_attachment: depth,
            ..Default::default()
        });
        self.bind(&mut pass, self.no_light_group);
        for (pipe, reads, range, size) in [
            (&eye_pipe, eye_reads, eye_slices, [eye.width, eye.height]),
            (&light_pipe, light_reads, light, t.size),
        ] {
            if !range.is_empty() {
                confine(&mut pass, size);
                pass.set_pipeline(pipe);
                pass.set_bind_group(2, self.reads(reads), &[]);
                d.draw(&mut pass, self.stack.vertex_range(range.start, range.end));
            }
        }
    }

    fn terminate_pass(
        &mut self,
        enc: &mut wgpu::CommandEncoder,
        stamp: Option<wgpu::RenderPassTimestampWrites<'_>>,
        d: &mut Draws,
    ) {
        let (view, group) = self.mask.expect("a plan that terminates has a mask");
        let pipe = self.pipelines.terminate(self.ctx).clone();
        let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
            timestamp_writes: stamp,
            label: Some("termination mask"),
            color_attachments: &[],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view,
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Load,
                    store: wgpu::StoreOp::Store,
                }),
                stencil_ops: None,
            }),
            ..Default::default()
        });
        confine(&mut pass, [self.eye.width, self.eye.height]);
        // Only where the volume can be: the rest of the image takes no slices (the plan masks
        // nothing where the footprint is empty).
        let [x0, y0, x1, y1] = self.footprint;
        pass.set_scissor_rect(x0, y0, x1 - x0, y1 - y0);
        pass.set_pipeline(&pipe);
        pass.set_bind_group(0, group, &[]);
        d.draw(&mut pass, 0..3);
    }

    /// Every attached layer of set `into` from the incoming map, or soft shadows' blurred light.
    fn seed_pass(
        &mut self,
        enc: &mut wgpu::CommandEncoder,
        stamp: Option<wgpu::RenderPassTimestampWrites<'_>>,
        d: &mut Draws,
        into: usize,
        from: SeedFrom,
    ) {
        let t = self.targets();
        let target = &t.sets[into];
        let k = target.attachments.len() as u32;
        let key = LightKey {
            incoming: from == SeedFrom::Incoming,
            blurred: from == SeedFrom::Blurred,
            ..self.light_key(k, target.texture.format(), true, None, Mask::None)
        };
        let reads = match from {
            SeedFrom::Incoming => self.no_light_group,
            SeedFrom::Blurred => {
                let b = t.blur.as_ref().expect("a plan that blurs has blur buffers");
                &b.seed_group
            }
        };
        let pipe = self.pipelines.light(self.ctx, key).clone();
        let attachments: Vec<_> = target
            .attachments
            .iter()
            .map(|v| Some(attachment(v, wgpu::LoadOp::Clear(wgpu::Color::WHITE))))
            .collect();
        let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
            timestamp_writes: stamp,
            label: Some("light seed pass"),
            color_attachments: &attachments,
            ..Default::default()
        });
        confine(&mut pass, t.size);
        pass.set_pipeline(&pipe);
        self.bind(&mut pass, reads);
        d.draw(&mut pass, 0..3);
    }

    /// Soft shadows: the blur channel of set `from` blurred along the light buffer's rows, then
    /// its columns, into the blur buffers (one compute pass; an invocation a line).
    fn blur(&mut self, enc: &mut wgpu::CommandEncoder, from: usize) {
        let t = self.targets();
        let b = t.blur.as_ref().expect("a plan that blurs has blur buffers");
        let channels = self.variant.layout.map_or(1, |l| l.channels());
        let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("light blur"),
            timestamp_writes: None,
        });
        pass.set_bind_group(0, self.frame_group, &[]);
        // A row an invocation, then a column; the workgroup size is blur.wgsl's.
        let lines = [t.size[1], t.size[0]];
        for ((axis, group), n) in [Axis::Rows, Axis::Cols]
            .into_iter()
            .zip(b.groups(from))
            .zip(lines)
        {
            let pipe = self.pipelines.blur(self.ctx, axis, channels).clone();
            pass.set_pipeline(&pipe);
            pass.set_bind_group(2, group, &[]);
            pass.dispatch_workgroups(n.div_ceil(BLUR_LINES), 1, 1);
        }
    }

    /// The light volume's build (`light_volume.wgsl`): hard shadows a column of the grid an
    /// invocation through every depth; soft shadows a dispatch per half of each step's blur.
    fn build_light(&mut self, enc: &mut wgpu::CommandEncoder) {
        let (group0, v) = self
            .light_build
            .expect("a plan that builds a light volume has one");
        let (ctx, variant) = (self.ctx, self.variant);
        let mut get = |e| self.pipelines.light_volume.get(ctx, variant, e).clone();
        let (build, start, rows, cols) = (
            get(Entry::Build),
            get(Entry::SoftStart),
            get(Entry::SoftRows),
            get(Entry::SoftCols),
        );
        // The frame's time starts with its build (the first step, `FramePlan::building_light`).
        let stamp = self.timestamps.map(|qs| wgpu::ComputePassTimestampWrites {
            query_set: qs,
            beginning_of_pass_write_index: Some(0),
            end_of_pass_write_index: None,
        });
        let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("light volume build"),
            timestamp_writes: stamp,
        });
        pass.set_bind_group(0, group0, &[]);
        pass.set_bind_group(1, self.volume_group, &[]);
        pass.set_bind_group(2, &v.build_group, &[0]);
        let [nu, nv, nw] = v.dims;
        if v.soft.is_none() {
            pass.set_pipeline(&build);
            pass.dispatch_workgroups(nu.div_ceil(GROUP), nv.div_ceil(GROUP), 1);
            return;
        }
        pass.set_pipeline(&start);
        pass.dispatch_workgroups((nu * nv).div_ceil(SOFT_GROUP), 1, 1);
        for k in 1..nw {
            pass.set_bind_group(2, &v.build_group, &[k * v.step_stride]);
            pass.set_pipeline(&rows);
            pass.dispatch_workgroups(nv.div_ceil(SOFT_GROUP), 1, 1);
            pass.set_pipeline(&cols);
            pass.dispatch_workgroups(nu.div_ceil(SOFT_GROUP), 1, 1);
        }
    }

    fn fold_pass(
        &mut self,
        enc: &mut wgpu::CommandEncoder,
        stamp: Option<wgpu::RenderPassTimestampWrites<'_>>,
        d: &mut Draws,
        into: usize,
        reads: Reads,
        first: bool,
    ) {
        let t = self.targets();
        let target = &t.sets[into];
        let pipe = self
            .pipelines
            .fold(self.ctx, first, target.texture.format(), self.variant)
            .clone();
        let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
            timestamp_writes: stamp,
            label: Some("fold pass"),
            color_attachments: &[Some(attachment(
                &target.attachments[0],
                wgpu::LoadOp::Clear(wgpu::Color::WHITE),
            ))],
            ..Default::default()
        });
        confine(&mut pass, t.size);
        pass.set_pipeline(&pipe);
        self.bind(&mut pass, self.reads(reads));
        d.draw(&mut pass, 0..3);
    }

    /// Binds the frame, the volume and `lights`, and the slice vertices.
    fn bind(&self, pass: &mut wgpu::RenderPass<'_>, lights: &wgpu::BindGroup) {
        pass.set_bind_group(0, self.frame_group, &[]);
        pass.set_bind_group(1, self.volume_group, &[]);
        pass.set_bind_group(2, lights, &[]);
        pass.set_vertex_buffer(0, self.vertices.slice(..));
    }

    /// Copies the used part of one light layer into another.
    fn copy(&self, enc: &mut wgpu::CommandEncoder, from: LayerRef, to: LayerRef) {
        let t = self.targets();
        let at = |r: LayerRef| wgpu::TexelCopyTextureInfo {
            texture: &t.sets[r.set].texture,
            mip_level: 0,
            origin: wgpu::Origin3d {
                x: 0,
                y: 0,
                z: r.layer,
            },
            aspect: wgpu::TextureAspect::All,
        };
        enc.copy_texture_to_texture(
            at(from),
            at(to),
            wgpu::Extent3d {
                width: t.size[0],
                height: t.size[1],
                depth_or_array_layers: 1,
            },
        );
    }
}
