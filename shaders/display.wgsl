// Resolves the float eye buffer to a displayable unorm image: pixel = C + (1 - A) * background.
// Stands alone (no common.wgsl): it needs none of the volume bindings.

// Mirrors `gpu::uniforms::DisplayUniforms`.
struct Display {
    background: vec4<f32>,
};

@group(0) @binding(0) var eye_buffer: texture_2d<f32>;
@group(0) @binding(1) var<uniform> display: Display;

@vertex
fn vs_display(@builtin(vertex_index) i: u32) -> @builtin(position) vec4<f32> {
    let x = f32((i << 1u) & 2u) * 2.0 - 1.0;
    let y = f32(i & 2u) * 2.0 - 1.0;
    return vec4<f32>(x, y, 0.0, 1.0);
}

@fragment
fn fs_display(@builtin(position) p: vec4<f32>) -> @location(0) vec4<f32> {
    let c = textureLoad(eye_buffer, vec2<i32>(p.xy), 0);
    return vec4<f32>(c.rgb + (1.0 - c.a) * display.background.rgb, 1.0);
}
