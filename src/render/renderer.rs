//! The facade the tests, the CLI and the bench drive: one [`Shared`] with one [`View`].

use std::sync::Arc;

use super::shared::Shared;
use super::stats::FrameStats;
use super::view::{check_size, View};
use crate::error::Result;
use crate::gpu::GpuContext;
use crate::model::scene::Scene;
use crate::model::settings::RenderSettings;
use crate::model::transfer::TransferFunction;
use crate::slicer::SliceStack;
use crate::volume::Volume;

/// One volume and one view of it: what tests, the CLI and the bench drive.
pub struct Renderer {
    shared: Shared,
    view: View,
}

impl Renderer {
    pub fn new(ctx: GpuContext, width: u32, height: u32) -> Result<Self> {
        check_size(&ctx, width, height)?;
        let shared = Shared::new(ctx)?;
        let view = View::new(&shared, width, height)?;
        Ok(Renderer { shared, view })
    }

    pub fn context(&self) -> &GpuContext {
        &self.shared.ctx
    }

    pub fn shared(&self) -> &Shared {
        &self.shared
    }

    pub fn view(&self) -> &View {
        &self.view
    }

    /// The shared resources and the view, to draw further views beside this one.
    pub fn parts(&mut self) -> (&mut Shared, &mut View) {
        (&mut self.shared, &mut self.view)
    }

    pub fn size(&self) -> (u32, u32) {
        self.view.size()
    }

    pub fn resize(&mut self, width: u32, height: u32) -> Result<()> {
        self.view.resize(&self.shared, width, height)
    }

    /// Uploads a copy of `vol` (see [`Shared::set_volume`] to share one).
    pub fn set_volume(&mut self, vol: &Volume) -> Result<()> {
        self.shared.set_volume(Arc::new(vol.clone()))
    }

    /// Layers over the volume (read and placed on it): every frame draws their sum with it.
    pub fn set_layers(&mut self, layers: Vec<crate::model::layers::Layer>) -> Result<()> {
        self.shared.set_layers(layers)
    }

    pub fn set_transfer_function(&mut self, tf: &TransferFunction) {
        self.shared.set_transfer_function(tf)
    }

    pub fn set_gpu_timing(&mut self, on: bool) -> bool {
        self.view.set_gpu_timing(&self.shared, on)
    }

    pub fn set_fragment_counting(&mut self, on: bool) -> bool {
        self.view.set_fragment_counting(&self.shared, on)
    }

    pub fn render(&mut self, scene: &Scene, settings: &RenderSettings) -> Result<FrameStats> {
        self.view.render(&mut self.shared, scene, settings)
    }

    /// The next light-volume frame builds its light anew (the bench times builds).
    pub fn forget_light(&mut self) {
        self.view.forget_light()
    }

    pub fn read_rgb8(&self) -> Result<image::RgbImage> {
        self.view.read_rgb8(&self.shared)
    }

    pub fn read_rgb8_then(
        &self,
        then: impl FnOnce(Result<image::RgbImage>) + 'static + wgpu::WasmNotSend,
    ) {
        self.view.read_rgb8_then(&self.shared, then)
    }

    pub fn read_attenuation(&self) -> Result<Option<image::GrayImage>> {
        self.view.read_attenuation(&self.shared)
    }

    pub fn resolve(
        &mut self,
        target: &wgpu::TextureView,
        format: wgpu::TextureFormat,
    ) -> Result<()> {
        self.view.resolve(&mut self.shared, target, format)
    }

    pub fn shadow_target_rebuilds(&self) -> u64 {
        self.view.shadow_target_rebuilds()
    }

    /// Light volumes built (the light-volume method).
    pub fn light_builds(&self) -> u64 {
        self.view.light_builds()
    }

    pub fn slice_stack(&self) -> &SliceStack {
        self.view.slice_stack()
    }
}
