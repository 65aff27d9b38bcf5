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

// Light transmittance from the light to the start of slice k's own light segment. The light
// buffers start from the light entering the volume: 1, or the incoming map (SEEDED), which the
// first slice then reads too.
fn transmittance(world: vec3<f32>, k: u32) -> f32 {
    let mode = MODE;
    if mode == MODE_LIGHT_VOLUME {
        // The kept light at the sample itself, interpolated between the grid's nodes.
        let t = (frame.light_from_world * vec4<f32>(world, 1.0)).xyz;
        return exp(-textureSampleLevel(light_volume, light_sampler, t, 0.0).r);
    }
    let uv = light_uv(world);
    if mode == MODE_HALF_ANGLE {
        // Slice 0 sees full light; the buffer is cleared by the first light pass, after it.
        if k == 0u && !SEEDED {
            return 1.0;
        }
        return light_channel(cur, uv, 0u);
    }
    let m = frame.group.x;
    let j = k % m;
    let first_pass = k < m;
    if mode == MODE_PREFIX {
        if k == 0u && !SEEDED {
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
    if !first_pass || SEEDED {
        g = light_gather(prev, uv, 0u);
    }
    for (var i = 0u; i < j; i++) {
        g *= light_gather(cur, uv, i);
    }
    return bilinear(g, uv, vec2<f32>(textureDimensions(cur)));
}

@fragment
fn fs_eye(f: SliceFragment) -> @location(0) vec4<f32> {
    // A slab's slices reach into its light margins; its eye samples stay in its own part.
    if outside(f.world.z, frame.clip_z.xy) || cut_away(f.world) {
        discard;
    }
    // The eye segment this sample stands for: d / |s.dir|, per pixel.
    let to_frag = f.world - frame.eye_pos.xyz;
    let dir = to_frag * inverseSqrt(dot(to_frag, to_frag));
    let to_eye = dot(to_frag, dir);
    let seg = frame.sweep.w / max(abs(dot(frame.sweep.xyz, dir)), 1e-4);
    var rgb: vec3<f32>;
    var sigma: f32;
    var alpha: f32;
    // Where the light is looked up: the slab's middle.
    var lit = f.world;
    if PREINTEGRATED {
        // The slab half a segment either side of the slice, cut at the box.
        let r = reach(f.world, dir, seg, to_eye);
        let back = r.x;
        let front = r.y;
        let len = back + front;
        // Two half-slabs through the slice's own sample: the value runs linearly within each,
        // which halves the step of the linear model (a quarter of the error of one slab between
        // the ends, half that of the point sample's midpoint rule on smooth data).
        let v = density(f.world);
        let near = slab(density(f.world - dir * front), v, front);
        let far = slab(v, density(f.world + dir * back), back);
        let a_near = 1.0 - exp(-near.a);
        let a_far = 1.0 - exp(-far.a);
        alpha = 1.0 - (1.0 - a_near) * (1.0 - a_far);
        if alpha <= 0.0 {
            discard;
        }
        // The near half in front of the far one, as the eye sees them.
        let c = near.rgb * a_near + (1.0 - a_near) * far.rgb * a_far;
        rgb = c / alpha;
        sigma = (near.a + far.a) / max(len, 1e-12);
    } else if LAYERS > 0u {
        // The scene's sum: the base and every layer, one emission and one extinction.
        let sum = scene_sum(f.world, transfer(density(f.world)));
        if sum.a <= 0.0 {
            discard;
        }
        rgb = sum.rgb;
        sigma = sum.a;
        let r = reach(f.world, dir, seg, to_eye);
        alpha = 1.0 - exp(-sigma * (r.x + r.y));
    } else {
        let tf = transfer(density(f.world));
        if tf.a <= 0.0 {
            discard;
        }
        rgb = tf.rgb;
        sigma = extinction(tf.a);
        let r = reach(f.world, dir, seg, to_eye);
        alpha = 1.0 - exp(-sigma * (r.x + r.y));
    }
    var t = 1.0;
    if SHADOWS {
        t = transmittance(lit, f.slice);
        if MIDPOINT {
            // Midpoint estimator: the light crosses the part of the sample's own light segment
            // toward the light (half of it, or to the box) before it reaches the sample.
            t *= exp(-sigma * light_reach(lit, frame.light_dir.w).x);
        }
    }
    return lit_sample(f.world, dir, vec3<f32>(rgb), vec2<f32>(sigma, alpha), t);
}

// An eye sample at p seen along dir, of colour rgb and (extinction, opacity) `sa`, reached by
// light t: its premultiplied colour and opacity under the received light (ambient, shadow and
// local shading; each layer's part by its own gradient). The slices' and the rays' eye alike.
fn lit_sample(p: vec3<f32>, dir: vec3<f32>, rgb: vec3<f32>, sa: vec2<f32>, t: f32) -> vec4<f32> {
    let sigma = sa.x;
    let alpha = sa.y;
    let a = frame.params.x;
    if SHADING && LAYERS > 0u {
        // Each part shades by its own gradient: sum_l (rgb_l L_l + Hs_l) sigma_l / sigma.
        return vec4<f32>(shaded_sum(p, dir, t, sigma) * alpha, alpha);
    }
    if SHADING {
        // Local shading: the received light's diffuse factor and the white highlight.
        let s = shade(p, dir);
        let light = a + (1.0 - a) * t * s.x;
        let highlight = (1.0 - a) * t * s.y;
        return vec4<f32>((rgb * light + vec3<f32>(highlight)) * alpha, alpha);
    }
    var light = 1.0;
    if SHADOWS {
        light = a + (1.0 - a) * t;
    }
    return vec4<f32>(rgb * (light * alpha), alpha);
}

// The cut volume's value at p: the normalised value inside the kept region, 0 outside.
fn kept_density(p: vec3<f32>) -> f32 {
    return select(0.0, density(p), kept(p));
}

// The cut volume's gradient at p (world units): central differences one voxel apart. The
// gradient texture holds them exactly where every sample lies a voxel inside the volume's
// centres and the kept region; nearer, the six samples, with what is cut away taken as 0.
fn gradient(p: vec3<f32>) -> vec3<f32> {
    let h = frame.voxel.xyz;
    if GRADIENT_TEXTURE {
        let inner = all(abs(p) <= 0.5 * frame.box_extent.xyz - 1.5 * h);
        var kept_all = true;
        if CROPPED || PLANES > 0u {
            kept_all = kept(p + vec3<f32>(h.x, 0.0, 0.0)) && kept(p - vec3<f32>(h.x, 0.0, 0.0))
                && kept(p + vec3<f32>(0.0, h.y, 0.0)) && kept(p - vec3<f32>(0.0, h.y, 0.0))
                && kept(p + vec3<f32>(0.0, 0.0, h.z)) && kept(p - vec3<f32>(0.0, 0.0, h.z));
        }
        if inner && kept_all {
            let t = p * frame.volume_scale.xyz + frame.volume_offset.xyz;
            return textureSampleLevel(gradient_tex, volume_sampler, t, 0.0).xyz / h;
        }
    }
    return vec3<f32>(
        kept_density(p + vec3<f32>(h.x, 0.0, 0.0)) - kept_density(p - vec3<f32>(h.x, 0.0, 0.0)),
        kept_density(p + vec3<f32>(0.0, h.y, 0.0)) - kept_density(p - vec3<f32>(0.0, h.y, 0.0)),
        kept_density(p + vec3<f32>(0.0, 0.0, h.z)) - kept_density(p - vec3<f32>(0.0, 0.0, h.z)),
    ) / (2.0 * h);
}

// The scene model's local shading at p seen along dir: the gradient by central differences one
// voxel apart (world units), its edge strength as the weight w = S min(1, q / q0), the normal out
// of dense matter; returns the diffuse factor (1 - w) + w kd max(0, n.l) and the highlight
// w ks max(0, n.hv)^shininess. Where the gradient vanishes (uniform matter) w is 0: unshaded.
fn shade(p: vec3<f32>, dir: vec3<f32>) -> vec2<f32> {
    return shade_by(gradient(p), frame.voxel.w, dir);
}

// The received light of one part of the sum: its colour under the diffuse factor and the white
// highlight of `s` (`shade`'s), with light t reaching it.
fn lit_by(rgb: vec3<f32>, s: vec2<f32>, t: f32) -> vec3<f32> {
    let a = frame.params.x;
    return rgb * (a + (1.0 - a) * t * s.x) + vec3<f32>((1.0 - a) * t * s.y);
}

// Layer k's shading field at world point p: a scalar layer's normalised value, a label layer's
// f a_l; 0 outside its box, and outside the kept region where the cut applies to it.
fn layer_value(k: u32, p: vec3<f32>) -> f32 {
    let info = layers.info[k];
    if info.z > 0.5 && !kept(p) {
        return 0.0;
    }
    let t = (layers.tex_from_world[k] * vec4<f32>(p, 1.0)).xyz;
    if !in_layer(t) {
        return 0.0;
    }
    let v = layer_texel(k, t);
    if ((LAYER_LABELS >> k) & 1u) != 0u {
        return v.a * info.x;
    }
    return v.r;
}

// Layer k's gradient at p (world units): central differences one of its voxels apart along its
// own axes, taken into world units by the chain rule (g = M^T dv/dt, M its world -> texture map).
fn layer_gradient(k: u32, p: vec3<f32>) -> vec3<f32> {
    let n = vec3<f32>(textureDimensions(layer_tex0));
    var dims = n;
    if k == 1u {
        dims = vec3<f32>(textureDimensions(layer_tex1));
    } else if k == 2u {
        dims = vec3<f32>(textureDimensions(layer_tex2));
    }
    var gt = vec3<f32>(0.0);
    for (var i = 0u; i < 3u; i++) {
        let a = layers.axes[3u * k + i].xyz;
        gt[i] = (layer_value(k, p + a) - layer_value(k, p - a)) * dims[i] * 0.5;
    }
    let m = layers.tex_from_world[k];
    return vec3<f32>(dot(m[0].xyz, gt), dot(m[1].xyz, gt), dot(m[2].xyz, gt));
}

// The scene model's shading of one gradient g (world units) whose edge strength is its change
// over `voxel` (the volume's least voxel side, or a layer's own): the diffuse factor and the
// highlight.
fn shade_by(g: vec3<f32>, voxel: f32, dir: vec3<f32>) -> vec2<f32> {
    let len = length(g);
    let w = frame.params.w * min(1.0, len * voxel / SHADE_Q0);
    if w <= 0.0 {
        return vec2<f32>(1.0, 0.0);
    }
    let n = -g / len;
    let l = frame.light_dir.xyz;
    let hv = normalize(l - dir);
    let diffuse = (1.0 - w) + w * SHADE_KD * max(0.0, dot(n, l));
    let highlight = w * SHADE_KS * pow(max(0.0, dot(n, hv)), SHADE_SHININESS);
    return vec2<f32>(diffuse, highlight);
}

// Adds layer k's shaded part (its colour under its own gradient's shading, weighted by its
// extinction) to `c`, where `inside` the kept region or the layer is uncut.
fn add_shaded(k: u32, p: vec3<f32>, dir: vec3<f32>, t: f32, inside: bool, c: ptr<function, vec3<f32>>) {
    let s = layer_sample(k, p);
    if s.a > 0.0 && (inside || layers.info[k].z < 0.5) {
        let g = layer_gradient(k, p);
        *c += lit_by(s.rgb, shade_by(g, layers.info[k].w, dir), t) * extinction(s.a);
    }
}

// With layers and local shading, the emitted colour per unit extinction: each part (the base
// and every layer) shaded by its own gradient, weighted by its extinction. Layers written out
// with constant indices, as in `scene_sum`.
fn shaded_sum(p: vec3<f32>, dir: vec3<f32>, t: f32, sigma: f32) -> vec3<f32> {
    var c = vec3<f32>(0.0);
    let base = transfer(density(p));
    // As `scene_sum`: outside the kept region only uncut layers are drawn.
    let inside = !UNCUT_LAYERS || kept(p);
    if base.a > 0.0 && inside {
        c += lit_by(base.rgb, shade(p, dir), t) * extinction(base.a);
    }
    if LAYERS > 0u {
        add_shaded(0u, p, dir, t, inside, &c);
    }
    if LAYERS > 1u {
        add_shaded(1u, p, dir, t, inside, &c);
    }
    if LAYERS > 2u {
        add_shaded(2u, p, dir, t, inside, &c);
    }
    return c / max(sigma, 1e-20);
}
