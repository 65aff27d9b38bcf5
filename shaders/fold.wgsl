// paper variant, step 3 of Algorithm 2: fold this pass's light buffers into the attenuation
// buffer. Reads `prev` (attenuation so far) and `cur` (per-slice transmittances), writes the
// other half of the attenuation ping-pong.

@group(2) @binding(0) var cur: texture_2d_array<f32>;
@group(2) @binding(1) var prev: texture_2d_array<f32>;

// First pass: the light arrives unattenuated, so no clear pass is needed.
@fragment
fn fs_fold(@builtin(position) p: vec4<f32>) -> @location(0) vec4<f32> {
    let q = vec2<i32>(p.xy);
    var t = 1.0;
    // Channels a short last pass does not use were cleared to 1 and stay 1.
    for (var i = 0u; i < frame.group.x; i++) {
        t *= light_texel(cur, q, i);
    }
    return vec4<f32>(t, t, t, t);
}

@fragment
fn fs_fold_carry(@builtin(position) p: vec4<f32>) -> @location(0) vec4<f32> {
    let q = vec2<i32>(p.xy);
    var t = light_texel(prev, q, 0u);
    for (var i = 0u; i < frame.group.x; i++) {
        t *= light_texel(cur, q, i);
    }
    return vec4<f32>(t, t, t, t);
}
