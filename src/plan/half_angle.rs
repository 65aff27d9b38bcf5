//! Half-angle slicing (Kniss 2002): per slice an eye pass reading the light buffer, then a light
//! pass adding the slice to it (2N passes); without shadows only the N eye passes.

use super::steps::{ShadowLayout, Step};
use super::Blur;

/// The passes for `n` slices, with the one light buffer of `layout` or without shadows; soft
/// shadows blur the buffer after every light pass but the last.
pub fn steps(n: u32, layout: Option<ShadowLayout>, blur: Option<Blur>) -> Vec<Step> {
    let mut v = Vec::new();
    for k in 0..n {
        match layout {
            None => v.push(Step::eye(k..k + 1, None)),
            Some(l) => {
                v.push(Step::eye(k..k + 1, Some((0, 0))));
                // Slice 0 sees full light (the shader knows), so the buffer's clear rides on
                // the first light pass instead of costing a pass of its own.
                v.push(Step::light(0, None, k == 0, false, k..k + 1));
                if let Some(b) = blur.filter(|_| k + 1 < n) {
                    v.extend(b.steps(l, 0, 0));
                }
            }
        }
    }
    v
}
