// The 2D slice views: one plane of the volume texture (the one the 3D views draw), in grey
// through a window. The plane is given in texture coordinates, t = origin + u across + v down
// for u, v in 0..1 over the picture, so the view's layout (axes swapped, mirrored) is data.
// The layers over the base (issue 30) are drawn over the grey, each through its own plane: a
// label layer as filled regions with outlines, a scalar layer as a colour wash with, for a
// dose, isodose lines. Rust prepends fullscreen.wgsl.

struct SliceView {
    origin: vec4<f32>,
    across: vec4<f32>,
    down: vec4<f32>,
    // grey = value * window.x + window.y, clamped to 0..1.
    window: vec4<f32>,
};

// Mirrors `render::slice_layers::SliceLayerUniforms`: layer k's plane in its own texture
// coordinates and how it is drawn.
struct SliceLayers {
    origin: array<vec4<f32>, 3>,
    across: array<vec4<f32>, 3>,
    down: array<vec4<f32>, 3>,
    // x: 1 for a label layer, y: its opacity (0: not drawn), z: its isodose levels.
    info: array<vec4<f32>, 3>,
    // Isodose levels (normalised values), two vec4s a layer.
    levels: array<vec4<f32>, 6>,
    iso_colours: array<vec4<f32>, 5>,
    // x: the layers (0: the grey alone), yz: the picture's size in pixels, w: a TF row's last
    // index.
    params: vec4<f32>,
};

@group(0) @binding(0) var<uniform> view: SliceView;
@group(0) @binding(1) var<uniform> slice_layers: SliceLayers;
// Labels are never interpolated: a region's colour is its voxel's, its edge a voxel's face.
@group(0) @binding(2) var nearest_sampler: sampler;
// Group 1 is the volume bind group of the slice passes; the volume, its sampler and the
// layers' textures and TF rows are read.
@group(1) @binding(0) var volume: texture_3d<f32>;
@group(1) @binding(1) var volume_sampler: sampler;
@group(1) @binding(6) var layer_tex0: texture_3d<f32>;
@group(1) @binding(7) var layer_tex1: texture_3d<f32>;
@group(1) @binding(8) var layer_tex2: texture_3d<f32>;
@group(1) @binding(9) var layer_tf: texture_2d<f32>;

// How much of a label's colour fills its region, and of a scalar layer's its wash: the grey
// beneath stays readable.
const FILL: f32 = 0.4;

@fragment
fn fs_slice(v: FullscreenUv) -> @location(0) vec4<f32> {
    let t = view.origin.xyz + v.uv.x * view.across.xyz + v.uv.y * view.down.xyz;
    let value = textureSampleLevel(volume, volume_sampler, t, 0.0).r;
    let g = clamp(value * view.window.x + view.window.y, 0.0, 1.0);
    var c = vec3<f32>(g, g, g);
    let n = u32(slice_layers.params.x);
    for (var k = 0u; k < n; k++) {
        c = over_layer(k, v.uv, c);
    }
    return vec4<f32>(c, 1.0);
}

// Layer k's pre-classified label texel (alpha-weighted colour, alpha) at t, the nearest voxel.
fn label_texel(k: u32, t: vec3<f32>) -> vec4<f32> {
    switch k {
        case 0u: { return textureSampleLevel(layer_tex0, nearest_sampler, t, 0.0); }
        case 1u: { return textureSampleLevel(layer_tex1, nearest_sampler, t, 0.0); }
        default: { return textureSampleLevel(layer_tex2, nearest_sampler, t, 0.0); }
    }
}

// Layer k's normalised value at t, filtered as the 3D views sample it.
fn scalar_value(k: u32, t: vec3<f32>) -> f32 {
    switch k {
        case 0u: { return textureSampleLevel(layer_tex0, volume_sampler, t, 0.0).r; }
        case 1u: { return textureSampleLevel(layer_tex1, volume_sampler, t, 0.0).r; }
        default: { return textureSampleLevel(layer_tex2, volume_sampler, t, 0.0).r; }
    }
}

// Layer k's TF at value x (its row of the layers' table, as the 3D views read it).
fn layer_transfer(k: u32, x: f32) -> vec4<f32> {
    let last = slice_layers.params.w;
    let f = clamp(x, 0.0, 1.0) * last;
    let i = u32(floor(f));
    let j = min(i + 1u, u32(last));
    let a = textureLoad(layer_tf, vec2<u32>(i, k), 0);
    return mix(a, textureLoad(layer_tf, vec2<u32>(j, k), 0), f - f32(i));
}

fn in_box(t: vec3<f32>) -> bool {
    return all(t >= vec3<f32>(0.0)) && all(t <= vec3<f32>(1.0));
}

// Colour c with layer k drawn over it at picture point uv; outside its box nothing of it.
fn over_layer(k: u32, uv: vec2<f32>, c: vec3<f32>) -> vec3<f32> {
    let info = slice_layers.info[k];
    if info.y <= 0.0 {
        return c;
    }
    let across = slice_layers.across[k].xyz;
    let down = slice_layers.down[k].xyz;
    let t = slice_layers.origin[k].xyz + uv.x * across + uv.y * down;
    if !in_box(t) {
        return c;
    }
    // One picture pixel across and down, in the layer's texture coordinates.
    let da = across / slice_layers.params.y;
    let dd = down / slice_layers.params.z;
    if info.x > 0.5 {
        return over_labels(k, t, da, dd, c, info.y);
    }
    return over_scalar(k, t, da, dd, c, info);
}

// A label's region at FILL over the grey; opaque where a neighbouring pixel's label differs
// (the region's outline, one pixel inside it).
fn over_labels(k: u32, t: vec3<f32>, da: vec3<f32>, dd: vec3<f32>, c: vec3<f32>, f: f32) -> vec3<f32> {
    let s = label_texel(k, t);
    if s.a <= 0.0 {
        return c;
    }
    let rgb = s.rgb / s.a;
    var edge = false;
    for (var i = 0u; i < 4u; i++) {
        let sign = select(-1.0, 1.0, (i & 1u) == 0u);
        let step = select(dd, da, i < 2u) * sign;
        let q = label_texel(k, t + step);
        // Beyond the box is not another label: no outline along the box's faces.
        if in_box(t + step) && any(abs(q - s) > vec4<f32>(0.5 / 255.0)) {
            edge = true;
        }
    }
    return mix(c, rgb, select(FILL, 1.0, edge) * f);
}

// The value's TF colour as a wash where its alpha > 0, and each isodose line where the value
// crosses its level between this pixel and the next across or down (a line a pixel thin).
fn over_scalar(k: u32, t: vec3<f32>, da: vec3<f32>, dd: vec3<f32>, c: vec3<f32>, info: vec4<f32>) -> vec3<f32> {
    let x = scalar_value(k, t);
    let tf = layer_transfer(k, x);
    var out = c;
    if tf.a > 0.0 {
        out = mix(c, tf.rgb, FILL * info.y);
    }
    let levels = u32(info.z);
    if levels == 0u {
        return out;
    }
    let xa = scalar_value(k, t + da);
    let xd = scalar_value(k, t + dd);
    for (var i = 0u; i < levels; i++) {
        let l = slice_layers.levels[2u * k + i / 4u][i % 4u];
        if crosses(x, xa, l) || crosses(x, xd, l) {
            out = mix(out, slice_layers.iso_colours[i].rgb, info.y);
        }
    }
    return out;
}

fn crosses(a: f32, b: f32, l: f32) -> bool {
    return min(a, b) <= l && l < max(a, b);
}
