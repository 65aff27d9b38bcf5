//! Half-angle slicing (Kniss 2002): per slice an eye pass reading the light buffer, then a light
//! pass adding the slice to it (2N passes); without shadows only the N eye passes.

use super::encoder::FrameEncoder;
use crate::gpu::targets::ShadowTargets;

pub fn encode(f: &mut FrameEncoder, shadows: Option<&ShadowTargets>) {
    let n = f.stack.count;
    match shadows {
        None => {
            for k in 0..n {
                f.eye_pass(None, k, k + 1);
            }
        }
        Some(t) => {
            let light = &t.sets[0];
            for k in 0..n {
                // Slice 0 sees full light (the shader knows), so the buffer's clear rides on
                // the first light pass instead of costing a pass of its own.
                f.eye_pass(Some(&t.eye_groups[0]), k, k + 1);
                f.light_pass(light, &t.light_groups[0], k == 0, false, Some((k, k + 1)));
            }
        }
    }
}
