//! MSPP (the paper's Algorithm 2): m slices per pass, light buffers written at once through MRT.
//!
//! `prefix`: the light pass keeps running products, seeded from the previous pass's light (layer
//! copies, or a full-screen draw when 4 slices share a texel), so each eye fragment reads one
//! texel: 2 passes per group, or 1 when a group's eye pass shares its render pass with the next
//! group's light pass (`ShadowLayout::fused`).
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
    if variant == MsppVariant::Prefix && t.layout.fused {
        return encode_fused(f, m, &groups, t);
    }
    for (g, &(a, b)) in groups.iter().enumerate() {
        let p = g % 2;
        match variant {
            MsppVariant::Prefix => {
                // With one slice per layer, the previous pass's light is one layer: copying it
                // into every layer seeds the pass without a full-screen draw. Packed layers need
                // the draw (a channel cannot be copied alone).
                let copy = g > 0 && t.layout.seed_layer;
                if copy {
                    seed_by_copies(f, m, t, 1 - p, p);
                }
                let seed_draw = g > 0 && !copy;
                f.light_pass(
                    &t.sets[p],
                    &t.light_groups[p],
                    !copy,
                    seed_draw,
                    Some((a, b)),
                );
                f.eye_pass(Some(&t.eye_groups[p]), a, b);
            }
            MsppVariant::Paper => {
                fresh_light_pass(f, t, (a, b));
                f.eye_pass(Some(&t.eye_groups[p]), a, b);
                f.fold_pass(&t.sets[1 + (1 - p)], &t.eye_groups[p], g == 0);
            }
        }
    }
}

/// Slices `a..b` into set 0, cleared to full light first (nothing carried in).
fn fresh_light_pass(f: &mut FrameEncoder, t: &ShadowTargets, (a, b): (u32, u32)) {
    f.light_pass(&t.sets[0], &t.light_groups[0], true, false, Some((a, b)));
}

/// Layer c of a seed-layer set holds the light reaching slice c of its pass; the light leaving a
/// full pass (layer m) reaches every slice of the next one until its own slices multiply in.
/// Seeds set `to` from set `from`.
fn seed_by_copies(f: &mut FrameEncoder, m: u32, t: &ShadowTargets, from: usize, to: usize) {
    for l in 0..t.layout.layers {
        f.copy_layer(&t.sets[from], m, &t.sets[to], l);
    }
}

/// prefix, one slice per layer, G groups in G + 1 render passes: group 0's light pass, then group
/// g's eye pass together with group g + 1's light pass into the other set (which group g's eye
/// pass does not read), then the last group's eye pass.
fn encode_fused(f: &mut FrameEncoder, m: u32, groups: &[(u32, u32)], t: &ShadowTargets) {
    let Some(&first) = groups.first() else {
        return;
    };
    fresh_light_pass(f, t, first);
    for (g, &eye) in groups.iter().enumerate() {
        let p = g % 2;
        match groups.get(g + 1) {
            Some(&light) => {
                seed_by_copies(f, m, t, p, 1 - p);
                // Both draws bind set p alone: light_groups[1 - p] and eye_groups[p] read it.
                f.fused_pass(
                    &t.eye_groups[p],
                    eye,
                    &t.sets[1 - p],
                    &t.light_groups[1 - p],
                    light,
                );
            }
            None => f.eye_pass(Some(&t.eye_groups[p]), eye.0, eye.1),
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
            fresh_light_pass(f, t, (0, n));
            f.eye_pass(Some(&t.eye_groups[0]), 0, n);
        }
    }
}
