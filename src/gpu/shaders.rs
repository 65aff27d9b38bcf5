//! WGSL sources: each shader is `common.wgsl` plus its own file; the light pass's output struct is
//! generated per attachment count, so one template serves every slices-per-pass value.

use std::fmt::Write;

use crate::error::{Error, Result};

pub const COMMON: &str = include_str!("../../shaders/common.wgsl");
pub const EYE: &str = include_str!("../../shaders/eye.wgsl");
pub const LIGHT: &str = include_str!("../../shaders/light.wgsl");
pub const FOLD: &str = include_str!("../../shaders/fold.wgsl");
pub const DISPLAY: &str = include_str!("../../shaders/display.wgsl");
pub const TERMINATE: &str = include_str!("../../shaders/terminate.wgsl");
pub const FULLSCREEN: &str = include_str!("../../shaders/fullscreen.wgsl");
pub const BLIT: &str = include_str!("../../shaders/blit.wgsl");
pub const BLUR: &str = include_str!("../../shaders/blur.wgsl");
pub const SLICE: &str = include_str!("../../shaders/slice.wgsl");
pub const LIGHT_VOLUME: &str = include_str!("../../shaders/light_volume.wgsl");
pub const RAYS: &str = include_str!("../../shaders/rays.wgsl");

pub use crate::model::caps::MAX_LIGHT_ATTACHMENTS;

/// `common.wgsl` after the constants it shares with the Rust side, written in from their one
/// definition.
fn common() -> String {
    use crate::gpu::uniforms::{MODE_HALF_ANGLE, MODE_LIGHT_VOLUME, MODE_PAPER, MODE_PREFIX};
    use crate::model::cut::MAX_PLANES;
    use crate::model::layers::MAX_LAYERS;
    use crate::model::scene::shading;
    format!(
        "// Generated: transfer::ALPHA_MAX, scene::shading, gpu::uniforms::MODE_*, cut::MAX_PLANES, \
         layers::MAX_LAYERS.\n\
         const ALPHA_MAX: f32 = {:?};\n\
         const SHADE_Q0: f32 = {:?};\nconst SHADE_KD: f32 = {:?};\nconst SHADE_KS: f32 = {:?};\n\
         const SHADE_SHININESS: f32 = {:?};\n\
         const MODE_HALF_ANGLE: u32 = {MODE_HALF_ANGLE}u;\nconst MODE_PREFIX: u32 = {MODE_PREFIX}u;\n\
         const MODE_PAPER: u32 = {MODE_PAPER}u;\nconst MODE_LIGHT_VOLUME: u32 = {MODE_LIGHT_VOLUME}u;\n\
         const MAX_PLANES: u32 = {MAX_PLANES}u;\n\
         const MAX_LAYERS: u32 = {MAX_LAYERS}u;\n{COMMON}",
        crate::model::transfer::ALPHA_MAX as f32,
        shading::Q0 as f32,
        shading::KD as f32,
        shading::KS as f32,
        shading::SHININESS as f32,
    )
}

pub fn eye_source() -> String {
    format!("{}\n{EYE}", common())
}

/// The light volume's ray-cast eye: the eye pass's sample and light with a ray a pixel.
pub fn rays_source() -> String {
    format!(
        "{FULLSCREEN}\n{}\n{EYE}\n// Generated: plan::TERMINATE_ALPHA, volume::slab::BRICK.\n\
         const TERMINATE_ALPHA: f32 = {:?};\nconst BRICK: u32 = {}u;\n{RAYS}",
        common(),
        crate::plan::TERMINATE_ALPHA,
        crate::volume::slab::BRICK
    )
}

pub fn fold_source() -> String {
    format!("{}\n{FOLD}", common())
}

/// Lines (rows or columns) a workgroup of soft shadows' blur takes: on a CPU's SIMD
/// lanes (lavapipe: 8 wide) a few rounds of them.
pub const BLUR_LINES: u32 = 32;

/// Soft shadows' compute blur (rows and columns of a light buffer), with the workgroup size
/// the encoder dispatches by written in.
pub fn blur_source() -> String {
    format!(
        "{}\n// Generated: gpu::shaders::BLUR_LINES.\nconst BLUR_LINES: u32 = {BLUR_LINES}u;\n{BLUR}",
        common()
    )
}

/// The side of a hard-shadowed light volume build's workgroup (columns of its grid).
pub const LIGHT_VOLUME_GROUP: u32 = 8;
/// Lines a workgroup of the soft build's blur takes (as `BLUR_LINES` for the light buffers').
pub const LIGHT_VOLUME_LINES: u32 = 64;

/// The light-volume method's build, with its workgroup sizes written in.
pub fn light_volume_source() -> String {
    format!(
        "{}\n// Generated: gpu::shaders::LIGHT_VOLUME_GROUP, LIGHT_VOLUME_LINES.\n\
         const LIGHT_VOLUME_GROUP: u32 = {LIGHT_VOLUME_GROUP}u;\n\
         const LIGHT_VOLUME_LINES: u32 = {LIGHT_VOLUME_LINES}u;\n{LIGHT_VOLUME}",
        common(),
    )
}

/// The window's blit: a picture into a rectangle of the surface.
pub fn blit_source() -> String {
    format!("{FULLSCREEN}\n{BLIT}")
}

/// The slice views: one plane of the volume texture through a window.
pub fn slice_source() -> String {
    format!("{FULLSCREEN}\n{SLICE}")
}

pub fn display_source() -> String {
    DISPLAY.to_string()
}

/// The termination-mask pass, with the plan's opacity threshold written in.
pub fn terminate_source() -> String {
    format!(
        "// Generated: plan::TERMINATE_ALPHA.\nconst TERMINATE_ALPHA: f32 = {:?};\n{TERMINATE}",
        crate::plan::TERMINATE_ALPHA
    )
}

/// The light-pass module for `attachments` render targets: `fs_light` (slices), `fs_seed`
/// (copies the previous pass's light into every channel), `fs_incoming` (the incoming light
/// map into every channel) and `fs_seed_blur` (soft shadows' blurred light into every
/// channel), all writing a `LightOut`. `fused`
/// leaves location 0 to the eye buffer (a render pass shared with an eye pass), the light
/// buffers at 1..=attachments.
pub fn light_source(attachments: u32, fused: bool) -> String {
    let first = fused as u32;
    assert!((1..=MAX_LIGHT_ATTACHMENTS - first).contains(&attachments));
    let mut s = format!(
        "{}\n{LIGHT}\n// Generated for {attachments} attachment(s) from location {first}.\nstruct LightOut {{\n",
        common()
    );
    for a in 0..attachments {
        let loc = a + first;
        writeln!(s, "    @location({loc}) o{a}: vec4<f32>,").unwrap();
    }
    s.push_str("};\n\n@fragment\nfn fs_light(f: SliceFragment) -> LightOut {\n");
    s.push_str(
        "    if outside(f.world.z, frame.clip_z.zw) || cut_away(f.world) {\n        discard;\n    }\n    let tr = slice_transmittance(f.world);\n    if tr >= 1.0 {\n        discard;\n    }\n",
    );
    s.push_str("    let j = f.slice % frame.group.x;\n    var o: LightOut;\n");
    for a in 0..attachments {
        writeln!(s, "    o.o{a} = attachment_value({a}u, j, tr);").unwrap();
    }
    s.push_str("    return o;\n}\n\n@fragment\nfn fs_seed(@builtin(position) p: vec4<f32>) -> LightOut {\n");
    s.push_str("    let t = vec4<f32>(seed_value(p));\n    var o: LightOut;\n");
    for a in 0..attachments {
        writeln!(s, "    o.o{a} = t;").unwrap();
    }
    s.push_str("    return o;\n}\n\n@fragment\nfn fs_incoming(@builtin(position) p: vec4<f32>) -> LightOut {\n");
    s.push_str("    let t = vec4<f32>(textureLoad(incoming, vec2<i32>(p.xy), 0).r);\n    var o: LightOut;\n");
    for a in 0..attachments {
        writeln!(s, "    o.o{a} = t;").unwrap();
    }
    s.push_str("    return o;\n}\n\n@fragment\nfn fs_seed_blur(@builtin(position) p: vec4<f32>) -> LightOut {\n");
    s.push_str("    let t = vec4<f32>(blurred_at(vec2<i32>(p.xy)));\n    var o: LightOut;\n");
    for a in 0..attachments {
        writeln!(s, "    o.o{a} = t;").unwrap();
    }
    s.push_str("    return o;\n}\n");
    s
}

/// Every module the renderer can build, by name: what `cargo test` validates with naga.
pub fn all_sources() -> Vec<(String, String)> {
    let mut v = vec![
        ("eye".to_string(), eye_source()),
        ("fold".to_string(), fold_source()),
        ("display".to_string(), display_source()),
        ("terminate".to_string(), terminate_source()),
        ("blit".to_string(), blit_source()),
        ("blur".to_string(), blur_source()),
        ("slice".to_string(), slice_source()),
        ("light_volume".to_string(), light_volume_source()),
        ("rays".to_string(), rays_source()),
    ];
    for k in 1..=MAX_LIGHT_ATTACHMENTS {
        v.push((format!("light{k}"), light_source(k, false)));
        if k < MAX_LIGHT_ATTACHMENTS {
            v.push((format!("light{k}-fused"), light_source(k, true)));
        }
    }
    v
}

/// Parses and validates WGSL with naga, as wgpu will; no GPU needed.
pub fn validate(name: &str, src: &str) -> Result<naga::Module> {
    let module = naga::front::wgsl::parse_str(src)
        .map_err(|e| Error::Gpu(format!("{name}.wgsl: {}", e.emit_to_string(src))))?;
    naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::all(),
    )
    .validate(&module)
    .map_err(|e| Error::Gpu(format!("{name}.wgsl: {}", e.emit_to_string(src))))?;
    Ok(module)
}
