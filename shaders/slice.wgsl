// The 2D slice views: one plane of the volume texture (the one the 3D views draw), in grey
// through a window. The plane is given in texture coordinates, t = origin + u across + v down
// for u, v in 0..1 over the picture, so the view's layout (axes swapped, mirrored) is data.
// Rust prepends fullscreen.wgsl.

struct SliceView {
    origin: vec4<f32>,
    across: vec4<f32>,
    down: vec4<f32>,
    // grey = value * window.x + window.y, clamped to 0..1.
    window: vec4<f32>,
};

@group(0) @binding(0) var<uniform> view: SliceView;
// Group 1 is the volume bind group of the slice passes; only the volume and its sampler are read.
@group(1) @binding(0) var volume: texture_3d<f32>;
@group(1) @binding(1) var volume_sampler: sampler;

@fragment
fn fs_slice(v: FullscreenUv) -> @location(0) vec4<f32> {
    let t = view.origin.xyz + v.uv.x * view.across.xyz + v.uv.y * view.down.xyz;
    let value = textureSampleLevel(volume, volume_sampler, t, 0.0).r;
    let g = clamp(value * view.window.x + view.window.y, 0.0, 1.0);
    return vec4<f32>(g, g, g, 1.0);
}
