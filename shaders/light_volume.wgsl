// The light-volume method's build (scene model, "How a light-volume method discretises it"):
// one invocation a column of the grid across the light, marching along it from the grid's face
// toward the light (where the light is 1) and storing the transmittance Tl at every node. Each
// step between two nodes integrates the extinction by its midpoint samples, over the part of the
// step inside the kept region K for the base and the cut layers (cut exactly, as the model
// says), over the whole step for an uncut layer. The camera is no input.
// Rust prepends common.wgsl, LIGHT_VOLUME_GROUP (the hard build's workgroup side) and
// LIGHT_VOLUME_LINES (the soft build's lines a workgroup).

// Mirrors `gpu::light_volume::LightGridUniforms`.
struct LightGrid {
    // Texel index (i, j, k) -> world.
    world_from_texel: mat4x4<f32>,
    // xyz: texels per axis (two across the light, one along it).
    dims: vec4<u32>,
    // x: world length between nodes, y: march steps per node.
    step: vec4<f32>,
    // Soft shadows: a narrow half's three-tap weight a (x rows, y columns), a wide half's
    // recursive filter (B, a1, a2, a3; B = 0: narrow), and xy the positions past a line's end
    // a wide filter runs on, z and w the rows' and the columns' line strides.
    blur: vec4<f32>,
    iir: array<vec4<f32>, 2>,
    pad: vec4<u32>,
};

@group(2) @binding(0) var light_out: texture_storage_3d<r32float, write>;
@group(2) @binding(1) var<uniform> grid: LightGrid;

// Layer k's extinction at p where `cut` says which layers count (those the cut applies to, or
// the uncut ones, where a layer is left uncut).
fn layer_sigma(k: u32, p: vec3<f32>, cut: bool) -> f32 {
    // Only where a layer is left uncut under a cut (UNCUT_LAYERS) do the two kinds part: with
    // no cut a layer marked uncut counts inside K, the whole box, as every other.
    if UNCUT_LAYERS && (layers.info[k].z > 0.5) != cut {
        return 0.0;
    }
    let s = layer_sample(k, p);
    return select(0.0, extinction(s.a), s.a > 0.0);
}

// The extinction at p of the layers the cut applies to (`cut`), or of those left uncut; each
// written out with its constant index, as `scene_sum`'s.
fn layers_sigma(p: vec3<f32>, cut: bool) -> f32 {
    var sigma = 0.0;
    if LAYERS > 0u {
        sigma += layer_sigma(0u, p, cut);
    }
    if LAYERS > 1u {
        sigma += layer_sigma(1u, p, cut);
    }
    if LAYERS > 2u {
        sigma += layer_sigma(2u, p, cut);
    }
    return sigma;
}

// The extinction of what the cut keeps at p (inside K): the base and the cut layers.
fn kept_sigma(p: vec3<f32>) -> f32 {
    let tf = transfer(density(p));
    return select(0.0, extinction(tf.a), tf.a > 0.0) + layers_sigma(p, true);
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
            depth += layers_sigma(p + d * ((f32(i) + 0.5) * h), false) * h;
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

// Soft shadows (the scene model's I): the light marched a step at a time across the whole grid,
// each step its blur across the light at one depth (a Gaussian of variance R^2 times the step,
// along the grid's rows and then its columns) and then its attenuation, as the model's split
// of dI/du = -sigma I + (R^2 / 2) laplacian_across(I). A dispatch per half (`soft_rows`,
// `soft_cols`) a step, the step's index at its dynamic offset; the light at the current depth
// lives in `state`, each half's lines in `rows` and `cols` (a line `pad` longer: past the grid
// the light is 1, the model's I far from the box). Gaussians as soft shadows' blur runs them:
// three taps (a, 1 - 2a, a) where narrow, else Young and van Vliet's recursive filter.

// Mirrors `gpu::light_volume::StepIndex`.
struct StepIndex {
    k: vec4<u32>,
};

@group(2) @binding(2) var<uniform> step_at: StepIndex;
@group(2) @binding(3) var<storage, read_write> state: array<f32>;
@group(2) @binding(4) var<storage, read_write> rows: array<f32>;
@group(2) @binding(5) var<storage, read_write> cols: array<f32>;

// What line `line` of half `axis` takes at position i (1 past the grid's edges).
fn soft_in(axis: u32, line: u32, i: i32) -> f32 {
    let n = i32(grid.dims[axis]);
    if i < 0 || i >= n {
        return 1.0;
    }
    if axis == 0u {
        return state[u32(i) + grid.dims.x * line];
    }
    return rows[line + u32(i) * grid.pad.z];
}

// Where position i of line `line` of half `axis` is kept.
fn soft_at(axis: u32, line: u32, i: i32) -> u32 {
    return select(line * grid.pad.z, line * grid.pad.w, axis == 1u) + u32(i);
}

fn soft_put(axis: u32, at: u32, v: f32) {
    if axis == 0u {
        rows[at] = v;
    } else {
        cols[at] = v;
    }
}

fn soft_get(axis: u32, at: u32) -> f32 {
    return select(rows[at], cols[at], axis == 1u);
}

// One line of one half's Gaussian.
fn soft_line(axis: u32, line: u32) {
    let n = i32(grid.dims[axis]);
    let iir = grid.iir[axis];
    if iir.x <= 0.0 {
        let a = grid.blur[axis];
        var before = soft_in(axis, line, -1);
        var here = soft_in(axis, line, 0);
        for (var i = 0; i < n; i++) {
            let after = soft_in(axis, line, i + 1);
            soft_put(axis, soft_at(axis, line, i), a * (before + after) + (1.0 - 2.0 * a) * here);
            before = here;
            here = after;
        }
        return;
    }
    let pad = i32(grid.pad[axis]);
    var w1 = 1.0;
    var w2 = 1.0;
    var w3 = 1.0;
    for (var i = 0; i < n + pad; i++) {
        let w = iir.x * soft_in(axis, line, i) + iir.y * w1 + iir.z * w2 + iir.w * w3;
        soft_put(axis, soft_at(axis, line, i), w);
        w3 = w2;
        w2 = w1;
        w1 = w;
    }
    var y1 = 1.0;
    var y2 = 1.0;
    var y3 = 1.0;
    for (var i = n + pad - 1; i >= 0; i--) {
        let at = soft_at(axis, line, i);
        let y = iir.x * soft_get(axis, at) + iir.y * y1 + iir.z * y2 + iir.w * y3;
        soft_put(axis, at, y);
        y3 = y2;
        y2 = y1;
        y1 = y;
    }
}

// Node 0: full light.
@compute @workgroup_size(LIGHT_VOLUME_LINES)
fn soft_start(@builtin(global_invocation_id) id: vec3<u32>) {
    let nu = grid.dims.x;
    if id.x >= nu * grid.dims.y {
        return;
    }
    state[id.x] = 1.0;
    textureStore(light_out, vec3<u32>(id.x % nu, id.x / nu, 0u), vec4<f32>(0.0));
}

// Step k's blur along the rows (a row of the grid an invocation).
@compute @workgroup_size(LIGHT_VOLUME_LINES)
fn soft_rows(@builtin(global_invocation_id) id: vec3<u32>) {
    if id.x < grid.dims.y {
        soft_line(0u, id.x);
    }
}

// Step k's blur along the columns (a column an invocation), then its attenuation: the light at
// node k, kept in `state` for the next step and stored as its optical depth.
@compute @workgroup_size(LIGHT_VOLUME_LINES)
fn soft_cols(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    if i >= grid.dims.x {
        return;
    }
    soft_line(1u, i);
    let k = step_at.k.x;
    let m = grid.world_from_texel;
    let d = normalize(m[2].xyz);
    let len = grid.step.x;
    for (var j = 0u; j < grid.dims.y; j++) {
        let p = (m * vec4<f32>(f32(i), f32(j), f32(k - 1u), 1.0)).xyz;
        let light = max(cols[soft_at(1u, i, i32(j))], 0.0) * exp(-step_depth(p, d, len));
        state[i + grid.dims.x * j] = light;
        textureStore(light_out, vec3<u32>(i, j, k), vec4<f32>(-log(max(light, 1e-30))));
    }
}
