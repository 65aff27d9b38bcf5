//! One view of the shared volume: its eye buffer, light textures (kept while they serve the next
//! plan), slice geometry, frame uniforms, queries and display resolve. A frame is begun (frame
//! setup decides it, the view allocates and uploads what that needs) and then recorded in one
//! piece or several; the view keeps what the last frame's setup decided.

use super::auto::{self, Converged};
use super::cache::BoundedCache;
use super::frame::{self, FrameRequest, FrameSetup, Purpose};
use super::key::PictureKey;
use super::queries::{FragmentCounter, GpuTimer};
use super::readback::{self, LightMap};
use super::shared::{frame_bind_group, light_map_texture, Shared};
use super::stats::FrameStats;

mod light;
use crate::error::{Error, Result};
use crate::gpu::encoder::{Recorded, Recorder};
use crate::gpu::geometry::GpuGeometry;
use crate::gpu::light_volume::LightVolume;
use crate::gpu::targets::{self, EyeTarget, ShadowTargets};
use crate::gpu::uniforms::DisplayUniforms;
use crate::gpu::GpuContext;
use crate::model::image::to_rgb8;
use crate::model::scene::Scene;
use crate::model::settings::RenderSettings;
use crate::plan::{self, FramePlan, Pass, Step};
use crate::slicer::SliceStack;

/// A slab's light-only geometries kept, by the layers they are cut to (a slab's frames ask for
/// two).
const LIGHT_GEOMETRIES_KEPT: usize = 2;

/// A frame decided and partly (or not yet) recorded: see [`View::begin`].
pub struct PendingFrame {
    setup: FrameSetup,
    /// The next step to record, and what was recorded so far.
    next: usize,
    recorded: Recorded,
    /// Which of its view's frames this is.
    frame: u64,
    /// The light-only geometry it draws (cut to these layers), else the view's.
    geometry: Option<(u32, u32)>,
}

impl PendingFrame {
    /// The plan being drawn.
    pub fn plan(&self) -> &FramePlan {
        &self.setup.plan
    }

    /// Everything its setup decided.
    pub fn setup(&self) -> &FrameSetup {
        &self.setup
    }
}

/// A light map bound as group 0's `incoming` texture.
struct IncomingLight {
    texture: wgpu::Texture,
    size: [u32; 2],
}

/// One view of the shared volume: its own image, light textures, geometry and uniforms.
pub struct View {
    eye: EyeTarget,
    shadows: Option<ShadowTargets>,
    /// Depends only on the box, the visible part, the axis and the count, never on the voxels.
    geometry: GpuGeometry,
    /// A slab's light-only frames' geometry, cut to the layers they keep (by those layers).
    light_geometry: BoundedCache<(u32, u32), GpuGeometry>,
    frame_buffer: wgpu::Buffer,
    frame_group: wgpu::BindGroup,
    /// The light entering the volume, texel for texel of the light buffers' used part (a slab
    /// of a distributed render: what the slabs nearer the light let through); None: all of it.
    incoming: Option<IncomingLight>,
    /// The light-volume method's light, kept while only the camera moves, and group 0 for its
    /// build (the stand-in in place of the volume being written).
    light_volume: Option<(LightVolume, wgpu::BindGroup)>,
    timer: Option<GpuTimer>,
    /// Counts whole frames' fragments where set ([`View::set_fragment_counting`]).
    counting: bool,
    counter: Option<FragmentCounter>,
    /// What the last complete frame's setup decided (its plan, where its final light sits).
    last: Option<FrameSetup>,
    display_uniforms: wgpu::Buffer,
    /// Reads the eye buffer: made again only when the eye buffer is.
    display_group: Option<wgpu::BindGroup>,
    /// Early ray termination's mask (a depth texture at the eye buffer's size), once needed.
    mask: Option<(wgpu::Texture, wgpu::TextureView, [u32; 2])>,
    shadow_rebuilds: u64,
    /// Light volumes built (the light-volume method; a camera-only frame builds none).
    light_builds: u64,
    /// A small view that probes how many slices a frame needs (`SliceCount::Auto`), and what it
    /// found for recent frames.
    probe: Option<Box<View>>,
    converged: Converged,
    /// Frames begun (a pending frame of an earlier one is stale).
    frames: u64,
}

/// An image size this device can draw, or one error line.
pub(super) fn check_size(ctx: &GpuContext, w: u32, h: u32) -> Result<()> {
    let max = ctx.caps.max_texture_2d;
    if w == 0 || h == 0 || w > max || h > max {
        return Err(Error::ImageSize(w, h, max));
    }
    Ok(())
}

pub(super) fn uniform_buffer(ctx: &GpuContext, label: &str, size: usize) -> wgpu::Buffer {
    ctx.device.create_buffer(&wgpu::BufferDescriptor {
        label: Some(label),
        size: size as u64,
        usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    })
}

impl View {
    pub fn new(shared: &Shared, width: u32, height: u32) -> Result<Self> {
        let ctx = &shared.ctx;
        check_size(ctx, width, height)?;
        let frame_buffer = uniform_buffer(
            ctx,
            "frame uniforms",
            std::mem::size_of::<crate::gpu::uniforms::FrameUniforms>(),
        );
        let frame_group = frame_bind_group(shared, &frame_buffer, &shared.white, None);
        Ok(View {
            eye: EyeTarget::new(ctx, width, height),
            shadows: None,
            geometry: GpuGeometry::new(ctx),
            light_geometry: BoundedCache::new(LIGHT_GEOMETRIES_KEPT),
            frame_buffer,
            frame_group,
            incoming: None,
            light_volume: None,
            timer: None,
            counting: false,
            counter: None,
            last: None,
            display_uniforms: uniform_buffer(
                ctx,
                "display uniforms",
                std::mem::size_of::<DisplayUniforms>(),
            ),
            display_group: None,
            mask: None,
            shadow_rebuilds: 0,
            light_builds: 0,
            probe: None,
            converged: Converged::default(),
            frames: 0,
        })
    }

    pub fn size(&self) -> (u32, u32) {
        (self.eye.width, self.eye.height)
    }

    /// Rebuilds only the size-dependent eye target.
    pub fn resize(&mut self, shared: &Shared, width: u32, height: u32) -> Result<()> {
        check_size(&shared.ctx, width, height)?;
        if (width, height) != self.size() {
            self.eye = EyeTarget::new(&shared.ctx, width, height);
            self.display_group = None;
        }
        Ok(())
    }

    /// Whether frames measure their GPU time with timestamp queries (`FrameStats::gpu_ms`); this
    /// waits for each frame to finish. Returns false where the adapter has no timestamps, or
    /// where nothing may wait (a web page).
    pub fn set_gpu_timing(&mut self, shared: &Shared, on: bool) -> bool {
        if !on || !shared.ctx.caps.timestamps || !crate::gpu::readback::CAN_WAIT {
            self.timer = None;
            return false;
        }
        if self.timer.is_none() {
            self.timer = Some(GpuTimer::new(&shared.ctx.device));
        }
        true
    }

    /// Whether whole frames count the fragments they shade (`FrameStats::fragments`), one
    /// pipeline-statistics query per draw. Returns false where the adapter has no such queries.
    pub fn set_fragment_counting(&mut self, shared: &Shared, on: bool) -> bool {
        self.counting = on
            && shared
                .ctx
                .features
                .contains(wgpu::Features::PIPELINE_STATISTICS_QUERY);
        if !self.counting {
            self.counter = None;
        }
        self.counting
    }

    /// Draws one frame into the eye target; returns what it cost. Any wgpu error becomes `Err`.
    pub fn render(
        &mut self,
        shared: &mut Shared,
        scene: &Scene,
        settings: &RenderSettings,
    ) -> Result<FrameStats> {
        let mut f = self.begin(shared, scene, settings)?;
        self.finish(shared, &mut f)
    }

    /// Starts a frame to be drawn in pieces ([`View::advance`]): decides it (geometry, plan,
    /// targets, uniforms) and records nothing yet. A later `begin` or `render` on this view
    /// makes it stale.
    pub fn begin(
        &mut self,
        shared: &mut Shared,
        scene: &Scene,
        settings: &RenderSettings,
    ) -> Result<PendingFrame> {
        self.begin_for(shared, scene, settings, Purpose::Picture)
    }

    /// Draws only the frame's light passes ([`FramePlan::light_only`]): the light this view's
    /// volume lets through, for [`View::read_light_map`]; of a slab, through its voxel faces
    /// `light_layers` (`[lo, hi)` along z) where given, else through its own part. The eye
    /// buffer is left as it was.
    pub fn render_light(
        &mut self,
        shared: &mut Shared,
        scene: &Scene,
        settings: &RenderSettings,
        light_layers: Option<(u32, u32)>,
    ) -> Result<FrameStats> {
        let purpose = Purpose::LightOnly {
            layers: light_layers,
        };
        let mut f = self.begin_for(shared, scene, settings, purpose)?;
        self.finish(shared, &mut f)
    }

    /// Records what is left of `f` in one piece.
    fn finish(&mut self, shared: &mut Shared, f: &mut PendingFrame) -> Result<FrameStats> {
        self.advance(shared, f, u32::MAX)?
            .ok_or_else(|| Error::Gpu("a frame with no slice budget ended unfinished".into()))
    }

    /// The one way a frame begins: frame setup decides it, then the view makes its geometry,
    /// targets and uniforms what that needs. Inside error scopes, so a wgpu error is an `Err`.
    fn begin_for(
        &mut self,
        shared: &mut Shared,
        scene: &Scene,
        settings: &RenderSettings,
        purpose: Purpose,
    ) -> Result<PendingFrame> {
        let ctx = shared.ctx.clone();
        ctx.scoped(|| {
            // The one check of this frame's settings and scene: what is decided, planned and
            // recorded below takes only what passed it.
            let checked = settings.check(&ctx.caps)?;
            let checked_scene = scene.check()?;
            let volume = shared
                .volume
                .as_ref()
                .map(|v| v.volume.clone())
                .ok_or_else(|| Error::Gpu("no volume loaded".into()))?;
            let layers = shared.layers.clone();
            let req = FrameRequest {
                caps: &ctx.caps,
                volume: &volume,
                scene: &checked_scene,
                settings: &checked,
                layers: &layers,
                image: [self.eye.width, self.eye.height],
                incoming: self.incoming.as_ref().map(|i| i.size),
                purpose,
            };
            let slicing = req.slicing();
            let requested = req.slice_count(&slicing, |n| {
                self.converged_slices(shared, scene, settings, n)
            })?;
            let geometry = match purpose.layers() {
                Some(layers) => self
                    .light_geometry
                    .get_or_insert_with(layers, || GpuGeometry::new(&ctx)),
                None => &mut self.geometry,
            };
            let boxes = &mut shared.volume.as_mut().expect("checked above").boxes;
            let mut setup = frame::decide(&req, &slicing, requested, boxes, &mut geometry.kept)?;
            if setup.variant.gradient_texture {
                shared.ensure_gradient()?;
            }
            geometry.upload(&ctx);
            self.prepare_light_volume(shared, &mut setup);
            self.prepare_targets(shared, &setup.plan);
            if let Some(t) = self
                .shadows
                .as_ref()
                .filter(|_| setup.plan.shadow.is_some())
            {
                setup.set_light_canvas(t.canvas);
            }
            if setup.plan.terminate {
                self.ensure_mask(shared);
                self.eye_group(shared);
            }
            ctx.queue
                .write_buffer(&self.frame_buffer, 0, bytemuck::bytes_of(&setup.uniforms));
            self.frames += 1;
            Ok(PendingFrame {
                setup,
                next: 0,
                recorded: Recorded::default(),
                frame: self.frames,
                geometry: purpose.layers(),
            })
        })
    }

    /// Records and submits the frame's next steps, about `slices` eye slices of them (at least
    /// one step); returns its stats once the frame is complete. GPU time is measured only for a
    /// frame drawn in one piece (the gaps between pieces belong to others).
    pub fn advance(
        &mut self,
        shared: &mut Shared,
        f: &mut PendingFrame,
        slices: u32,
    ) -> Result<Option<FrameStats>> {
        if f.frame != self.frames {
            return Err(Error::Gpu("a newer frame replaced this one".into()));
        }
        let ctx = shared.ctx.clone();
        ctx.scoped(|| {
            let steps = &f.setup.plan.steps;
            let (start, end) = (f.next, piece_end(steps, f.next, slices));
            let done = end == steps.len();
            let whole = start == 0 && done;
            let count = whole && self.counting;
            if count {
                let need = f.setup.plan.draw_count().max(1);
                if self.counter.as_ref().is_none_or(|c| c.capacity < need) {
                    self.counter = Some(FragmentCounter::new(&ctx.device, need));
                }
            }
            let counter = self
                .counter
                .as_ref()
                .filter(|c| count && c.capacity >= f.setup.plan.draw_count());
            let timer = self.timer.as_ref().filter(|_| whole);
            let (mut enc, recorded) = self.record(shared, f, start..end, timer, counter);
            // The light volume holds this frame's light once its build is submitted.
            if f.setup.plan.steps[start..end].contains(&Step::BuildLight) {
                if let (Some((v, _)), Some(lp)) =
                    (self.light_volume.as_mut(), &f.setup.light_volume)
                {
                    v.built = Some(*lp);
                    self.light_builds += 1;
                }
            }
            f.recorded.passes += recorded.passes;
            f.recorded.draws += recorded.draws;
            f.next = end;
            if let Some(t) = timer {
                t.resolve(&mut enc);
            }
            if let Some(c) = counter {
                c.resolve(&mut enc, recorded.draws);
            }
            ctx.queue.submit([enc.finish()]);
            if !done {
                return Ok(None);
            }
            let mut stats = FrameStats::of(&f.setup, f.recorded);
            stats.gpu_ms = timer.map(|t| t.read_ms(&ctx)).transpose()?;
            stats.fragments = counter.map(|c| c.read(&ctx, recorded.draws)).transpose()?;
            stats.buffers = shared.bytes();
            stats
                .buffers
                .extend(self.bytes(f.setup.plan.shadow.is_some()));
            self.last = Some(f.setup.clone());
            Ok(Some(stats))
        })
    }

    /// Records steps `steps` of `f` into a new encoder.
    fn record(
        &self,
        shared: &mut Shared,
        f: &PendingFrame,
        steps: std::ops::Range<usize>,
        timer: Option<&GpuTimer>,
        counter: Option<&FragmentCounter>,
    ) -> (wgpu::CommandEncoder, Recorded) {
        let vol = shared
            .volume
            .as_ref()
            .expect("a pending frame has a volume");
        let geometry = f
            .geometry
            .and_then(|k| self.light_geometry.get(&k))
            .unwrap_or(&self.geometry);
        let plan = &f.setup.plan;
        Recorder {
            ctx: &shared.ctx,
            pipelines: &mut shared.pipelines,
            frame_group: &self.frame_group,
            light_build: self.light_volume.as_ref().map(|(v, group0)| (group0, v)),
            volume_group: &vol.group,
            no_light_group: &shared.no_light_group,
            vertices: &geometry.buffer,
            stack: geometry.stack(),
            eye: &self.eye,
            order: f.setup.slicing.order,
            variant: f.setup.variant,
            shadows: plan.shadow.and(self.shadows.as_ref()),
            timestamps: timer.map(|t| &t.queries),
            statistics: counter.map(|c| &c.queries),
            footprint: plan.footprint,
            mask: match (&self.mask, &self.display_group) {
                (Some(m), Some(g)) if plan.terminate => Some((&m.1, g)),
                _ => None,
            },
        }
        .record(plan, steps, f.recorded.passes)
    }

    /// Sets the light entering this view's volume, texel for texel of the light buffers' used
    /// part (row 0 first), or back to full light: what the slabs nearer the light let through
    /// in a distributed render. Frames whose light buffer is another size are refused.
    pub fn set_incoming_light(&mut self, shared: &Shared, map: Option<(&[f32], [u32; 2])>) {
        self.incoming = map.map(|(values, size)| IncomingLight {
            texture: light_map_texture(&shared.ctx, values, size),
            size,
        });
        self.frame_group = self.frame_bind_group(shared);
    }

    /// The light the last frame's slices let through, as f32 texels of the light buffers' used
    /// part (row 0 first), without the incoming light; None where the frame had no shadows.
    pub fn read_light_map(&self, shared: &Shared) -> Result<Option<LightMap>> {
        match (&self.shadows, &self.last) {
            (Some(t), Some(last)) => readback::read_light_map(&shared.ctx, t, &last.plan),
            _ => Ok(None),
        }
    }

    /// `SliceCount::Auto` ([`auto::converge`]), the probes rendered small by a probe view with
    /// the frame's settings; `nyquist` where none converges before it. Cached per frame key.
    fn converged_slices(
        &mut self,
        shared: &mut Shared,
        scene: &Scene,
        s: &RenderSettings,
        nyquist: u32,
    ) -> Result<u32> {
        let (w, h) = self.size();
        let key = Converged::key(PictureKey {
            volume: shared.generation,
            tf: shared.transfer_function().clone(),
            scene: *scene,
            settings: Some(*s),
            size: [w, h],
        });
        if let Some(n) = self.converged.get(&key) {
            return Ok(n);
        }
        let size = auto::probe_size([w, h]);
        let probe = match &mut self.probe {
            Some(p) => p,
            None => self
                .probe
                .insert(Box::new(View::new(shared, size[0], size[1])?)),
        };
        probe.resize(shared, size[0], size[1])?;
        let chosen = auto::converge(nyquist, |n| {
            probe.render(shared, scene, &auto::probe_settings(s, n))?;
            probe.read_rgb8(shared)
        })?;
        self.converged.insert(key, chosen);
        Ok(chosen)
    }

    /// Makes the eye buffer and the light textures what `plan` needs, keeping what still serves.
    fn prepare_targets(&mut self, shared: &Shared, plan: &FramePlan) {
        let Some(sp) = &plan.shadow else {
            return;
        };
        let ctx = &shared.ctx;
        let mut canvas = plan::light_canvas(sp.size, ctx.caps.max_texture_2d);
        if sp.layout.shared() {
            // Attachments of one render pass share a size. The eye buffer only grows here (back
            // to the image size on resize), so a light orbit does not reallocate it frame after
            // frame.
            canvas = [0, 1].map(|i| self.eye.canvas[i].max(canvas[i]));
            if canvas != self.eye.canvas {
                self.eye = EyeTarget::with_canvas(ctx, self.eye.width, self.eye.height, canvas);
                self.display_group = None;
            }
        }
        match self
            .shadows
            .as_mut()
            .filter(|t| t.serves(sp, plan.m, canvas))
        {
            Some(t) => t.size = sp.size,
            None => {
                self.shadows = Some(ShadowTargets::new(
                    ctx,
                    &shared.pipelines,
                    sp,
                    plan.m,
                    canvas,
                ));
                self.shadow_rebuilds += 1;
            }
        }
    }

    /// This view's own textures and buffers (the light textures where `shadows`).
    pub fn bytes(&self, shadows: bool) -> Vec<(String, u64)> {
        let mut v = vec![
            ("eye buffer".to_string(), self.eye.bytes()),
            (
                "slice vertices".to_string(),
                self.geometry.bytes()
                    + self.light_geometry.values().map(|g| g.bytes()).sum::<u64>(),
            ),
            ("frame uniforms".to_string(), self.frame_buffer.size()),
        ];
        if let (true, Some(t)) = (shadows, &self.shadows) {
            v.extend(t.bytes());
        }
        if let Some((l, _)) = &self.light_volume {
            v.push(("light volume".to_string(), l.bytes()));
        }
        v
    }

    /// The last complete frame's plan.
    pub fn plan(&self) -> Option<&FramePlan> {
        self.last.as_ref().map(|s| &s.plan)
    }

    /// What the last complete frame's setup decided.
    pub fn last_setup(&self) -> Option<&FrameSetup> {
        self.last.as_ref()
    }

    /// The eye buffer's premultiplied RGBA, row 0 at the top; an error where a pixel is not
    /// finite (a NaN must never reach a picture unseen).
    pub fn read_eye(&self, shared: &Shared) -> Result<Vec<[f32; 4]>> {
        readback::read_eye(&shared.ctx, &self.eye)
    }

    /// The eye buffer as the scene model's 8-bit image: `round(255 * clamp(C + (1 - A) bg))`.
    pub fn read_rgb8(&self, shared: &Shared) -> Result<image::RgbImage> {
        let (w, h) = self.size();
        Ok(to_rgb8(&self.read_eye(shared)?, [w, h], self.background()))
    }

    /// [`View::read_rgb8`] without waiting (a web page): `then` gets the image once it is back.
    pub fn read_rgb8_then(
        &self,
        shared: &Shared,
        then: impl FnOnce(Result<image::RgbImage>) + 'static + wgpu::WasmNotSend,
    ) {
        let (size, bg) = (self.size(), self.background());
        readback::read_eye_then(&shared.ctx, &self.eye, move |px| {
            then(px.map(|px| to_rgb8(&px, [size.0, size.1], bg)))
        });
    }

    /// What the last frame resolves over (black before any).
    fn background(&self) -> [f64; 3] {
        self.last.as_ref().map_or([0.0; 3], |s| s.background)
    }

    /// The light left after the last slice, as seen from the light (the paper's Fig. 7 insets).
    pub fn read_attenuation(&self, shared: &Shared) -> Result<Option<image::GrayImage>> {
        let Some((v, [w, h])) = self.read_light_map(shared)? else {
            return Ok(None);
        };
        Ok(Some(image::GrayImage::from_fn(w, h, |x, y| {
            image::Luma([crate::model::image::level(v[(y * w + x) as usize] as f64)])
        })))
    }

    /// Resolves the eye buffer (`C + (1 - A) background`) into a displayable unorm target of the
    /// same size, e.g. a texture a GUI shows.
    pub fn resolve(
        &mut self,
        shared: &mut Shared,
        target: &wgpu::TextureView,
        format: wgpu::TextureFormat,
    ) -> Result<()> {
        let ctx = shared.ctx.clone();
        ctx.scoped(|| {
            let bg = self.background();
            let u = DisplayUniforms {
                background: [bg[0] as f32, bg[1] as f32, bg[2] as f32, 1.0],
            };
            ctx.queue
                .write_buffer(&self.display_uniforms, 0, bytemuck::bytes_of(&u));
            let group = self.eye_group(shared);
            let pipe = shared.pipelines.display(&ctx, format).clone();
            let mut enc = ctx
                .device
                .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                    label: Some("display encoder"),
                });
            {
                let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
                    label: Some("display pass"),
                    color_attachments: &[Some(targets::attachment(
                        target,
                        wgpu::LoadOp::Clear(wgpu::Color::BLACK),
                    ))],
                    ..Default::default()
                });
                pass.set_pipeline(&pipe);
                pass.set_bind_group(0, group, &[]);
                pass.draw(0..3, 0..1);
            }
            ctx.queue.submit([enc.finish()]);
            Ok(())
        })
    }

    /// The bind group that reads the eye buffer (the display resolve and the termination mask);
    /// made again only when the eye buffer is.
    fn eye_group(&mut self, shared: &Shared) -> &wgpu::BindGroup {
        let (eye, uniforms) = (&self.eye.view, &self.display_uniforms);
        self.display_group.get_or_insert_with(|| {
            shared.ctx.bind_group(
                "eye buffer bind group",
                &shared.pipelines.display_layout,
                &[
                    wgpu::BindingResource::TextureView(eye),
                    uniforms.as_entire_binding(),
                ],
            )
        })
    }

    /// The termination mask at the eye buffer's size.
    fn ensure_mask(&mut self, shared: &Shared) {
        if self.mask.as_ref().is_some_and(|m| m.2 == self.eye.canvas) {
            return;
        }
        let (texture, view) = targets::texture_2d(
            &shared.ctx,
            "termination mask",
            self.eye.canvas,
            crate::gpu::pipelines::MASK_FORMAT,
            wgpu::TextureUsages::RENDER_ATTACHMENT,
        );
        self.mask = Some((texture, view, self.eye.canvas));
    }

    /// How often the light textures were allocated (layout changes, or a light footprint that
    /// outgrew them).
    pub fn shadow_target_rebuilds(&self) -> u64 {
        self.shadow_rebuilds
    }

    /// Light volumes this view has built.
    pub fn light_builds(&self) -> u64 {
        self.light_builds
    }

    /// Slice polygons of the current stack (for wireframe debug views).
    pub fn slice_stack(&self) -> &SliceStack {
        self.geometry.stack()
    }
}

/// Where a piece of a frame that starts at step `start` ends: after about `slices` eye slices
/// (at least one step).
fn piece_end(steps: &[Step], start: usize, slices: u32) -> usize {
    let (mut end, mut eye) = (start, 0u32);
    while end < steps.len() && (end == start || eye < slices) {
        eye += match &steps[end] {
            Step::Pass(Pass::Eye { slices, .. }) => slices.len() as u32,
            Step::Pass(Pass::EyeAndLight { eye, .. }) => eye.len() as u32,
            _ => 0,
        };
        end += 1;
    }
    end
}
