//! MSPP (the paper's Algorithm 2): m slices per pass, light buffers written at once through MRT.
//!
//! `prefix`: the light pass keeps running products (channel c = light after slices 0..=c), seeded
//! from the previous pass's last channel (a layer copy, or a full-screen draw when 4 slices share a
//! texel), so each eye fragment reads one texel: 2 passes per group.
//! `paper`: per-slice light buffers, an eye pass that multiplies them with the attenuation buffer,
//! and a fold pass into the attenuation ping-pong: 3 passes per group.

use super::encoder::FrameEncoder;
use super::MsppVariant;
use crate::gpu::targets::ShadowTargets;

pub fn encode(f: &mut FrameEncoder, m: u32, variant: MsppVariant, shadows: Option<&ShadowTargets>) {
    let groups: Vec<(u32, u32)> = f.stack.groups(m).collect();
    let Some(t) = shadows else {
        for (a, b) in groups {
            f.eye_pass(None, a, b);
        }
        return;
    };
    let format = t.layout.format;
    for (g, &(a, b)) in groups.iter().enumerate() {
        let p = g % 2;
        match variant {
            MsppVariant::Prefix => {
                // With one slice per layer, the previous pass's light is one layer: copying it
                // into every layer seeds the pass without a full-screen draw. Packed layers need
                // the draw (a channel cannot be copied alone).
                let copy = g > 0 && t.layout.channels == 1;
                if copy {
                    for l in 0..t.layout.layers {
                        f.copy_layer(&t.sets[1 - p], m - 1, &t.sets[p], l);
                    }
                }
                let seed_draw = g > 0 && !copy;
                f.light_pass(
                    &t.sets[p],
                    format,
                    &t.light_groups[p],
                    !copy,
                    seed_draw,
                    Some((a, b)),
                );
                f.eye_pass(Some(&t.eye_groups[p]), a, b);
            }
            MsppVariant::Paper => {
                f.light_pass(
                    &t.sets[0],
                    format,
                    &t.light_groups[0],
                    true,
                    false,
                    Some((a, b)),
                );
                f.eye_pass(Some(&t.eye_groups[p]), a, b);
                f.fold_pass(&t.sets[1 + (1 - p)], &t.eye_groups[p], g == 0);
            }
        }
    }
}

/// The no-overhead floor: the same light and eye fragments as `prefix`, all slices in one light
/// pass and one eye pass (one pass without shadows).
pub fn encode_floor(f: &mut FrameEncoder, shadows: Option<&ShadowTargets>) {
    let n = f.stack.count;
    match shadows {
        None => f.eye_pass(None, 0, n),
        Some(t) => {
            f.light_pass(
                &t.sets[0],
                t.layout.format,
                &t.light_groups[0],
                true,
                false,
                Some((0, n)),
            );
            f.eye_pass(Some(&t.eye_groups[0]), 0, n);
        }
    }
}
