// Early ray termination: marks the pixels whose accumulated opacity reached TERMINATE_ALPHA (Rust
// prepends it) by writing 0 into the termination mask, a depth attachment the eye passes test, so
// an opaque pixel is not shaded again. Reads the eye buffer through the display bind group.

@group(0) @binding(0) var eye_buffer: texture_2d<f32>;

@vertex
fn vs_mask(@builtin(vertex_index) i: u32) -> @builtin(position) vec4<f32> {
    let x = f32((i << 1u) & 2u) * 2.0 - 1.0;
    let y = f32(i & 2u) * 2.0 - 1.0;
    // Depth 0: no slice fragment (depth > 0) passes the eye passes' test against it.
    return vec4<f32>(x, y, 0.0, 1.0);
}

@fragment
fn fs_mask(@builtin(position) p: vec4<f32>) {
    if textureLoad(eye_buffer, vec2<i32>(p.xy), 0).a < TERMINATE_ALPHA {
        discard;
    }
}
