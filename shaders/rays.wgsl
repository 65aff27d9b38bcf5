// The light volume's ray-cast eye (scene model, "How a light-volume method discretises it"): a
// ray a pixel from the eye, its part inside the box every sample lies in (`frame.ray_lo`,
// `ray_hi`: what is visible) and the kept region (cut exactly; with a layer left uncut the whole
// box, the cut then each sample's own test) split into equal segments about the slices' spacing
// long (`frame.sweep.w`: N samples across the box are N view-aligned slices' work), a sample at
// each centre with its own opacity, lit as the slices' samples are (`lit_sample`), composited
// front to back until opaque, stepping over the bricks nothing in which shows. Rust prepends
// fullscreen.wgsl (its triangle over the eye buffer), common.wgsl, eye.wgsl, TERMINATE_ALPHA and
// BRICK.

// Where the ray o + t d (d a unit vector) lies in the box [lo, hi] ahead of o: (t0, t1), empty
// where t1 <= t0.
fn box_span(o: vec3<f32>, d: vec3<f32>, lo: vec3<f32>, hi: vec3<f32>) -> vec2<f32> {
    let inv = 1.0 / select(d, vec3<f32>(1e-20), abs(d) < vec3<f32>(1e-20));
    let a = (lo - o) * inv;
    let b = (hi - o) * inv;
    let n = min(a, b);
    let f = max(a, b);
    return vec2<f32>(max(max(n.x, max(n.y, n.z)), 0.0), min(f.x, min(f.y, f.z)));
}

@fragment
fn fs_rays(f: FullscreenUv) -> @location(0) vec4<f32> {
    // The pixel's NDC position (uv runs 0..1 down the eye buffer).
    let ndc = vec2<f32>(f.uv.x * 2.0 - 1.0, 1.0 - f.uv.y * 2.0);
    let near = frame.world_from_clip * vec4<f32>(ndc, 0.0, 1.0);
    let far = frame.world_from_clip * vec4<f32>(ndc, 1.0, 1.0);
    let o = frame.eye_pos.xyz;
    let d = normalize(far.xyz / far.w - near.xyz / near.w);
    var span = box_span(o, d, frame.ray_lo.xyz, frame.ray_hi.xyz);
    if !UNCUT_LAYERS && span.y > span.x {
        let k = kept_interval(o + d * span.x, d, span.y - span.x);
        span = vec2<f32>(span.x + k.x, span.x + k.y);
    }
    if span.y <= span.x {
        return vec4<f32>(0.0);
    }
    let n = max(1u, u32(ceil((span.y - span.x) / frame.sweep.w)));
    let len = (span.y - span.x) / f32(n);
    var c = vec4<f32>(0.0);
    // Empty-space skipping: a sample in a brick nothing in which can show steps to the first
    // sample past it (the samples stay where they were: the same picture, fewer of them read).
    let vdims = vec3<f32>(textureDimensions(volume_tex));
    let bdims = vec3<i32>(textureDimensions(visible_bricks));
    let brick = f32(BRICK) / vdims;
    var i = 0u;
    loop {
        if i >= n {
            break;
        }
        let p = o + d * (span.x + (f32(i) + 0.5) * len);
        let tex = p * frame.volume_scale.xyz + frame.volume_offset.xyz;
        let b = clamp(vec3<i32>(floor(tex / brick)), vec3<i32>(0), bdims - 1);
        if textureLoad(visible_bricks, b, 0).r < 0.5 {
            let lo = (vec3<f32>(b) * brick - frame.volume_offset.xyz) / frame.volume_scale.xyz;
            let hi = (vec3<f32>(b + 1) * brick - frame.volume_offset.xyz) / frame.volume_scale.xyz;
            let exit = box_span(o, d, lo, hi).y;
            i = max(i + 1u, u32(max(ceil((exit - span.x) / len - 0.5), 0.0)));
            continue;
        }
        i += 1u;
        let tf = transfer(density(p));
        var m = vec4<f32>(tf.rgb, select(0.0, extinction(tf.a), tf.a > 0.0));
        if LAYERS > 0u {
            m = scene_sum(p, tf);
        }
        if m.a > 0.0 {
            let alpha = 1.0 - exp(-m.a * len);
            var t = 1.0;
            if SHADOWS {
                t = transmittance(p, 0u);
            }
            c += (1.0 - c.a) * lit_sample(p, d, m.rgb, vec2<f32>(m.a, alpha), t);
            if c.a >= TERMINATE_ALPHA {
                break;
            }
        }
    }
    return c;
}
