// Light pass: slices seen from the light, multiplied into the light buffers (blend: dst *= src).
// Every fragment writes 1 to the channels its slice does not touch, which leaves them unchanged.
// Rust appends the `LightOut` struct and the entry points for the pass's attachment count.

// prefix only: the previous pass's running products, to seed this pass's channels.
@group(2) @binding(0) var seed_src: texture_2d_array<f32>;

@vertex
fn vs_light(v: SliceVertex) -> SliceFragment {
    return slice_fragment(v, frame.light_from_world);
}

// What channel c receives from slice j of the pass, whose light-segment transmittance is tr.
fn channel_value(c: u32, j: u32, tr: f32) -> f32 {
    if MODE == MODE_PREFIX {
        return select(1.0, tr, c >= j);
    }
    return select(1.0, tr, c == j);
}

// The four channels of attachment a.
fn attachment_value(a: u32, j: u32, tr: f32) -> vec4<f32> {
    let cpa = CHANNELS;
    let base = a * cpa;
    if cpa == 1u {
        return vec4<f32>(channel_value(base, j, tr), 1.0, 1.0, 1.0);
    }
    return vec4<f32>(
        channel_value(base, j, tr),
        channel_value(base + 1u, j, tr),
        channel_value(base + 2u, j, tr),
        channel_value(base + 3u, j, tr),
    );
}

// Transmittance of one slice's light segment (1 where it is empty).
fn slice_transmittance(world: vec3<f32>) -> f32 {
    if PREINTEGRATED {
        // The light slab half a segment either side of the slice, cut at the box; light
        // travels along -l.
        let l = frame.light_dir.xyz;
        let seg = frame.light_dir.w;
        let r = light_reach(world, seg);
        let toward = r.x;
        let away = r.y;
        let v = density(world);
        let near = slab(density(world + l * toward), v, toward);
        let far = slab(v, density(world - l * away), away);
        return exp(-(near.a + far.a));
    }
    let tf = transfer(density(world));
    let r = light_reach(world, frame.light_dir.w);
    if LAYERS > 0u {
        return exp(-scene_sum(world, tf).a * (r.x + r.y));
    }
    return exp(-extinction(tf.a) * (r.x + r.y));
}

// The light after every slice of the previous pass, at this texel.
fn seed_value(p: vec4<f32>) -> f32 {
    return light_texel(seed_src, vec2<i32>(p.xy), frame.group.x - 1u);
}

// Soft shadows: the blur's column buffer (`shaders/blur.wgsl`), which the blurred seed writes
// back into a light set.
@group(2) @binding(2) var<storage, read> blurred_light: array<f32>;

// The blurred light at texel p (the column buffer is column-major).
fn blurred_at(p: vec2<i32>) -> f32 {
    return blurred_light[u32(p.x) * frame.blur_line.w + u32(p.y)];
}
