//! One UI frame's drawing: the frame schedule's decision carried out on the GPU views (a
//! preview at once, or the next piece of a full-quality frame), and a complete frame shown with
//! what is compared with it (the second method, or the ground truth the background computes).

use web_time::Instant;

use super::display;
use super::schedule::{RenderKey, Step};
use super::{App, Compare};
use crate::error::Result;
use crate::model::settings::RenderSettings;
use crate::render::key::PictureKey;
use crate::render::FrameStats;

impl App {
    /// The ground truth's key for a full-quality frame of `size` now.
    fn truth_key(&self, size: [u32; 2]) -> PictureKey {
        PictureKey {
            volume: self.generation,
            tf: self.model.tf.clone(),
            scene: self.model.scene,
            settings: None,
            size,
        }
    }

    /// The difference between the picture and its ground truth, where both are of this view.
    pub(super) fn compare_with_truth(&mut self, ctx: &egui::Context) {
        self.shown.truth_psnr = None;
        let Some((key, truth)) = &self.shown.truth else {
            return;
        };
        let size = [truth.width(), truth.height()];
        // A frame still being drawn has no picture to compare yet (it compares once shown).
        if self.schedule.refining()
            || self.schedule.interacting()
            || *key != self.truth_key(size)
            || self.views.renderer.size() != (size[0], size[1])
        {
            return;
        }
        match self.picture() {
            Ok(img) => {
                let (p, tex) =
                    display::difference(ctx, "difference to the ground truth", &img, truth);
                self.shown.truth_psnr = Some(p);
                self.shown.diff = Some(tex);
            }
            Err(e) => self.status = format!("error: {e}"),
        }
    }

    /// Renders the views at `full` pixels as the frame schedule says: nothing where the last
    /// frame is still what the model asks for; while something is dragged, a preview at half
    /// size and fewer slices, at once; when still, the full-quality frame in pieces over the
    /// next UI frames (the picture on show stays until it is complete, and a new input drops
    /// it), so the UI never waits on a whole frame.
    pub(super) fn render(&mut self, ctx: &egui::Context, full: [u32; 2]) -> Result<()> {
        let key = self.schedule.key(&self.model, full, self.generation);
        let key = match self.schedule.decide(&key) {
            Step::Keep => return Ok(()),
            Step::Piece => return self.refine_step(ctx),
            Step::Preview(k) | Step::Begin(k) => k,
        };
        self.schedule.take_refine();
        let settings = self.model.frame_settings(key.preview);
        let what = (&self.model.tf, &self.model.scene, &settings);
        let t = Instant::now();
        if let Some(n) = key.preview {
            let wait = self.platform.may_block;
            let stats = self.views.draw_whole(key.size, what, wait)?;
            let took = t.elapsed();
            self.shown.render_ms = took.as_secs_f64() * 1e3;
            self.schedule.previewed(n, took);
            return self.show(ctx, key, stats);
        }
        let frame = self.views.begin(key.size, what)?;
        self.schedule.begin(key, frame, t);
        self.refine_step(ctx)
    }

    /// The next piece of the full-quality frame; shows it once complete.
    fn refine_step(&mut self, ctx: &egui::Context) -> Result<()> {
        let Some((slices, frame)) = self.schedule.next_piece(Instant::now()) else {
            return Ok(());
        };
        match self.views.advance(frame, slices)? {
            None => {
                ctx.request_repaint();
                Ok(())
            }
            Some(stats) => {
                let (key, took) = self.schedule.finish().expect("a frame being refined");
                self.shown.render_ms = took.as_secs_f64() * 1e3;
                self.show(ctx, key, stats)
            }
        }
    }

    /// A complete frame: on screen, and what is compared with it.
    fn show(&mut self, ctx: &egui::Context, key: RenderKey, stats: FrameStats) -> Result<()> {
        let size = key.size;
        let settings = key.model.frame_settings(key.preview);
        let scene = key.model.scene;
        if key.preview.is_none() {
            self.schedule.full_frame(stats.slices);
        }
        self.schedule.shown(key);
        // The side panel, drawn before this, shows the new frame's stats on the next pass.
        ctx.request_repaint();
        self.shown.stats = Some(stats);
        self.views.show_main(size)?;
        self.shown.diff = None;
        self.shown.compare_psnr = None;
        self.shown.second_stats = None;
        let interacting = self.schedule.interacting();
        match self.model.compare {
            Compare::SideBySide(method) => {
                let s = RenderSettings { method, ..settings };
                self.shown.second_stats = Some(self.views.show_second(size, &scene, &s)?);
                if self.model.show_difference && !interacting {
                    let (p, tex) = self.views.difference(ctx)?;
                    self.shown.compare_psnr = Some(p);
                    self.shown.diff = Some(tex);
                }
            }
            Compare::GroundTruth if !interacting => {
                let key = self.truth_key(size);
                if self.shown.truth.as_ref().map(|t| &t.0) != Some(&key) {
                    self.shown.truth = None;
                    self.shown.truth_image = None;
                    let layers = self.views.renderer.shared().layers();
                    self.jobs.truth.request(key, self.volume.clone(), layers);
                }
                self.compare_with_truth(ctx);
            }
            Compare::GroundTruth => {}
            Compare::Off => self.views.drop_second(),
        }
        if self.model.compare != Compare::GroundTruth {
            self.jobs.truth.cancel();
        }
        self.shown.attenuation = None;
        if self.model.show_attenuation {
            self.shown.attenuation = self.views.attenuation(ctx)?;
        }
        Ok(())
    }
}
