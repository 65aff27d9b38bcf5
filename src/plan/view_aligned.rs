//! View-aligned 3D-texture slicing: every slice, perpendicular to the view, in one draw of one pass.

use super::steps::Step;

/// One eye pass over all `n` slices; no light.
pub fn steps(n: u32) -> Vec<Step> {
    vec![Step::eye(0..n, None)]
}
