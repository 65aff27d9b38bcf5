//! A view's light volume (the light-volume method): kept while what its light depends on stays,
//! built where it changed, let go where a frame reads none; and group 0, which binds it.

use super::View;
use crate::gpu::light_volume::LightVolume;
use crate::plan::LightVolumePlan;
use crate::render::frame::FrameSetup;
use crate::render::shared::{frame_bind_group, Shared};

impl View {
    /// The light volume `setup` reads. A kept light serves where what it depends on is the
    /// same (`LightVolumePlan::key` and the volume's, TF's and layers' count) and its grid is as
    /// fine as the one asked for: a camera-only frame, also a preview's coarser request after a
    /// still frame (its grid and map then replace the asked ones). Otherwise the plan builds
    /// the asked grid first, made where its size changed. Let go where the frame reads none.
    pub(super) fn prepare_light_volume(&mut self, shared: &Shared, setup: &mut FrameSetup) {
        let Some(lp) = setup.light_volume.as_mut() else {
            if self.light_volume.take().is_some() {
                self.frame_group = self.frame_bind_group(shared);
            }
            return;
        };
        use std::hash::{Hash, Hasher};
        let mut h = std::collections::hash_map::DefaultHasher::new();
        (lp.key, shared.light_inputs).hash(&mut h);
        lp.key = h.finish();
        let kept = self.light_volume.as_ref().and_then(|(v, _)| v.built);
        // Its box may grow with the camera (a pre-integrated slab's reach): the kept grid must
        // cover the one asked for.
        let inside = |k: &LightVolumePlan| {
            k.covers.0.cmple(lp.covers.0).all() && k.covers.1.cmpge(lp.covers.1).all()
        };
        let serves =
            |k: &LightVolumePlan| k.key == lp.key && k.grid.spacing <= lp.grid.spacing && inside(k);
        if let Some(k) = kept.filter(serves) {
            *lp = k;
            setup.uniforms.light_from_world = k.grid.tex_from_world.as_mat4().to_cols_array_2d();
            return;
        }
        let soft = lp.blur.map(|b| b.pad);
        if self
            .light_volume
            .as_ref()
            .is_none_or(|(v, _)| v.dims != lp.grid.dims || v.soft != soft)
        {
            let layout = &shared.pipelines.light_volume.layout;
            let v = LightVolume::new(&shared.ctx, layout, lp.grid.dims, soft);
            let build = frame_bind_group(shared, &self.frame_buffer, &shared.white, None);
            self.light_volume = Some((v, build));
            self.frame_group = self.frame_bind_group(shared);
        }
        let (v, _) = self.light_volume.as_ref().expect("made above");
        v.set_grid(&shared.ctx, lp);
        setup.plan = setup.plan.clone().building_light();
    }

    /// Forgets the kept light: the next light-volume frame builds it (the bench times builds).
    pub fn forget_light(&mut self) {
        if let Some((v, _)) = self.light_volume.as_mut() {
            v.built = None;
        }
    }

    /// Group 0 as the view stands: its incoming light and its light volume.
    pub(super) fn frame_bind_group(&self, shared: &Shared) -> wgpu::BindGroup {
        let incoming = self.incoming.as_ref().map_or(&shared.white, |i| &i.texture);
        let light = self.light_volume.as_ref().map(|(v, _)| &v.view);
        frame_bind_group(shared, &self.frame_buffer, incoming, light)
    }
}
