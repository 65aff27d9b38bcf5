// Shared by every mspp shader: the per-frame uniforms, the volume and TF lookups, the scene model's
// extinction, and the light-buffer layout. Rust prepends this file to each of the others, after the
// constants it shares with the Rust side (ALPHA_MAX, the shading constants SHADE_*, the light
// layouts MODE_*), generated from their one definition.

// Mirrors `gpu::uniforms::FrameUniforms`.
struct Frame {
    clip_from_world: mat4x4<f32>,
    // World -> the light buffers' projection; for the light-volume method, world -> its
    // light's texture coordinates.
    light_from_world: mat4x4<f32>,
    // xyz: eye position in world space.
    eye_pos: vec4<f32>,
    // xyz: the box extent e (the volume fills [-e/2, e/2]).
    box_extent: vec4<f32>,
    // xyz: unit direction the slices advance along; w: slice spacing d.
    sweep: vec4<f32>,
    // xyz: unit vector toward the light; w: light segment d / |s.l|.
    light_dir: vec4<f32>,
    // x: ambient a, y: 1 / dref, z: TF table entries - 1, w: the shading amount S.
    params: vec4<f32>,
    // Volume texture coordinates of a world point: world * volume_scale + volume_offset (xyz).
    // The whole volume's texture: 1 / e and 0.5; a slab's maps the whole box onto its layers.
    volume_scale: vec4<f32>,
    volume_offset: vec4<f32>,
    // World z a slab's eye samples (xy) and light samples (zw) keep, [lo, hi): its own part,
    // and that with the light margins beside it (`volume::slab`). Unbounded for a whole volume.
    clip_z: vec4<f32>,
    // x: slices per pass m; y: the light channel soft shadows blur; zw: unused.
    group: vec4<u32>,
    // xy: light-buffer texels in use (from the origin), zw: the light textures' size. They differ
    // when the light buffers share a render pass with the larger eye buffer.
    light_rect: vec4<f32>,
    // Along the light vector l from a world point p, the crop box's faces lie
    // light_faces - p * light_inv ahead and light_behind + p * light_inv behind, per axis (xyz;
    // `light_reach`). Without a crop both are the volume box's (e/2) / |l|.
    light_faces: vec4<f32>,
    light_behind: vec4<f32>,
    light_inv: vec4<f32>,
    // The crop box (the kept region's box, `cut::Region`): centre and half size, xyz.
    crop_center: vec4<f32>,
    crop_half: vec4<f32>,
    // The clip half-spaces dot(n, p) >= d: xyz the unit world normal, w d. The first PLANES.
    planes: array<vec4<f32>, MAX_PLANES>,
    // 1 / dot(n, l) per plane, four a row (0: the light runs along the plane).
    plane_light: array<vec4<f32>, 2>,
    // xyz: a voxel's size along each axis in world units (the gradient's step), w: the least.
    voxel: vec4<f32>,
    // Soft shadows' blur (`render::frame::SoftBlur`): a narrow axis's sampled Gaussian, xy its
    // parameter along the light buffer's x and y (texels), zw its radius; a wide axis's
    // recursive filter (B, a1, a2, a3; B = 0: narrow) per axis; xy: positions past the end a
    // wide filter runs on, z and w: the row and column buffers' strides.
    blur: vec4<f32>,
    blur_iir: array<vec4<f32>, 2>,
    blur_line: vec4<u32>,
    // The light volume's rays (`rays.wgsl`): clip -> world, and the box every sample lies in.
    world_from_clip: mat4x4<f32>,
    ray_lo: vec4<f32>,
    ray_hi: vec4<f32>,
};

// What a pipeline is specialised for (pipeline-overridable constants, `gpu::pipelines::Variant`),
// so each pipeline holds only the code its frame runs: llvmpipe executes both sides of a branch
// on a uniform, and an eye shader carrying every shadow mode cost three times one that carries
// its own (measured on the head CT).
// Eye samples read the light buffers.
override SHADOWS: bool = false;
// The midpoint shadow estimator (else the paper's plain one).
override MIDPOINT: bool = true;
// MODE_*: the light buffers' layout.
override MODE: u32 = MODE_HALF_ANGLE;
// Light channels per texture layer: 1, or 4 when slices are packed into RGBA.
override CHANNELS: u32 = 1u;
// prefix: layer 0 holds the light entering the pass (`ShadowLayout::PrefixLayered`).
override SEED_LAYER: bool = false;
// Slabs are pre-integrated (`Integration::Preintegrated`), else point-sampled.
override PREINTEGRATED: bool = false;
// The light entering the volume is not 1 but the `incoming` map (a slab behind others, seen
// from the light, in a distributed render).
override SEEDED: bool = false;
// A slab of a distributed render: eye and light samples keep to their z ranges (`clip_z`).
override CLIPPED: bool = false;
// The scene's cut: segments end at the crop box (else the volume's box) and at PLANES clip
// planes. Slices are already cut to the kept region on the CPU; this cuts the segments their
// samples stand for, as the box cut does.
override CROPPED: bool = false;
override PLANES: u32 = 0u;
// The planes' polygons are whole and fragments outside a plane are dropped here instead
// (`CutBy::Fragments`, kept to measure what cutting the polygons saves).
override DISCARD: bool = false;
// Local shading (the scene's S > 0, in params.w): the eye pass takes gradients, from the
// gradient texture where it can (GRADIENT_TEXTURE), else from six volume samples.
override SHADING: bool = false;
override GRADIENT_TEXTURE: bool = false;
// Layers over the base (`Layers`, 0 to MAX_LAYERS): every sample is the sum of the base's and
// theirs. 0 compiles the one-volume shaders unchanged.
override LAYERS: u32 = 0u;
// A layer is left uncut (`cut=off`): slices and segments span the whole box, and the cut
// (CROPPED, PLANES) is each sample's exact test for the base and the cut layers.
override UNCUT_LAYERS: bool = false;
// Bit k: layer k is a label layer (its texture pre-classified), else scalar (a value through its
// TF row). A constant, so each layer's sample holds only its own kind's code (llvmpipe runs
// both sides of a branch on a uniform).
override LAYER_LABELS: u32 = 0u;

// Group 0 is a view's (its frame), group 1 is shared by every view (the volume, the TF table and
// the samplers), group 2 holds the light buffers a pass reads.
@group(0) @binding(0) var<uniform> frame: Frame;
// The transmittance reaching the volume from the light, texel for texel of the light buffers'
// used part: what `Pass::Seed` fills the light sets with (a 1x1 white texture where unseeded).
@group(0) @binding(1) var incoming: texture_2d<f32>;
// The light-volume method's light, Tl on its grid (`frame.light_from_world` maps a world point
// to its texture coordinates); a 1x1x1 stand-in for the other methods.
@group(0) @binding(2) var light_volume: texture_3d<f32>;
@group(1) @binding(0) var volume_tex: texture_3d<f32>;
@group(1) @binding(1) var volume_sampler: sampler;
@group(1) @binding(2) var tf_table: texture_1d<f32>;
@group(1) @binding(3) var light_sampler: sampler;
// The TF's integrals over value (`transfer::PreintTable`): rgb = integral of colour times
// extinction, a = integral of extinction.
@group(1) @binding(4) var preint_table: texture_1d<f32>;
// Half the difference of each voxel's neighbours per axis (`volume_texture::gradient_texture`;
// a 1x1x1 stand-in unless a frame shades by it).
@group(1) @binding(5) var gradient_tex: texture_3d<f32>;

// The volume's visible bricks (`occupancy::Bricks`, BRICK^3 voxels each): 1 where the TF or a
// layer can show something, 0 where nothing is visible (the rays step over them).
@group(1) @binding(11) var visible_bricks: texture_3d<f32>;

// Mirrors `gpu::uniforms::LayerUniforms`: the scene's layers (the first LAYERS entries).
struct Layers {
    // World -> the layer's texture coordinates.
    tex_from_world: array<mat4x4<f32>, MAX_LAYERS>,
    // x: opacity f (0: hidden), y: unused (a layer's kind is LAYER_LABELS), z: 1 where the cut
    // applies, w: its smallest voxel side (world).
    info: array<vec4<f32>, MAX_LAYERS>,
    // World vectors of one of its voxels along each of its axes, three a layer.
    axes: array<vec4<f32>, 9>,
};

// The layers' textures (a 1x1x1 stand-in where a scene has fewer), their TFs (row k: layer k's,
// as tf_table's entries) and uniforms. Shared by every view, as the volume is.
@group(1) @binding(6) var layer_tex0: texture_3d<f32>;
@group(1) @binding(7) var layer_tex1: texture_3d<f32>;
@group(1) @binding(8) var layer_tex2: texture_3d<f32>;
@group(1) @binding(9) var layer_tf: texture_2d<f32>;
@group(1) @binding(10) var<uniform> layers: Layers;

struct SliceVertex {
    @location(0) pos: vec3<f32>,
    @location(1) slice: u32,
};

struct SliceFragment {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) @interpolate(flat) slice: u32,
};

// A slice vertex seen through `clip` (the camera's or the light's projection).
fn slice_fragment(v: SliceVertex, clip: mat4x4<f32>) -> SliceFragment {
    var o: SliceFragment;
    o.clip = clip * vec4<f32>(v.pos, 1.0);
    o.world = v.pos;
    o.slice = v.slice;
    return o;
}

// The TF at value v: linear between table entries, so alpha is interpolated before it becomes
// extinction, as the scene model says.
fn transfer(v: f32) -> vec4<f32> {
    let x = clamp(v, 0.0, 1.0) * frame.params.z;
    let i = u32(floor(x));
    let j = min(i + 1u, u32(frame.params.z));
    return mix(textureLoad(tf_table, i, 0), textureLoad(tf_table, j, 0), x - f32(i));
}

// The TF's integrals at value v, linear between table entries.
fn integrals(v: f32) -> vec4<f32> {
    let x = clamp(v, 0.0, 1.0) * frame.params.z;
    let i = u32(floor(x));
    let j = min(i + 1u, u32(frame.params.z));
    return mix(textureLoad(preint_table, i, 0), textureLoad(preint_table, j, 0), x - f32(i));
}

// A slab of length len over which the value runs linearly from a to b: rgb its extinction-
// weighted colour, a its optical depth (`PreintTable::slab`). Values closer than a table step
// take the TF at their mean: the integrals' difference would be rounding.
fn slab(a: f32, b: f32, len: f32) -> vec4<f32> {
    let dv = b - a;
    if abs(dv) * frame.params.z < 1.0 {
        let t = transfer(0.5 * (a + b));
        return vec4<f32>(t.rgb, extinction(t.a) * len);
    }
    let d = integrals(b) - integrals(a);
    var rgb = vec3<f32>(0.0);
    if abs(d.a) > 1e-12 {
        rgb = d.rgb / d.a;
    }
    return vec4<f32>(rgb, max(d.a / dv * len, 0.0));
}

// How far the segment a sample at p stands for reaches along the unit direction dir (x) and
// against it (y), for slices `seg` apart along dir: half a segment, or to the volume's box where
// the neighbouring slice that way lies outside it (its fragment does not exist, so this sample
// takes the part of the box between). A ray's segments then tile its path through the box from
// its first slice to its last, so a uniform medium gets its exact optical depth (Beer-Lambert)
// whatever the slice count, and a volume cut through bright matter (a CT's end slices) shows no
// wood grain where the cut meets the slices. `start`: how far back along dir the ray begins (the
// eye, when it is inside the box: the scene model integrates from there).
fn reach(p: vec3<f32>, dir: vec3<f32>, seg: f32, start: f32) -> vec2<f32> {
    // Per axis, the faces lie (e/2) / |dir| -+ p / dir ahead and behind (an axis dir has no
    // component along is never left); p is on or in the box, so both are >= 0 but for rounding.
    // Few operations: on llvmpipe every one costs fill rate.
    let inv = 1.0 / select(dir, vec3<f32>(1e-20), abs(dir) < vec3<f32>(1e-20));
    var exit: vec2<f32>;
    if CROPPED && !UNCUT_LAYERS {
        let faces = frame.crop_half.xyz * abs(inv);
        exit = exits(faces, faces, (p - frame.crop_center.xyz) * inv, start);
    } else {
        let faces = 0.5 * frame.box_extent.xyz * abs(inv);
        exit = exits(faces, faces, p * inv, start);
    }
    for (var i = 0u; i < select(PLANES, 0u, UNCUT_LAYERS); i++) {
        let n = frame.planes[i];
        // Leaving the kept side along dir where dot(n, dir) < 0, against it where > 0.
        let nd = dot(n.xyz, dir);
        let s = max(dot(n.xyz, p) - n.w, 0.0) / max(abs(nd), 1e-20);
        exit = min(exit, vec2<f32>(select(3.4e38, s, nd < 0.0), select(3.4e38, s, nd > 0.0)));
    }
    return half_or_exit(exit, seg);
}

// How far the region's faces lie ahead (x) and behind (y): `ahead - w` and `behind + w` per
// axis, and the ray beginning `start` behind.
fn exits(ahead: vec3<f32>, behind: vec3<f32>, w: vec3<f32>, start: f32) -> vec2<f32> {
    let a = ahead - w;
    let b = behind + w;
    return vec2<f32>(min(a.x, min(a.y, a.z)), min(min(b.x, min(b.y, b.z)), start));
}

// Half a segment each way, or to the region's face where the neighbouring slice that way lies
// outside it.
fn half_or_exit(exit: vec2<f32>, seg: f32) -> vec2<f32> {
    return select(vec2<f32>(0.5 * seg), exit, exit < vec2<f32>(seg));
}

// `reach(p, l, seg, ...)` for the light vector l (light comes from beyond the box), from the
// frame's face distances (`light_faces`, `light_behind`, `light_inv`, `plane_light`): light
// fragments are about as many as eye fragments, and this saves each of them, and each eye
// fragment's midpoint estimator, three divisions.
fn light_reach(p: vec3<f32>, seg: f32) -> vec2<f32> {
    var exit = exits(frame.light_faces.xyz, frame.light_behind.xyz, p * frame.light_inv.xyz, 3.4e38);
    for (var i = 0u; i < select(PLANES, 0u, UNCUT_LAYERS); i++) {
        let n = frame.planes[i];
        let k = frame.plane_light[i / 4u][i % 4u];
        let h = max(dot(n.xyz, p) - n.w, 0.0);
        exit = min(exit, vec2<f32>(select(3.4e38, -h * k, k < 0.0), select(3.4e38, h * k, k > 0.0)));
    }
    return half_or_exit(exit, seg);
}

// Whether a world point lies in the kept region (the crop box, the volume's own box without a
// crop, and the planes): the gradient counts values outside it as 0.
fn kept(p: vec3<f32>) -> bool {
    var centre = vec3<f32>(0.0);
    var half = 0.5 * frame.box_extent.xyz;
    if CROPPED {
        centre = frame.crop_center.xyz;
        half = frame.crop_half.xyz;
    }
    if any(abs(p - centre) > half) {
        return false;
    }
    for (var i = 0u; i < PLANES; i++) {
        let n = frame.planes[i];
        if dot(n.xyz, p) < n.w {
            return false;
        }
    }
    return true;
}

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

// Whether a fragment lies beyond a clip plane, where its polygon was not cut (DISCARD).
fn cut_away(p: vec3<f32>) -> bool {
    if !DISCARD {
        return false;
    }
    for (var i = 0u; i < PLANES; i++) {
        let n = frame.planes[i];
        if dot(n.xyz, p) < n.w {
            return true;
        }
    }
    return false;
}

// Whether world height z lies outside [range.x, range.y) of a slab (never for a whole volume).
fn outside(z: f32, range: vec2<f32>) -> bool {
    return CLIPPED && (z < range.x || z >= range.y);
}

// Normalised value at a world point (hardware trilinear filter, clamp to edge).
fn density(world: vec3<f32>) -> f32 {
    let t = world * frame.volume_scale.xyz + frame.volume_offset.xyz;
    return textureSampleLevel(volume_tex, volume_sampler, t, 0.0).r;
}

// Layer k's texture at its texture coordinate t (linear filter, clamp to edge).
fn layer_texel(k: u32, t: vec3<f32>) -> vec4<f32> {
    switch k {
        case 0u: { return textureSampleLevel(layer_tex0, volume_sampler, t, 0.0); }
        case 1u: { return textureSampleLevel(layer_tex1, volume_sampler, t, 0.0); }
        default: { return textureSampleLevel(layer_tex2, volume_sampler, t, 0.0); }
    }
}

// Layer k's TF at value v, as `transfer` reads the base's.
fn layer_transfer(k: u32, v: f32) -> vec4<f32> {
    let x = clamp(v, 0.0, 1.0) * frame.params.z;
    let i = u32(floor(x));
    let j = min(i + 1u, u32(frame.params.z));
    let a = textureLoad(layer_tf, vec2<u32>(i, k), 0);
    return mix(a, textureLoad(layer_tf, vec2<u32>(j, k), 0), x - f32(i));
}

// Whether texture coordinate t lies in a layer's box (outside it nothing absorbs or emits).
fn in_layer(t: vec3<f32>) -> bool {
    return all(t >= vec3<f32>(0.0)) && all(t <= vec3<f32>(1.0));
}

// Layer k at world point p (scene model, "Layers"): rgb its colour, a its alpha scaled by its
// opacity. A label layer's texture holds the interpolated alpha-weighted colour and alpha of
// the labels around p (what a linear filter gives of pre-classified voxels), never a label.
// Called with a constant k (see `scene_sum`), so its switches and kind fold away.
fn layer_sample(k: u32, p: vec3<f32>) -> vec4<f32> {
    let t = (layers.tex_from_world[k] * vec4<f32>(p, 1.0)).xyz;
    if !in_layer(t) {
        return vec4<f32>(0.0);
    }
    let f = layers.info[k].x;
    let v = layer_texel(k, t);
    if ((LAYER_LABELS >> k) & 1u) != 0u {
        return vec4<f32>(v.rgb / max(v.a, 1e-6), v.a * f);
    }
    let c = layer_transfer(k, v.r);
    return vec4<f32>(c.rgb, c.a * f);
}

// Adds layer k's part to the sum (`c`: extinction-weighted colour, `sigma`), where `inside` the
// kept region or the layer is uncut.
fn add_layer(k: u32, p: vec3<f32>, inside: bool, sum: ptr<function, vec4<f32>>) {
    let s = layer_sample(k, p);
    if s.a > 0.0 && (inside || layers.info[k].z < 0.5) {
        let e = extinction(s.a);
        *sum += vec4<f32>(s.rgb * e, e);
    }
}

// The scene's sum at p over the base's TF sample `base`: rgb the extinction-weighted colour
// (sum sigma_l rgb_l / sigma), a the extinction sigma = sum sigma_l (per world unit). The layers
// are written out one by one with constant indices (not a loop): each folds to its own texture
// and kind.
fn scene_sum(p: vec3<f32>, base: vec4<f32>) -> vec4<f32> {
    var sum = vec4<f32>(0.0);
    // Outside the kept region only uncut layers are drawn.
    let inside = !UNCUT_LAYERS || kept(p);
    if base.a > 0.0 && inside {
        let e = extinction(base.a);
        sum = vec4<f32>(base.rgb * e, e);
    }
    if LAYERS > 0u {
        add_layer(0u, p, inside, &sum);
    }
    if LAYERS > 1u {
        add_layer(1u, p, inside, &sum);
    }
    if LAYERS > 2u {
        add_layer(2u, p, inside, &sum);
    }
    return vec4<f32>(sum.rgb / max(sum.a, 1e-20), sum.a);
}

// Extinction per world unit: sigma = -ln(1 - min(alpha, 0.999)) / dref.
fn extinction(alpha: f32) -> f32 {
    return -log(1.0 - min(alpha, ALPHA_MAX)) * frame.params.y;
}

// Where a world point falls in the light textures. Clamping to the centres of the edge texels of
// the part in use is clamp-to-edge addressing of that part (the rest of the texture is not light).
fn light_uv(world: vec3<f32>) -> vec2<f32> {
    let c = frame.light_from_world * vec4<f32>(world, 1.0);
    let uv = vec2<f32>(c.x * 0.5 + 0.5, 0.5 - c.y * 0.5);
    let used = frame.light_rect.xy;
    return clamp(uv * used, vec2<f32>(0.5), used - vec2<f32>(0.5)) / frame.light_rect.zw;
}

// Light channel c of a layered light buffer: layer c / cpa, component c % cpa.
fn light_channel(t: texture_2d_array<f32>, uv: vec2<f32>, c: u32) -> f32 {
    let cpa = CHANNELS;
    let texel = textureSampleLevel(t, light_sampler, uv, i32(c / cpa), 0.0);
    return texel[c % cpa];
}

// The four texels a bilinear lookup of channel c would blend (textureGather wants a constant
// component, hence the switch).
fn light_gather(t: texture_2d_array<f32>, uv: vec2<f32>, c: u32) -> vec4<f32> {
    let cpa = CHANNELS;
    let layer = i32(c / cpa);
    switch c % cpa {
        case 0u: { return textureGather(0, t, light_sampler, uv, layer); }
        case 1u: { return textureGather(1, t, light_sampler, uv, layer); }
        case 2u: { return textureGather(2, t, light_sampler, uv, layer); }
        default: { return textureGather(3, t, light_sampler, uv, layer); }
    }
}

// Bilinear blend of gathered texels (order: (u0,v1), (u1,v1), (u1,v0), (u0,v0)).
fn bilinear(g: vec4<f32>, uv: vec2<f32>, size: vec2<f32>) -> f32 {
    let f = fract(uv * size - vec2<f32>(0.5));
    return mix(mix(g.w, g.z, f.x), mix(g.x, g.y, f.x), f.y);
}

// Same, at an exact texel (full-screen passes over the light buffers).
fn light_texel(t: texture_2d_array<f32>, p: vec2<i32>, c: u32) -> f32 {
    let cpa = CHANNELS;
    return textureLoad(t, p, i32(c / cpa), 0)[c % cpa];
}

// A triangle that covers the whole target; no vertex buffer.
@vertex
fn vs_fullscreen(@builtin(vertex_index) i: u32) -> @builtin(position) vec4<f32> {
    let x = f32((i << 1u) & 2u) * 2.0 - 1.0;
    let y = f32(i & 2u) * 2.0 - 1.0;
    return vec4<f32>(x, y, 0.0, 1.0);
}
