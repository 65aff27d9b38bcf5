//! View-aligned 3D-texture slicing: every slice, perpendicular to the view, in one draw of one pass.

use super::encoder::FrameEncoder;

pub fn encode(f: &mut FrameEncoder) {
    f.eye_pass(None, 0, f.stack.count);
}
