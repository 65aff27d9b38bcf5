// A triangle that covers the whole target, with the target's coordinates 0..1 (y down) for
// what draws a picture into it: the window's blit and the slice views. Rust prepends it.

struct FullscreenUv {
    @builtin(position) position: vec4<f32>,
    @location(0) uv: vec2<f32>,
};

@vertex
fn vs_fullscreen_uv(@builtin(vertex_index) i: u32) -> FullscreenUv {
    let x = f32((i << 1u) & 2u) * 2.0 - 1.0;
    let y = f32(i & 2u) * 2.0 - 1.0;
    var o: FullscreenUv;
    o.position = vec4<f32>(x, y, 0.0, 1.0);
    o.uv = vec2<f32>(x * 0.5 + 0.5, 0.5 - y * 0.5);
    return o;
}
