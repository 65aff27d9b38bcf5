//! MSPP (the paper's Algorithm 2): m slices per pass, light buffers written at once through MRT.
//!
//! `prefix`: the light pass keeps running products, seeded from the previous pass's light (layer
//! copies, or a full-screen draw when 4 slices share a texel), so each eye fragment reads one
//! texel: 2 passes per group, or 1 when a group's eye pass shares its render pass with the next
//! group's light pass (`ShadowLayout::PrefixLayered { shared: true }`).
//! `paper`: per-slice light buffers, an eye pass that multiplies them with the attenuation buffer,
//! and a fold pass into the attenuation ping-pong: 3 passes per group.

use super::steps::{LayerRef, Pass, ShadowLayout, Step};
use super::Blur;
use crate::model::settings::MsppVariant;

/// Geometry nodes of `m` slices: `[0, m), [m, 2m), ...`, the last one short.
fn groups(n: u32, m: u32) -> impl Iterator<Item = std::ops::Range<u32>> {
    (0..n.div_ceil(m)).map(move |g| g * m..((g + 1) * m).min(n))
}

/// The passes for `n` slices in groups of `m`, with the light buffers of `layout` or without
/// shadows (one eye pass per group). Soft shadows blur the light between groups: once per group,
/// by m slices' spread, where the seed of the next group is made.
pub fn steps(
    n: u32,
    m: u32,
    variant: MsppVariant,
    layout: Option<ShadowLayout>,
    blur: Option<Blur>,
) -> Vec<Step> {
    let Some(layout) = layout else {
        return groups(n, m).map(|r| Step::eye(r, None)).collect();
    };
    match (variant, layout) {
        (MsppVariant::Prefix, ShadowLayout::PrefixLayered { shared: true }) => {
            shared(n, m, layout, blur)
        }
        (MsppVariant::Prefix, _) => prefix(n, m, layout, blur),
        (MsppVariant::Paper, _) => paper(n, m, blur),
    }
}

/// The eye pass of a prefix group in set p reads p's running products, and, packed, the
/// previous pass's (set 1 - p) for its first slice.
fn prefix_eye_reads(layout: ShadowLayout, p: usize) -> (usize, usize) {
    (p, if layout.seed_layer() { p } else { 1 - p })
}

/// Layer c of a seed-layer set holds the light reaching slice c of its pass; the light leaving a
/// full pass (layer m) reaches every slice of the next one until its own slices multiply in.
/// Seeds set `to` from set `from`.
fn seed_by_copies(v: &mut Vec<Step>, m: u32, layout: ShadowLayout, from: usize, to: usize) {
    for layer in 0..layout.layers(m) {
        v.push(Step::Copy {
            from: LayerRef {
                set: from,
                layer: m,
            },
            to: LayerRef { set: to, layer },
        });
    }
}

/// prefix with separate passes: per group a light pass into set g % 2 (seeded from the other
/// set: by layer copies with one slice per layer, else by a full-screen draw; packed channels
/// cannot be copied alone), then the eye pass reading it.
fn prefix(n: u32, m: u32, layout: ShadowLayout, blur: Option<Blur>) -> Vec<Step> {
    let mut v = Vec::new();
    for (g, r) in groups(n, m).enumerate() {
        let p = g % 2;
        if let (true, Some(b)) = (g > 0, blur) {
            // Soft shadows: the blur seeds the set; the light pass builds on it.
            v.extend(b.steps(layout, 1 - p, p));
            v.push(Step::light(
                p,
                Some((1 - p, 1 - p)),
                false,
                false,
                r.clone(),
            ));
            v.push(Step::eye(r, Some(prefix_eye_reads(layout, p))));
            continue;
        }
        let copy = g > 0 && layout.seed_layer();
        if copy {
            seed_by_copies(&mut v, m, layout, 1 - p, p);
        }
        let seed_draw = g > 0 && !copy;
        v.push(Step::light(
            p,
            Some((1 - p, 1 - p)),
            !copy,
            seed_draw,
            r.clone(),
        ));
        v.push(Step::eye(r, Some(prefix_eye_reads(layout, p))));
    }
    v
}

/// prefix, one slice per layer, G groups in G + 1 render passes: group 0's light pass, then group
/// g's eye pass together with group g + 1's light pass into the other set (which group g's eye
/// pass does not read), then the last group's eye pass.
fn shared(n: u32, m: u32, layout: ShadowLayout, blur: Option<Blur>) -> Vec<Step> {
    let gs: Vec<_> = groups(n, m).collect();
    let mut v = vec![Step::light(0, Some((1, 1)), true, false, gs[0].clone())];
    for (g, eye) in gs.iter().enumerate() {
        let p = g % 2;
        match gs.get(g + 1) {
            Some(light) => {
                match blur {
                    Some(b) => v.extend(b.steps(layout, p, 1 - p)),
                    None => seed_by_copies(&mut v, m, layout, p, 1 - p),
                }
                // Both draws read set p alone.
                v.push(Step::Pass(Pass::EyeAndLight {
                    eye: eye.clone(),
                    eye_reads: Some((p, p)),
                    clear_eye: false,
                    light_into: 1 - p,
                    light_reads: Some((p, p)),
                    light: light.clone(),
                }));
            }
            None => v.push(Step::eye(eye.clone(), Some((p, p)))),
        }
    }
    v
}

/// paper: per group a fresh light pass into set 0, the eye pass reading it with the attenuation
/// so far (set 1 + g % 2), and the fold into the other attenuation set.
fn paper(n: u32, m: u32, blur: Option<Blur>) -> Vec<Step> {
    let mut v = Vec::new();
    let last = n.div_ceil(m) as usize - 1;
    for (g, r) in groups(n, m).enumerate() {
        let p = g % 2;
        let reads = Some((0, 1 + p));
        v.push(Step::light(0, None, true, false, r.clone()));
        v.push(Step::eye(r, reads));
        v.push(Step::Pass(Pass::Fold {
            into: 1 + (1 - p),
            reads,
            first: g == 0,
        }));
        // Soft shadows: the attenuation carried to the next group is blurred in place.
        if let (true, Some(b)) = (g < last, blur) {
            let att = 1 + (1 - p);
            v.extend(b.steps(ShadowLayout::Paper { channels: 1 }, att, att));
        }
    }
    v
}

/// The no-overhead floor: the same light and eye fragments as `prefix`, all slices in one light
/// pass and one eye pass (one pass without shadows). Its shadows are wrong; its time bounds what
/// saving passes can win.
pub fn floor_steps(n: u32, layout: Option<ShadowLayout>) -> Vec<Step> {
    match layout {
        None => vec![Step::eye(0..n, None)],
        Some(l) => vec![
            Step::light(0, Some((1, 1)), true, false, 0..n),
            Step::eye(0..n, Some(prefix_eye_reads(l, 0))),
        ],
    }
}
