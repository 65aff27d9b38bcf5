//! Pictures the viewer shows: GPU textures the renderer resolves into and egui draws (registered
//! with egui-wgpu's renderer, which the window shares), and CPU images as egui textures.

use std::sync::{Arc, RwLock};

use crate::gpu::GpuContext;

/// egui-wgpu's renderer, shared by the app (which registers its textures) and the window (which
/// paints egui with it), as eframe shares it.
pub type TextureHost = Arc<RwLock<egui_wgpu::Renderer>>;

/// The format the volume picture is resolved to: linear unorm, as the scene model says (no gamma
/// curve), which egui shows as is.
pub const DISPLAY_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;

/// An offscreen picture egui shows.
pub struct Display {
    _texture: wgpu::Texture,
    pub view: wgpu::TextureView,
    pub id: egui::TextureId,
    pub size: [u32; 2],
}

impl Display {
    /// Makes `slot` a display texture of `size` (keeping its egui id); true when it was (re)made.
    pub fn ensure(
        slot: &mut Option<Display>,
        size: [u32; 2],
        ctx: &GpuContext,
        host: &TextureHost,
    ) -> bool {
        if slot.as_ref().map(|d| d.size) == Some(size) {
            return false;
        }
        let texture = ctx.device.create_texture(&wgpu::TextureDescriptor {
            label: Some("viewer display"),
            size: wgpu::Extent3d {
                width: size[0],
                height: size[1],
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: DISPLAY_FORMAT,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING,
            view_formats: &[],
        });
        let view = texture.create_view(&wgpu::TextureViewDescriptor {
            label: Some("viewer display view"),
            ..Default::default()
        });
        let mut host = host.write().expect("the texture host is never poisoned");
        let id = match slot.take() {
            Some(d) => {
                host.update_egui_texture_from_wgpu_texture(
                    &ctx.device,
                    &view,
                    wgpu::FilterMode::Linear,
                    d.id,
                );
                d.id
            }
            None => host.register_native_texture(&ctx.device, &view, wgpu::FilterMode::Linear),
        };
        *slot = Some(Display {
            _texture: texture,
            view,
            id,
            size,
        });
        true
    }
}

/// An image as a texture egui can show; `smooth`: filtered when scaled (pictures), else nearest
/// (differences, whose pixels should stay visible).
pub fn to_texture(
    ctx: &egui::Context,
    name: &str,
    img: &image::DynamicImage,
    smooth: bool,
) -> egui::TextureHandle {
    let rgba = img.to_rgba8();
    let ci = egui::ColorImage::from_rgba_unmultiplied(
        [rgba.width() as usize, rgba.height() as usize],
        rgba.as_raw(),
    );
    let opts = if smooth {
        egui::TextureOptions::LINEAR
    } else {
        egui::TextureOptions::NEAREST
    };
    ctx.load_texture(name, ci, opts)
}

/// PSNR of two pictures and their difference (x8) as a texture to show.
pub fn difference(
    ctx: &egui::Context,
    name: &str,
    a: &image::RgbImage,
    b: &image::RgbImage,
) -> (f64, egui::TextureHandle) {
    let d = image::DynamicImage::ImageRgb8(crate::metrics::diff_image(a, b, 8.0));
    (crate::metrics::psnr(a, b), to_texture(ctx, name, &d, false))
}
