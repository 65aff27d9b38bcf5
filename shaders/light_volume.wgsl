// The light-volume method's build (scene model, "How a light-volume method discretises it"):
// one invocation a column of the grid across the light, marching along it from the grid's face
// toward the light (where the light is 1) and storing the transmittance Tl at every node. Each
// step between two nodes integrates the extinction by its midpoint samples, over the part of the
// step inside the kept region K for the base and the cut layers (cut exactly, as the model
// says), over the whole step for an uncut layer. The camera is no input.
// Rust prepends common.wgsl and LIGHT_VOLUME_GROUP (the workgroup's side).

// Mirrors `gpu::light_volume::LightGridUniforms`.
struct LightGrid {
    // Texel index (i, j, k) -> world.
    world_from_texel: mat4x4<f32>,
    // xyz: texels per axis (two across the light, one along it).
    dims: vec4<u32>,
    // x: world length between nodes, y: march steps per node.
    step: vec4<f32>,
};

@group(2) @binding(0) var light_out: texture_storage_3d<r32float, write>;
@group(2) @binding(1) var<uniform> grid: LightGrid;

// Where the segment p + s d, s in [0, len], lies in the kept region K (the crop box, or the
// volume's box without one, and the planes): [s0, s1], empty where s0 >= s1.
fn kept_interval(p: vec3<f32>, d: vec3<f32>, len: f32) -> vec2<f32> {
    var centre = vec3<f32>(0.0);
    var half = 0.5 * frame.box_extent.xyz;
    if CROPPED {
        centre = frame.crop_center.xyz;
        half = frame.crop_half.xyz;
    }
    let inv = 1.0 / select(d, vec3<f32>(1e-20), abs(d) < vec3<f32>(1e-20));
    let a = (centre - half - p) * inv;
    let b = (centre + half - p) * inv;
    var s = vec2<f32>(max(0.0, max(max(min(a.x, b.x), min(a.y, b.y)), min(a.z, b.z))),
                      min(len, min(min(max(a.x, b.x), max(a.y, b.y)), max(a.z, b.z))));
    for (var i = 0u; i < PLANES; i++) {
        let n = frame.planes[i];
        // Kept where dot(n, p + s d) >= n.w.
        let nd = dot(n.xyz, d);
        let h = dot(n.xyz, p) - n.w;
        if abs(nd) < 1e-20 {
            if h < 0.0 {
                s = vec2<f32>(1.0, 0.0);
            }
        } else if nd > 0.0 {
            s.x = max(s.x, -h / nd);
        } else {
            s.y = min(s.y, -h / nd);
        }
    }
    return s;
}

// Layer k's extinction at p where `cut` says which layers count (those the cut applies to, or
// the uncut ones).
fn layer_sigma(k: u32, p: vec3<f32>, cut: bool) -> f32 {
    if (layers.info[k].z > 0.5) != cut {
        return 0.0;
    }
    let s = layer_sample(k, p);
    return select(0.0, extinction(s.a), s.a > 0.0);
}

// The extinction of what the cut keeps at p (inside K): the base and the cut layers.
fn kept_sigma(p: vec3<f32>) -> f32 {
    let tf = transfer(density(p));
    var sigma = select(0.0, extinction(tf.a), tf.a > 0.0);
    if LAYERS > 0u {
        sigma += layer_sigma(0u, p, true);
    }
    if LAYERS > 1u {
        sigma += layer_sigma(1u, p, true);
    }
    if LAYERS > 2u {
        sigma += layer_sigma(2u, p, true);
    }
    return sigma;
}

// The extinction of the uncut layers at p (wherever they lie).
fn uncut_sigma(p: vec3<f32>) -> f32 {
    var sigma = 0.0;
    if LAYERS > 0u {
        sigma += layer_sigma(0u, p, false);
    }
    if LAYERS > 1u {
        sigma += layer_sigma(1u, p, false);
    }
    if LAYERS > 2u {
        sigma += layer_sigma(2u, p, false);
    }
    return sigma;
}

// The optical depth of the step from p along d, len long: midpoint samples of equal parts.
fn step_depth(p: vec3<f32>, d: vec3<f32>, len: f32) -> f32 {
    let n = u32(grid.step.y);
    var depth = 0.0;
    let s = kept_interval(p, d, len);
    if s.y > s.x {
        let h = (s.y - s.x) / f32(n);
        for (var i = 0u; i < n; i++) {
            depth += kept_sigma(p + d * (s.x + (f32(i) + 0.5) * h)) * h;
        }
    }
    if UNCUT_LAYERS {
        let h = len / f32(n);
        for (var i = 0u; i < n; i++) {
            depth += uncut_sigma(p + d * ((f32(i) + 0.5) * h)) * h;
        }
    }
    return depth;
}

@compute @workgroup_size(LIGHT_VOLUME_GROUP, LIGHT_VOLUME_GROUP, 1)
fn build(@builtin(global_invocation_id) id: vec3<u32>) {
    if id.x >= grid.dims.x || id.y >= grid.dims.y {
        return;
    }
    let m = grid.world_from_texel;
    let d = normalize(m[2].xyz);
    let len = grid.step.x;
    let p0 = (m * vec4<f32>(f32(id.x), f32(id.y), 0.0, 1.0)).xyz;
    var depth = 0.0;
    textureStore(light_out, vec3<u32>(id.x, id.y, 0u), vec4<f32>(0.0));
    for (var k = 1u; k < grid.dims.z; k++) {
        // Each step from its own node (no drift from summing steps in f32).
        depth += step_depth(p0 + d * (f32(k - 1u) * len), d, len);
        textureStore(light_out, vec3<u32>(id.x, id.y, k), vec4<f32>(depth));
    }
}
