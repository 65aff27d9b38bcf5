// Puts a picture into a rectangle of the window (the viewport): the 3D views go straight to the
// window instead of through egui's textured quads, which cost lavapipe a third of each frame.
// Rust prepends fullscreen.wgsl.

@group(0) @binding(0) var picture: texture_2d<f32>;
@group(0) @binding(1) var picture_sampler: sampler;

@fragment
fn fs_blit(v: FullscreenUv) -> @location(0) vec4<f32> {
    return vec4<f32>(textureSampleLevel(picture, picture_sampler, v.uv, 0.0).rgb, 1.0);
}
