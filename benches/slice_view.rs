//! `cargo bench --bench slice_view`: what a 2D slice view costs to redraw on this device: the
//! head CT's axial, coronal and sagittal planes drawn from the volume texture into an 800x600
//! picture (larger than the view a slice fills in an 800x600 window), each draw waited for.
//! Medians of 31 draws after 3 warm-ups; nothing is asserted.

use std::time::Instant;

use mspp::gpu::uniforms::SliceViewUniforms;
use mspp::gpu::{AdapterPreference, GpuContext};
use mspp::render::slice_view::SlicePainter;
use mspp::volume::orient::{SliceAxis, SliceLayout, Window};

fn main() {
    let quick = std::env::args().any(|a| a == "--test");
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/data/formats/cranium_ct_dicom");
    let vol = match mspp::volume::formats::open(&path, &Default::default(), None) {
        Ok(v) => mspp::session::Orient::Anatomical.apply(v),
        Err(e) => {
            eprintln!("no head CT here ({e}): the embedded MRI instead");
            mspp::volume::formats::raw::embedded_default()
        }
    };
    let ctx = match GpuContext::headless(AdapterPreference::from_env_or(
        AdapterPreference::HighPerformance,
    )) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("no GPU adapter ({e}): nothing to time");
            return;
        }
    };
    println!("device: {}", ctx.adapter_name());
    let mut r = mspp::Renderer::new(ctx.clone(), 8, 8).expect("a renderer");
    r.set_volume(&vol).expect("the volume uploads");
    let painter = SlicePainter::new(r.shared(), wgpu::TextureFormat::Rgba8Unorm);
    let target = painter.target(&ctx, "bench slice view");
    let (w, h) = (800, 600);
    let (_texture, view) = mspp::gpu::targets::texture_2d(
        &ctx,
        "bench slice picture",
        [w, h],
        wgpu::TextureFormat::Rgba8Unorm,
        wgpu::TextureUsages::RENDER_ATTACHMENT,
    );
    let window = Window::preset("bone").unwrap_or(Window::full(&vol));
    let runs = if quick { 3 } else { 31 };
    println!(
        "volume {:?}, picture {w}x{h}, ms per redraw (median of {runs}, GPU waited for)",
        vol.dims
    );
    for axis in SliceAxis::ANATOMICAL {
        let layout = SliceLayout::of(axis, &vol);
        let mut times = Vec::new();
        for k in 0..runs + 3 {
            let index = (layout.count() / 2 + k as u32) % layout.count();
            let u = SliceViewUniforms::new(&layout, index, window.affine(&vol));
            let t = Instant::now();
            painter
                .draw(r.shared(), &target, &view, &u)
                .expect("a draw");
            ctx.device
                .poll(wgpu::PollType::wait_indefinitely())
                .expect("the device answers");
            if k >= 3 {
                times.push(t.elapsed().as_secs_f64() * 1e3);
            }
        }
        times.sort_by(f64::total_cmp);
        println!("  {:8} {:.2} ms", axis.name(), times[times.len() / 2]);
    }
}
