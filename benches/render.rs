//! `cargo bench`: a standard small set through the same code as `mspp bench` (lavapipe-sized:
//! 128x128, the embedded MRI head, half-angle against MSPP with shadows at 128 and 512 slices).
//! Prints the CSV and the speed-ups; timings vary with the machine, so nothing is asserted.

use mspp::bench::{self, BenchOptions};
use mspp::gpu::{AdapterPreference, GpuContext};
use mspp::{
    Integration, Method, MsppVariant, Renderer, Scene, ShadowEstimator, SliceCount,
    TransferFunction,
};

fn main() {
    // `cargo test` runs benches too when asked with --benches; keep that quick.
    let quick = std::env::args().any(|a| a == "--test");
    let ctx = match GpuContext::headless(AdapterPreference::from_env_or(
        AdapterPreference::HighPerformance,
    )) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("no GPU adapter: {e}");
            return;
        }
    };
    let device = ctx.adapter_name();
    let vol = mspp::volume::formats::raw::embedded_default();
    let tf = TransferFunction::default_for(vol.modality);
    let mut r = Renderer::new(ctx, 128, 128).expect("renderer");
    r.set_volume(&vol).expect("volume");
    r.set_transfer_function(&tf);
    let slices: &[SliceCount] = if quick {
        &[SliceCount::Fixed(32)]
    } else {
        &[SliceCount::Fixed(128), SliceCount::Fixed(512)]
    };
    let configs = bench::configs(
        &[Method::HalfAngle, Method::Mspp, Method::Floor],
        &[MsppVariant::Prefix, MsppVariant::Paper],
        &[true],
        slices,
        &[4, 8, 16],
        &[ShadowEstimator::Midpoint],
        &[Integration::Point],
    );
    let opts = BenchOptions {
        frames: if quick { 1 } else { 7 },
        warmup: if quick { 0 } else { 2 },
        accuracy: false,
        cache_dir: "target/mspp-truth-cache".into(),
        gpu_timer: false,
        rounds: 3,
        base: Default::default(),
    };
    let rows = bench::run(
        &mut r,
        &vol,
        &tf,
        &Scene::default(),
        &configs,
        &opts,
        |_, _| {},
    )
    .expect("bench");
    println!("# {device}, 128x128, {} {:?}", vol.name, vol.dims);
    println!("{}", bench::CSV_HEADER);
    for row in &rows {
        println!("{}", row.to_csv());
    }
    for n in slices.iter().map(|s| match s {
        SliceCount::Fixed(n) => *n,
        _ => unreachable!("the bench's counts are fixed"),
    }) {
        let has = rows
            .iter()
            .find(|x| x.method == "half-angle" && x.slices == n)
            .unwrap();
        let best = rows
            .iter()
            .filter(|x| x.method.starts_with("mspp") && x.slices == n)
            .min_by(|a, b| a.median_ms.total_cmp(&b.median_ms))
            .unwrap();
        println!(
            "N={n}: half-angle {:.2} ms, best MSPP ({} m={}) {:.2} ms: {:.2}x",
            has.median_ms,
            best.method,
            best.spp,
            best.median_ms,
            has.median_ms / best.median_ms
        );
    }
}
