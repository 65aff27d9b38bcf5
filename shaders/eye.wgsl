// Eye pass: slices seen from the camera, shaded with the light that reaches them, composited
// into the eye buffer (front-to-back or back-to-front, chosen by the pipeline's blend state).

// The light buffers this pass reads. half-angle: `cur` is the one light buffer. prefix: `cur`
// holds this pass's running products, `prev` the previous pass's. paper: `cur` holds this pass's
// per-slice transmittances, `prev` the attenuation of all earlier passes.
@group(2) @binding(0) var cur: texture_2d_array<f32>;
@group(2) @binding(1) var prev: texture_2d_array<f32>;

@vertex
fn vs_eye(v: SliceVertex) -> SliceFragment {
    return slice_fragment(v, frame.clip_from_world);
}

// Light transmittance from the light to the start of slice k's own light segment.
fn transmittance(world: vec3<f32>, k: u32) -> f32 {
    let uv = light_uv(world);
    let mode = MODE;
    if mode == MODE_HALF_ANGLE {
        // Slice 0 sees full light; the buffer is cleared by the first light pass, after it.
        if k == 0u {
            return 1.0;
        }
        return light_channel(cur, uv, 0u);
    }
    let m = frame.group.x;
    let j = k % m;
    let first_pass = k < m;
    if mode == MODE_PREFIX {
        if k == 0u {
            return 1.0;
        }
        // One slice per layer: layer c holds the light reaching slice c of the pass.
        if SEED_LAYER {
            return light_channel(cur, uv, j);
        }
        // Packed: channel c holds the light after slices 0..=c of its pass.
        if j > 0u {
            return light_channel(cur, uv, j - 1u);
        }
        return light_channel(prev, uv, m - 1u);
    }
    // paper: the attenuation of earlier passes times the earlier slices of this pass. The
    // product is formed per texel and filtered once, as half-angle filters its one buffer:
    // filtering each factor first would blur shadow edges differently.
    var g = vec4<f32>(1.0);
    if !first_pass {
        g = light_gather(prev, uv, 0u);
    }
    for (var i = 0u; i < j; i++) {
        g *= light_gather(cur, uv, i);
    }
    return bilinear(g, uv, vec2<f32>(textureDimensions(cur)));
}

@fragment
fn fs_eye(f: SliceFragment) -> @location(0) vec4<f32> {
    let tf = transfer(density(f.world));
    if tf.a <= 0.0 {
        discard;
    }
    let sigma = extinction(tf.a);
    // The eye segment this sample stands for: d / |s.dir|, per pixel.
    let dir = normalize(f.world - frame.eye_pos.xyz);
    let seg = frame.sweep.w / max(abs(dot(frame.sweep.xyz, dir)), 1e-4);
    let alpha = 1.0 - exp(-sigma * seg);
    var light = 1.0;
    if SHADOWS {
        var t = transmittance(f.world, f.slice);
        if MIDPOINT {
            // Midpoint estimator: the sample sits half way through its own light segment.
            t *= exp(-0.5 * sigma * frame.light_dir.w);
        }
        let a = frame.params.x;
        light = a + (1.0 - a) * t;
    }
    return vec4<f32>(tf.rgb * (light * alpha), alpha);
}
