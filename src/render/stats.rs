//! What a frame cost: the counts its plan predicts, what the recorder recorded, its GPU time and
//! fragments where measured, and every GPU allocation it used.

use super::frame::FrameSetup;
use crate::gpu::encoder::Recorded;
use crate::plan::BlendOrder;

/// What a frame cost: the counts the algorithms predict and every GPU allocation it used.
#[derive(Clone, Debug, Default)]
pub struct FrameStats {
    pub method: String,
    /// Slices asked for across the whole box.
    pub slices: u32,
    /// Slices drawn: those that cut what the TF makes visible.
    pub drawn_slices: u32,
    pub spp: u32,
    /// Render passes and draw calls the frame's plan has.
    pub passes: u32,
    pub draw_calls: u32,
    /// What the GPU encoder recorded (tests hold it against the plan).
    pub recorded_passes: u32,
    pub recorded_draws: u32,
    /// prefix MSPP drew each group's eye pass and the next group's light pass in one render pass.
    pub fused: bool,
    pub front_to_back: bool,
    /// GPU time from the first pass's start to the last pass's end, when timing is on.
    pub gpu_ms: Option<f64>,
    /// Fragment shader invocations of the whole frame, when counting is on.
    pub fragments: Option<u64>,
    pub light_size: Option<[u32; 2]>,
    /// The light-volume method: its grid's texels, and whether this frame built its light (a
    /// frame whose camera alone moved reads the kept one).
    pub light_volume: Option<[u32; 3]>,
    pub light_built: bool,
    /// `(what, bytes)` of every texture and buffer the frame touched.
    pub buffers: Vec<(String, u64)>,
}

impl FrameStats {
    pub fn gpu_bytes(&self) -> u64 {
        self.buffers.iter().map(|b| b.1).sum()
    }
}

impl FrameStats {
    /// The stats of the frame `setup` decided, as recorded; timings, fragments and buffers are
    /// the caller's to add.
    pub fn of(setup: &FrameSetup, recorded: Recorded) -> FrameStats {
        let plan = &setup.plan;
        FrameStats {
            method: plan.method_name().into(),
            slices: setup.requested,
            drawn_slices: plan.slices,
            spp: plan.m,
            passes: plan.pass_count(),
            draw_calls: plan.draw_count(),
            recorded_passes: recorded.passes,
            recorded_draws: recorded.draws,
            fused: plan.shadow.is_some_and(|s| s.layout.shared()),
            front_to_back: setup.slicing.order == BlendOrder::FrontToBack,
            gpu_ms: None,
            fragments: None,
            light_size: plan.shadow.map(|s| s.size),
            light_volume: setup.light_volume.map(|l| l.grid.dims),
            light_built: plan.builds_light(),
            buffers: Vec::new(),
        }
    }
}
