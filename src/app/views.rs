//! The viewer's GPU views: the renderer of the main 3D view, the second view a comparison draws
//! on the same shared resources, the display textures the window shows them through, and where
//! the last UI frame laid them out. What to draw and when is the frame schedule's choice; these
//! draw it.

use std::sync::Arc;

use crate::error::Result;
use crate::gpu::GpuContext;
use crate::model::scene::Scene;
use crate::model::settings::RenderSettings;
use crate::model::transfer::TransferFunction;
use crate::render::{FrameStats, PendingFrame, Renderer, View};
use crate::volume::Volume;

use super::display::{self, Display, DISPLAY_FORMAT};
use super::slices::Slices;

/// The views' size before the first layout says how large the central panel is.
const FIRST_VIEW_SIZE: (u32, u32) = (640, 480);

/// The GPU views and their displays.
pub struct Views {
    pub renderer: Renderer,
    /// Draws the compared method, on the same shared resources.
    second: Option<View>,
    main: Option<Display>,
    side: Option<Display>,
    /// Where the last UI frame laid the GPU pictures out (points): main (false), then side.
    pub rects: Vec<(egui::Rect, bool)>,
}

impl Views {
    /// The views of `volume` on `ctx`'s device (GPU timing on where the adapter has it).
    pub fn new(ctx: GpuContext, volume: Arc<Volume>) -> Result<Views> {
        let mut renderer = Renderer::new(ctx, FIRST_VIEW_SIZE.0, FIRST_VIEW_SIZE.1)?;
        let (shared, _) = renderer.parts();
        shared.set_volume(volume)?;
        renderer.set_gpu_timing(true);
        Ok(Views {
            renderer,
            second: None,
            main: None,
            side: None,
            rects: Vec::new(),
        })
    }

    /// Puts another volume on the GPU (the views' next frames draw it).
    pub fn set_volume(&mut self, volume: Arc<Volume>) -> Result<()> {
        let (shared, _) = self.renderer.parts();
        shared.set_volume(volume)
    }

    /// The main view at `size` with `tf`, for a new frame.
    fn prepare(&mut self, size: [u32; 2], tf: &TransferFunction) -> Result<()> {
        self.renderer.resize(size[0], size[1])?;
        if self.renderer.shared().transfer_function() != tf {
            self.renderer.set_transfer_function(tf);
        }
        Ok(())
    }

    /// A whole frame at `size` at once (a preview); `wait` for the GPU to finish it, where the
    /// platform lets work block, so its time is the frame's.
    pub fn draw_whole(
        &mut self,
        size: [u32; 2],
        (tf, scene, settings): (&TransferFunction, &Scene, &RenderSettings),
        wait: bool,
    ) -> Result<FrameStats> {
        self.prepare(size, tf)?;
        let stats = self.renderer.render(scene, settings)?;
        if wait {
            self.renderer.context().wait_idle()?;
        }
        Ok(stats)
    }

    /// A frame at `size` to be drawn in pieces ([`Views::advance`]).
    pub fn begin(
        &mut self,
        size: [u32; 2],
        (tf, scene, settings): (&TransferFunction, &Scene, &RenderSettings),
    ) -> Result<PendingFrame> {
        self.prepare(size, tf)?;
        let (shared, view) = self.renderer.parts();
        view.begin(shared, scene, settings)
    }

    /// The next `slices` of a frame in pieces; its stats once complete.
    pub fn advance(&mut self, frame: &mut PendingFrame, slices: u32) -> Result<Option<FrameStats>> {
        let (shared, view) = self.renderer.parts();
        view.advance(shared, frame, slices)
    }

    /// The main view's complete frame onto its display.
    pub fn show_main(&mut self, size: [u32; 2]) -> Result<()> {
        let gpu = self.renderer.context().clone();
        Display::ensure(&mut self.main, size, &gpu);
        let main = self.main.as_ref().expect("made above");
        self.renderer.resolve(&main.view, DISPLAY_FORMAT)
    }

    /// The second view's frame of `scene` with `settings`, at `size`, onto its display.
    pub fn show_second(
        &mut self,
        size: [u32; 2],
        scene: &Scene,
        settings: &RenderSettings,
    ) -> Result<FrameStats> {
        let gpu = self.renderer.context().clone();
        Display::ensure(&mut self.side, size, &gpu);
        let (shared, _) = self.renderer.parts();
        let second = match &mut self.second {
            Some(v) => v,
            None => self.second.insert(View::new(shared, size[0], size[1])?),
        };
        second.resize(shared, size[0], size[1])?;
        let stats = second.render(shared, scene, settings)?;
        let side = self.side.as_ref().expect("made above");
        second.resolve(shared, &side.view, DISPLAY_FORMAT)?;
        Ok(stats)
    }

    /// The difference of the two views' pictures (its PSNR, and the picture x8).
    pub fn difference(&mut self, ctx: &egui::Context) -> Result<(f64, egui::TextureHandle)> {
        let (shared, view) = self.renderer.parts();
        let a = view.read_rgb8(shared)?;
        let b = match &self.second {
            Some(s) => s.read_rgb8(shared)?,
            None => a.clone(),
        };
        Ok(display::difference(
            ctx,
            "difference of the methods",
            &a,
            &b,
        ))
    }

    /// No second view (its targets are freed with it).
    pub fn drop_second(&mut self) {
        self.second = None;
    }

    /// The main view's attenuation buffer after its last slice, where it draws one.
    pub fn attenuation(&self, ctx: &egui::Context) -> Result<Option<egui::TextureHandle>> {
        Ok(self.renderer.read_attenuation()?.map(|att| {
            let gray = image::DynamicImage::ImageLuma8(att);
            display::to_texture(ctx, "attenuation", &gray, true)
        }))
    }

    /// The main view's picture as last rendered.
    pub fn picture(&self) -> Result<image::RgbImage> {
        self.renderer.read_rgb8()
    }

    /// GPU bytes held: the shared resources once, and each view's own (their light textures
    /// where the frames are `lit`).
    pub fn bytes(&self, lit: bool) -> (u64, Vec<u64>) {
        let sum = |v: Vec<(String, u64)>| v.iter().map(|b| b.1).sum::<u64>();
        let views = std::iter::once(self.renderer.view())
            .chain(self.second.as_ref())
            .map(|v| sum(v.bytes(lit)))
            .collect();
        (sum(self.renderer.shared().bytes()), views)
    }

    /// Whether the main and the side pictures have displays yet.
    pub fn displayed(&self) -> (bool, bool) {
        (self.main.is_some(), self.side.is_some())
    }

    /// The GPU pictures of the last UI frame and where they go (points), the slice views' after
    /// the 3D views'.
    pub fn pictures<'a>(&'a self, slices: &'a Slices) -> Vec<(egui::Rect, &'a wgpu::TextureView)> {
        let slices = slices
            .rects
            .iter()
            .filter_map(|&(rect, k)| slices.display(k).map(|d| (rect, &d.view)));
        self.rects
            .iter()
            .filter_map(|&(rect, side)| {
                let d = if side { &self.side } else { &self.main };
                d.as_ref().map(|d| (rect, &d.view))
            })
            .chain(slices)
            .collect()
    }
}
