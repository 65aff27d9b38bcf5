//! The `Renderer`: one volume, one TF, one eye target; draws a scene with any method. Tests, benches,
//! the CLI and the window all drive this same type.

use glam::{DMat4, DVec3};

use crate::error::{Error, Result};
use crate::gpu::geometry::GpuGeometry;
use crate::gpu::pipelines::{BlendOrder, Pipelines};
use crate::gpu::shaders::MAX_LIGHT_ATTACHMENTS;
use crate::gpu::targets::{
    self, decode_floats, read_texture, EyeTarget, LightSet, ShadowLayout, ShadowTargets,
};
use crate::gpu::uniforms::{
    DisplayUniforms, FrameUniforms, MODE_HALF_ANGLE, MODE_PAPER, MODE_PREFIX,
};
use crate::gpu::volume_texture::{TfTexture, VolumeTexture};
use crate::gpu::GpuContext;
use crate::methods::encoder::FrameEncoder;
use crate::methods::{
    half_angle, mspp, view_aligned, FrameStats, LightPrecision, Method, MsppVariant,
    RenderSettings, ShadowEstimator, SliceCount, MAX_SLICES,
};
use crate::scene::{half_angle_axis, light_projection_aabb, voxels_along, LightProjection, Scene};
use crate::transfer::{TransferFunction, DREF, LUT_SIZE};
use crate::volume::Volume;

/// What the renderer keeps of the volume besides its texture.
struct VolumeInfo {
    extent: DVec3,
    dims: [u32; 3],
    texture: VolumeTexture,
    /// Kept to find the TF's visible bounds again whenever the TF changes.
    volume: Volume,
    /// What the TF makes visible (None: nothing), slices and light buffers fit around it.
    visible: Option<(DVec3, DVec3)>,
}

/// Where the light that left the volume after the last slice sits (for the attenuation inset).
#[derive(Clone, Copy)]
struct FinalLight {
    set: usize,
    channel: u32,
}

pub struct Renderer {
    ctx: GpuContext,
    pipelines: Pipelines,
    tf: TfTexture,
    tf_cpu: TransferFunction,
    frame_buffer: wgpu::Buffer,
    volume_sampler: wgpu::Sampler,
    light_sampler: wgpu::Sampler,
    volume: Option<VolumeInfo>,
    frame_group: Option<wgpu::BindGroup>,
    no_light_group: wgpu::BindGroup,
    _dummy: LightSet,
    geometry: GpuGeometry,
    eye: EyeTarget,
    shadows: Option<ShadowTargets>,
    final_light: Option<FinalLight>,
    background: [f64; 3],
    display_uniforms: wgpu::Buffer,
    display_group: Option<wgpu::BindGroup>,
    /// GPU timestamps of each frame's first and last pass, when asked for and supported.
    timer: Option<GpuTimer>,
    shadow_rebuilds: u64,
}

/// Two timestamps per frame and the buffers that bring them back.
struct GpuTimer {
    queries: wgpu::QuerySet,
    resolve: wgpu::Buffer,
    read: wgpu::Buffer,
}

/// Passes a frame of this method will have (for stamping its last pass).
fn expected_passes(
    method: Method,
    variant: MsppVariant,
    shadows: bool,
    fused: bool,
    n: u32,
    m: u32,
) -> u32 {
    if n == 0 {
        return 1; // the clearing pass
    }
    let g = n.div_ceil(m.max(1));
    match (method, shadows, variant) {
        (Method::ViewAligned, _, _) => 1,
        (Method::HalfAngle, false, _) => n,
        (Method::HalfAngle, true, _) => 2 * n,
        (Method::Mspp, false, _) => g,
        (Method::Mspp, true, MsppVariant::Prefix) if fused => g + 1,
        (Method::Mspp, true, MsppVariant::Prefix) => 2 * g,
        (Method::Mspp, true, MsppVariant::Paper) => 3 * g,
        (Method::Floor, false, _) => 1,
        (Method::Floor, true, _) => 2,
    }
}

impl Renderer {
    pub fn new(ctx: GpuContext, width: u32, height: u32) -> Result<Self> {
        check_size(&ctx, width, height)?;
        let pipelines = Pipelines::new(&ctx, true)?;
        let tf = TfTexture::new(&ctx);
        let tf_cpu = TransferFunction::preset("gray")?;
        tf.upload(&ctx, &tf_cpu);
        let frame_buffer = ctx.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("frame uniforms"),
            size: std::mem::size_of::<FrameUniforms>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let linear = |label| {
            ctx.device.create_sampler(&wgpu::SamplerDescriptor {
                label: Some(label),
                address_mode_u: wgpu::AddressMode::ClampToEdge,
                address_mode_v: wgpu::AddressMode::ClampToEdge,
                address_mode_w: wgpu::AddressMode::ClampToEdge,
                mag_filter: wgpu::FilterMode::Linear,
                min_filter: wgpu::FilterMode::Linear,
                ..Default::default()
            })
        };
        let volume_sampler = linear("volume sampler");
        let light_sampler = linear("light sampler");
        let dummy = LightSet::new(
            &ctx,
            "no light",
            wgpu::TextureFormat::Rgba16Float,
            [1, 1],
            1,
            0,
        );
        let no_light_group = targets::light_bind_group(
            &ctx,
            &pipelines.light_layout,
            "no light buffers",
            &dummy.array,
            &dummy.array,
        );
        let geometry = GpuGeometry::new(&ctx);
        let eye = EyeTarget::new(&ctx, width, height);
        let display_uniforms = ctx.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("display uniforms"),
            size: std::mem::size_of::<DisplayUniforms>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        Ok(Renderer {
            ctx,
            pipelines,
            tf,
            tf_cpu,
            frame_buffer,
            volume_sampler,
            light_sampler,
            volume: None,
            frame_group: None,
            no_light_group,
            _dummy: dummy,
            geometry,
            eye,
            shadows: None,
            final_light: None,
            background: [0.0; 3],
            display_uniforms,
            display_group: None,
            timer: None,
            shadow_rebuilds: 0,
        })
    }

    pub fn context(&self) -> &GpuContext {
        &self.ctx
    }

    pub fn size(&self) -> (u32, u32) {
        (self.eye.width, self.eye.height)
    }

    /// Rebuilds only the size-dependent eye target.
    pub fn resize(&mut self, width: u32, height: u32) -> Result<()> {
        check_size(&self.ctx, width, height)?;
        if (width, height) != self.size() {
            self.eye = EyeTarget::new(&self.ctx, width, height);
            self.display_group = None;
        }
        Ok(())
    }

    pub fn set_volume(&mut self, vol: &Volume) -> Result<()> {
        let texture = VolumeTexture::new(&self.ctx, vol)?;
        let frame_group = self
            .ctx
            .device
            .create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("frame bind group"),
                layout: &self.pipelines.frame_layout,
                entries: &[
                    wgpu::BindGroupEntry {
                        binding: 0,
                        resource: self.frame_buffer.as_entire_binding(),
                    },
                    wgpu::BindGroupEntry {
                        binding: 1,
                        resource: wgpu::BindingResource::TextureView(&texture.view),
                    },
                    wgpu::BindGroupEntry {
                        binding: 2,
                        resource: wgpu::BindingResource::Sampler(&self.volume_sampler),
                    },
                    wgpu::BindGroupEntry {
                        binding: 3,
                        resource: wgpu::BindingResource::TextureView(&self.tf.view),
                    },
                    wgpu::BindGroupEntry {
                        binding: 4,
                        resource: wgpu::BindingResource::Sampler(&self.light_sampler),
                    },
                ],
            });
        let visible = crate::volume::occupancy::visible_bounds(vol, &self.tf_cpu);
        self.volume = Some(VolumeInfo {
            extent: DVec3::from_array(vol.extent()),
            dims: vol.dims,
            texture,
            volume: vol.clone(),
            visible,
        });
        self.frame_group = Some(frame_group);
        Ok(())
    }

    /// Whether frames measure their GPU time with timestamp queries (`FrameStats::gpu_ms`); this
    /// waits for each frame to finish. Returns false where the adapter has no timestamps.
    pub fn set_gpu_timing(&mut self, on: bool) -> bool {
        if !on || !self.ctx.features.contains(wgpu::Features::TIMESTAMP_QUERY) {
            self.timer = None;
            return false;
        }
        if self.timer.is_none() {
            let d = &self.ctx.device;
            let buffer = |label, usage| {
                d.create_buffer(&wgpu::BufferDescriptor {
                    label: Some(label),
                    size: 16,
                    usage,
                    mapped_at_creation: false,
                })
            };
            self.timer = Some(GpuTimer {
                queries: d.create_query_set(&wgpu::QuerySetDescriptor {
                    label: Some("frame timestamps"),
                    ty: wgpu::QueryType::Timestamp,
                    count: 2,
                }),
                resolve: buffer(
                    "timestamp resolve",
                    wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC,
                ),
                read: buffer(
                    "timestamp readback",
                    wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                ),
            });
        }
        true
    }

    fn read_gpu_ms(&self) -> Result<Option<f64>> {
        let Some(t) = &self.timer else {
            return Ok(None);
        };
        let slice = t.read.slice(..);
        let (tx, rx) = std::sync::mpsc::channel();
        slice.map_async(wgpu::MapMode::Read, move |r| {
            let _ = tx.send(r);
        });
        self.ctx.wait_idle()?;
        rx.recv()
            .map_err(|e| Error::Gpu(e.to_string()))?
            .map_err(|e| Error::Gpu(e.to_string()))?;
        let stamps: [u64; 2] = {
            let data = slice
                .get_mapped_range()
                .map_err(|e| Error::Gpu(e.to_string()))?;
            bytemuck::pod_read_unaligned(&data[..16])
        };
        t.read.unmap();
        let period = self.ctx.queue.get_timestamp_period() as f64;
        Ok(Some(
            stamps[1].wrapping_sub(stamps[0]) as f64 * period / 1e6,
        ))
    }

    pub fn set_transfer_function(&mut self, tf: &TransferFunction) {
        self.tf.upload(&self.ctx, tf);
        self.tf_cpu = tf.clone();
        if let Some(v) = self.volume.as_mut() {
            v.visible = crate::volume::occupancy::visible_bounds(&v.volume, tf);
        }
    }

    /// The world box the TF makes visible (slices and light buffers are fitted to it).
    pub fn visible_bounds(&self) -> Option<(DVec3, DVec3)> {
        self.volume.as_ref().and_then(|v| v.visible)
    }

    /// Most slices per pass this device allows: 4 slices per RGBA attachment, as many
    /// attachments as the device takes at the light precision's bytes per sample.
    pub fn max_spp(&self, precision: LightPrecision) -> u32 {
        let p = precision.resolve(self.ctx.features);
        max_attachments(&self.ctx, p.format(4)) * 4
    }

    /// The slice count a setting resolves to: `auto` is two slices per voxel crossed along the
    /// slicing direction (Nyquist for trilinearly reconstructed data: one per voxel leaves
    /// visible wood grain on dense TFs, 21 vs 32 dB on the blobs at 64 vs 256 slices).
    pub fn resolve_slices(&self, slices: SliceCount, sweep: DVec3) -> u32 {
        match (slices, &self.volume) {
            (SliceCount::Fixed(n), _) => n,
            (SliceCount::Auto, Some(v)) => {
                ((2.0 * voxels_along(sweep, v.dims)).ceil() as u32).clamp(1, MAX_SLICES)
            }
            (SliceCount::Auto, None) => 1,
        }
    }

    /// Light-buffer size: one texel per voxel the footprint spans as seen from the light, or that
    /// shape scaled so its longest side is `res`.
    fn light_size(
        &self,
        proj: &LightProjection,
        voxels: [f64; 3],
        res: Option<u32>,
    ) -> Result<[u32; 2]> {
        let max = self.ctx.limits.max_texture_dimension_2d;
        let (w, h) = proj.voxels_across(voxels);
        // The projection adds a rim; one texel more per side keeps a texel per voxel.
        let (w, h) = (w + 2.0, h + 2.0);
        let scale = match res {
            Some(r) if r == 0 || r > max => return Err(Error::LightRes(r, max)),
            Some(r) => r as f64 / w.max(h),
            None => 1.0,
        };
        Ok([
            ((w * scale).ceil() as u32).clamp(1, max),
            ((h * scale).ceil() as u32).clamp(1, max),
        ])
    }

    fn check(&self, s: &RenderSettings) -> Result<()> {
        if let SliceCount::Fixed(n) = s.slices {
            if n == 0 || n > MAX_SLICES {
                return Err(Error::SliceCount(n, MAX_SLICES));
            }
        }
        let max_spp = self.max_spp(s.light_precision);
        if matches!(s.method, Method::Mspp | Method::Floor) && (s.spp == 0 || s.spp > max_spp) {
            return Err(Error::SlicesPerPass(s.spp, max_spp));
        }
        if s.light_precision == LightPrecision::Float32 {
            let need = wgpu::Features::FLOAT32_BLENDABLE | wgpu::Features::FLOAT32_FILTERABLE;
            if !self.ctx.features.contains(need) {
                return Err(Error::Gpu(
                    "f32 light buffers need float32 blending and filtering, which this adapter lacks".into(),
                ));
            }
        }
        Ok(())
    }

    /// Draws one frame into the eye target; returns what it cost. Any wgpu error becomes `Err`.
    pub fn render(&mut self, scene: &Scene, settings: &RenderSettings) -> Result<FrameStats> {
        self.check(settings)?;
        let ctx = self.ctx.clone();
        ctx.scoped(|| self.render_inner(scene, settings))
    }

    fn render_inner(&mut self, scene: &Scene, s: &RenderSettings) -> Result<FrameStats> {
        let vol = self
            .volume
            .as_ref()
            .ok_or_else(|| Error::Gpu("no volume loaded".into()))?;
        let (e, dims) = (vol.extent, vol.dims);
        // Nothing visible: an empty clip box gives no slices and the frame is just cleared.
        let clip = vol.visible.unwrap_or((DVec3::ZERO, DVec3::ZERO));
        let frac = (clip.1 - clip.0) / e;
        let voxels = [0, 1, 2].map(|i| dims[i] as f64 * frac[i]);
        let cam = scene.camera;
        let (forward, _, _) = cam.basis();
        let l = scene.light.dir();
        let shadows = scene.shadows && s.method != Method::ViewAligned;
        // View-aligned slices face the eye; the others lie across the half vector, Eq. (1),
        // and are drawn starting from the light's side.
        let (sweep, order) = match s.method {
            Method::ViewAligned => (forward, BlendOrder::FrontToBack),
            _ => {
                let (axis, ftb) = half_angle_axis(-forward, l);
                let order = if ftb {
                    BlendOrder::FrontToBack
                } else {
                    BlendOrder::BackToFront
                };
                (-axis, order)
            }
        };
        let requested = self.resolve_slices(s.slices, sweep);
        self.geometry.update(&self.ctx, e, clip, sweep, requested);
        let spacing = self.geometry.stack.spacing;
        // Slices left after dropping the empty ones; the methods see only these.
        let n = self.geometry.stack.count;
        let m = match s.method {
            Method::Mspp | Method::Floor => s.spp.min(n.max(1)),
            _ => 1,
        };

        let light = light_projection_aabb(l, clip.0, clip.1);
        let mut mode = MODE_HALF_ANGLE;
        let mut channels = 1;
        let mut seed_layer = false;
        let mut fused = false;
        if shadows {
            mode = match (s.method, s.variant) {
                (Method::HalfAngle, _) => MODE_HALF_ANGLE,
                (Method::Floor, _) => MODE_PREFIX,
                (_, MsppVariant::Prefix) => MODE_PREFIX,
                (_, MsppVariant::Paper) => MODE_PAPER,
            };
            // One channel per light buffer while the slices fit the attachments (the paper's
            // layout; prefix then seeds by copying a layer), else four slices packed per RGBA
            // texel.
            let precision = s.light_precision.resolve(self.ctx.features);
            let k1 = max_attachments(&self.ctx, precision.format(1));
            channels = if mode == MODE_HALF_ANGLE || m <= k1 {
                1
            } else {
                4
            };
            seed_layer = mode == MODE_PREFIX && channels == 1;
            let format = precision.format(channels);
            let size = self.light_size(&light, voxels, s.light_res)?;
            let image = [self.eye.width, self.eye.height];
            // The eye buffer and m light buffers must fit one render pass's attachments.
            let fits = m < self
                .ctx
                .limits
                .max_color_attachments
                .min(MAX_LIGHT_ATTACHMENTS)
                && targets::texel_bytes(self.eye.format) + m as u64 * targets::texel_bytes(format)
                    <= self.ctx.limits.max_color_attachment_bytes_per_sample as u64;
            fused = s.method == Method::Mspp
                && seed_layer
                && targets::fuse_passes(image, size, m, fits);
            // Room for a few texels more than this frame needs: the footprint changes with the
            // light's direction, and the textures are kept while they hold it (below).
            let mut canvas = size.map(|x| {
                x.next_multiple_of(16)
                    .min(self.ctx.limits.max_texture_dimension_2d)
            });
            if fused {
                // The eye buffer only grows here (back to the image size on resize), so a light
                // orbit does not reallocate it frame after frame.
                canvas = [0, 1].map(|i| self.eye.canvas[i].max(canvas[i]));
                if canvas != self.eye.canvas {
                    self.eye = EyeTarget::with_canvas(&self.ctx, image[0], image[1], canvas);
                    self.display_group = None;
                }
            }
            let layout = ShadowLayout {
                mode,
                // A seed layer adds layer 0, the light entering the pass.
                layers: if seed_layer {
                    m + 1
                } else {
                    m.div_ceil(channels)
                },
                channels,
                seed_layer,
                fused,
                format,
                size,
                canvas,
            };
            // Kept while they hold this frame's light buffer and are not 4 times too large, so
            // orbiting the light does not reallocate them frame after frame.
            let area = |c: [u32; 2]| c[0] as u64 * c[1] as u64;
            let kept = self.shadows.as_mut().filter(|t| {
                let o = t.layout;
                let same = ShadowLayout {
                    size: o.size,
                    canvas: o.canvas,
                    ..layout
                } == o;
                let holds = (0..2).all(|i| o.canvas[i] >= canvas[i]);
                let shared = !fused || o.canvas == canvas;
                same && holds && shared && area(o.canvas) <= 4 * area(canvas)
            });
            match kept {
                Some(t) => t.layout.size = size,
                None => {
                    self.shadows = Some(ShadowTargets::new(
                        &self.ctx,
                        &self.pipelines.light_layout,
                        &self.no_light_group,
                        layout,
                    ));
                    self.shadow_rebuilds += 1;
                }
            }
        }

        let light_seg = spacing / sweep.dot(l).abs().max(1e-6);
        let u = FrameUniforms {
            clip_from_world: mat(
                cam.clip_from_world(self.eye.width as f64 / self.eye.height as f64)
            ),
            light_from_world: mat(light.light_from_world),
            eye_pos: v4(cam.eye(), 1.0),
            box_extent: v4(e, 0.0),
            sweep: v4(sweep, spacing),
            light_dir: v4(l, light_seg),
            params: [
                scene.ambient as f32,
                (1.0 / DREF) as f32,
                (LUT_SIZE - 1) as f32,
                0.0,
            ],
            flags: [
                shadows as u32,
                (s.estimator == ShadowEstimator::Midpoint) as u32,
                mode,
                0,
            ],
            group: [m, channels, n, seed_layer as u32],
            light_rect: match (shadows, self.shadows.as_ref()) {
                (true, Some(t)) => {
                    let ([w, h], [cw, ch]) = (t.layout.size, t.layout.canvas);
                    [w as f32, h as f32, cw as f32, ch as f32]
                }
                _ => [1.0; 4],
            },
        };
        self.ctx
            .queue
            .write_buffer(&self.frame_buffer, 0, bytemuck::bytes_of(&u));

        let frame_group = self.frame_group.as_ref().expect("set with the volume");
        let shadow_targets = if shadows { self.shadows.as_ref() } else { None };
        let mut f = FrameEncoder::new(
            &self.ctx,
            &mut self.pipelines,
            frame_group,
            &self.no_light_group,
            &self.geometry.buffer,
            &self.geometry.stack,
            &self.eye,
            order,
        );
        let expected = expected_passes(s.method, s.variant, shadows, fused, n, m);
        f.timestamps = self.timer.as_ref().map(|t| (&t.queries, expected));
        if let Some(t) = shadow_targets {
            f.light_size = t.layout.size;
        }
        match s.method {
            Method::ViewAligned => view_aligned::encode(&mut f),
            Method::HalfAngle => half_angle::encode(&mut f, shadow_targets),
            Method::Mspp => mspp::encode(&mut f, m, s.variant, shadow_targets),
            Method::Floor => mspp::encode_floor(&mut f, shadow_targets),
        }
        let timed = f.timestamps.is_some();
        let (mut enc, passes, draw_calls) = f.finish_encoder();
        let timed = timed && passes == expected;
        if let (true, Some(t)) = (timed, &self.timer) {
            enc.resolve_query_set(&t.queries, 0..2, &t.resolve, 0);
            enc.copy_buffer_to_buffer(&t.resolve, 0, &t.read, 0, 16);
        }
        self.ctx.queue.submit([enc.finish()]);
        let gpu_ms = if timed { self.read_gpu_ms()? } else { None };

        let groups = n.div_ceil(m);
        self.final_light = shadow_targets.filter(|_| n > 0).map(|_| match mode {
            MODE_HALF_ANGLE => FinalLight { set: 0, channel: 0 },
            // Layer r of a seed-layer set is the light after the pass's r slices.
            MODE_PREFIX => FinalLight {
                set: ((groups - 1) % 2) as usize,
                channel: (n - (groups - 1) * m) - (!seed_layer) as u32,
            },
            _ => FinalLight {
                set: 1 + (groups % 2) as usize,
                channel: 0,
            },
        });
        self.background = scene.background;

        let mut buffers = vec![
            ("volume texture".to_string(), vol.texture.bytes),
            ("transfer function".to_string(), self.tf.bytes),
            ("eye buffer".to_string(), self.eye.bytes()),
            ("slice vertices".to_string(), self.geometry.bytes()),
            ("frame uniforms".to_string(), self.frame_buffer.size()),
        ];
        if let Some(t) = shadow_targets {
            buffers.extend(t.bytes());
        }
        Ok(FrameStats {
            method: match (s.method, s.variant) {
                (Method::Mspp, MsppVariant::Paper) => "mspp-paper".into(),
                (m, _) => m.name().into(),
            },
            slices: requested,
            drawn_slices: n,
            spp: m,
            passes,
            draw_calls,
            fused,
            front_to_back: order == BlendOrder::FrontToBack,
            gpu_ms,
            light_size: shadow_targets.map(|t| t.layout.size),
            buffers,
        })
    }

    /// The eye buffer as the scene model's 8-bit image: `round(255 * clamp(C + (1 - A) bg))`.
    pub fn read_rgb8(&self) -> Result<image::RgbImage> {
        let (w, h) = self.size();
        let bytes = read_texture(&self.ctx, &self.eye.texture, 0, w, h)?;
        let px = decode_floats(self.eye.format, &bytes);
        let bg = self.background;
        let mut img = image::RgbImage::new(w, h);
        for (i, p) in img.pixels_mut().enumerate() {
            let c = &px[i * 4..i * 4 + 4];
            for k in 0..3 {
                let v = c[k] as f64 + (1.0 - c[3] as f64) * bg[k];
                p[k] = (255.0 * v.clamp(0.0, 1.0)).round() as u8;
            }
        }
        Ok(img)
    }

    /// The light left after the last slice, as seen from the light (the paper's Fig. 7 insets).
    pub fn read_attenuation(&self) -> Result<Option<image::GrayImage>> {
        let (Some(fl), Some(t)) = (self.final_light, self.shadows.as_ref()) else {
            return Ok(None);
        };
        let set = &t.sets[fl.set];
        let fmt = set.texture.format();
        let cpa = if set.texture_label.starts_with("attenuation") {
            1
        } else {
            t.layout.channels
        };
        let comps = match fmt.components() {
            1 => 1,
            _ => 4,
        };
        let [w, h] = t.layout.size;
        let layer = fl.channel / cpa;
        let bytes = read_texture(&self.ctx, &set.texture, layer, w, h)?;
        let v = decode_floats(fmt, &bytes);
        let comp = (fl.channel % cpa) as usize;
        let img = image::GrayImage::from_fn(w, h, |x, y| {
            let i = (y * w + x) as usize * comps + comp;
            image::Luma([(255.0 * v[i].clamp(0.0, 1.0)).round() as u8])
        });
        Ok(Some(img))
    }

    /// The eye buffer, for a window to resolve with [`Renderer::display_pass`].
    pub fn eye_view(&self) -> &wgpu::TextureView {
        &self.eye.view
    }

    /// Resolves the eye buffer (`C + (1 - A) background`) into a displayable unorm target of the
    /// same size, e.g. a texture a GUI shows.
    pub fn resolve(
        &mut self,
        target: &wgpu::TextureView,
        format: wgpu::TextureFormat,
    ) -> Result<()> {
        let ctx = self.ctx.clone();
        ctx.scoped(|| {
            let bg = self.background;
            let u = DisplayUniforms {
                background: [bg[0] as f32, bg[1] as f32, bg[2] as f32, 1.0],
            };
            self.ctx
                .queue
                .write_buffer(&self.display_uniforms, 0, bytemuck::bytes_of(&u));
            // The bind group reads the eye buffer: made again only after a resize.
            if self.display_group.is_none() {
                self.display_group = Some(self.ctx.device.create_bind_group(
                    &wgpu::BindGroupDescriptor {
                        label: Some("display bind group"),
                        layout: &self.pipelines.display_layout,
                        entries: &[
                            wgpu::BindGroupEntry {
                                binding: 0,
                                resource: wgpu::BindingResource::TextureView(&self.eye.view),
                            },
                            wgpu::BindGroupEntry {
                                binding: 1,
                                resource: self.display_uniforms.as_entire_binding(),
                            },
                        ],
                    },
                ));
            }
            let group = self.display_group.as_ref().expect("made above");
            let pipe = self.pipelines.display(&self.ctx, format).clone();
            let mut enc = self
                .ctx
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
            self.ctx.queue.submit([enc.finish()]);
            Ok(())
        })
    }

    /// How often the light textures were allocated (layout changes, or a light footprint that
    /// outgrew them).
    pub fn shadow_target_rebuilds(&self) -> u64 {
        self.shadow_rebuilds
    }

    pub fn geometry_rebuilds(&self) -> u64 {
        self.geometry.rebuilds
    }

    /// Slice polygons of the current stack (for wireframe debug views).
    pub fn slice_stack(&self) -> &crate::slicer::SliceStack {
        &self.geometry.stack
    }
}

fn check_size(ctx: &GpuContext, w: u32, h: u32) -> Result<()> {
    let max = ctx.limits.max_texture_dimension_2d;
    if w == 0 || h == 0 || w > max || h > max {
        return Err(Error::ImageSize(w, h, max));
    }
    Ok(())
}

/// Colour attachments of `format` one light pass may use on this device.
pub fn max_attachments(ctx: &GpuContext, format: wgpu::TextureFormat) -> u32 {
    let per = targets::texel_bytes(format).max(1) as u32;
    ctx.limits
        .max_color_attachments
        .min(crate::gpu::shaders::MAX_LIGHT_ATTACHMENTS)
        .min(ctx.limits.max_color_attachment_bytes_per_sample / per)
        .max(1)
}

fn mat(m: DMat4) -> [[f32; 4]; 4] {
    m.as_mat4().to_cols_array_2d()
}

fn v4(v: DVec3, w: f64) -> [f32; 4] {
    [v.x as f32, v.y as f32, v.z as f32, w as f32]
}
