//! The bench plumbing (not its timings): CSV shape, PSNR against the cached ground truth, counts.

mod common;

use mspp::bench::{self, BenchOptions, BenchRow, RowKind, CSV_HEADER};
use mspp::{
    Integration, Method, MsppVariant, Renderer, Scene, ShadowEstimator, SliceCount,
    TransferFunction,
};

use common::gpu;

#[test]
fn configs_are_the_cross_product_less_what_cannot_run() {
    let c = bench::configs(
        &[
            Method::ViewAligned,
            Method::HalfAngle,
            Method::Mspp,
            Method::Floor,
        ],
        &[MsppVariant::Prefix, MsppVariant::Paper],
        &[true, false],
        &[SliceCount::Fixed(16), SliceCount::Fixed(32)],
        &[2, 4],
        &[ShadowEstimator::Midpoint],
        &[Integration::Point],
    );
    // Per slice count: shadows on: half-angle 1 + mspp 2x2 + floor 2 = 7; off: + view-aligned = 8.
    assert_eq!(c.len(), 2 * (7 + 8));
    // A second estimator adds a line per shadowed MSPP series only.
    let two = bench::configs(
        &[Method::HalfAngle, Method::Mspp, Method::Floor],
        &[MsppVariant::Prefix],
        &[true, false],
        &[SliceCount::Fixed(16)],
        &[2, 4],
        &[ShadowEstimator::Midpoint, ShadowEstimator::Plain],
        &[Integration::Point],
    );
    let plain: Vec<_> = two
        .iter()
        .filter(|x| x.estimator == ShadowEstimator::Plain)
        .collect();
    assert_eq!(plain.len(), 2);
    assert!(plain.iter().all(|x| x.method == Method::Mspp && x.shadows));
    assert_eq!(two.len(), (1 + 2 + 2 + 2) + (1 + 2 + 2));
    assert!(!c
        .iter()
        .any(|x| x.method == Method::ViewAligned && x.shadows));
    assert_eq!(
        c.iter().filter(|x| x.label() == "mspp-paper").count(),
        2 * 2 * 2
    );
}

#[test]
fn csv_rows_round_trip_with_the_exact_header() {
    assert_eq!(
        CSV_HEADER,
        "method,shadows,slices,spp,width,height,frames,median_ms,p10_ms,p90_ms,passes,draw_calls,gpu_bytes,psnr_db,fragments,build_ms,light_bytes"
    );
    let row = BenchRow {
        estimator: ShadowEstimator::Midpoint,
        integration: Integration::Point,
        method: "mspp-paper".into(),
        shadows: true,
        slices: 64,
        spp: 4,
        width: 128,
        height: 96,
        frames: 5,
        median_ms: 1.5,
        p10_ms: 1.25,
        p90_ms: 2.0,
        passes: 48,
        draw_calls: 48,
        gpu_bytes: 123456,
        psnr_db: Some(33.25),
        fragments: Some(7_000_001),
        build_ms: Some(12.5),
        light_bytes: Some(4096),
    };
    let line = row.to_csv();
    assert_eq!(line.split(',').count(), CSV_HEADER.split(',').count());
    assert_eq!(BenchRow::from_csv(&line).unwrap(), row);
    let none = BenchRow {
        psnr_db: None,
        fragments: None,
        build_ms: None,
        light_bytes: None,
        ..row.clone()
    };
    assert!(
        none.to_csv().ends_with(",,,,"),
        "psnr_db is empty without --accuracy, fragments where nothing counts them, the light \
         volume's columns for the other methods"
    );
    // Runs from before fragment counting (14 fields) and before the light volume (15) read.
    let old = none.to_csv();
    assert_eq!(BenchRow::from_csv(&old[..old.len() - 3]).unwrap(), none);
    assert_eq!(BenchRow::from_csv(&old[..old.len() - 2]).unwrap(), none);
    assert_eq!(BenchRow::from_csv(&none.to_csv()).unwrap(), none);
    let dir = std::env::temp_dir().join(format!("mspp-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("b.csv");
    bench::write_csv(&p, &[row.clone(), none.clone()]).unwrap();
    assert_eq!(
        std::fs::read_to_string(&p).unwrap().lines().next(),
        Some(CSV_HEADER)
    );
    assert_eq!(
        bench::read_csv(&p).unwrap(),
        vec![row.clone(), none.clone()]
    );
    // A second estimator's rows go beside, under the same header, and come back as its own.
    let plain = BenchRow {
        estimator: ShadowEstimator::Plain,
        ..row.clone()
    };
    // So do a second integration's, and a row of both.
    let pre = BenchRow {
        integration: Integration::Preintegrated,
        ..row.clone()
    };
    let both_kinds = BenchRow {
        integration: Integration::Preintegrated,
        ..plain.clone()
    };
    let all = [row.clone(), plain.clone(), pre.clone(), both_kinds.clone()];
    let kind = |estimator, integration| RowKind {
        estimator,
        integration,
    };
    let primary = kind(ShadowEstimator::Midpoint, Integration::Point);
    let written = bench::write_csvs(&p, &all, primary).unwrap();
    assert_eq!(
        written,
        vec![
            p.clone(),
            dir.join("b-plain.csv"),
            dir.join("b-preintegrated.csv"),
            dir.join("b-plain-preintegrated.csv")
        ]
    );
    assert_eq!(bench::read_csv(&p).unwrap(), vec![row.clone()]);
    let kinds = [
        primary,
        kind(ShadowEstimator::Plain, Integration::Point),
        kind(ShadowEstimator::Midpoint, Integration::Preintegrated),
        kind(ShadowEstimator::Plain, Integration::Preintegrated),
    ];
    assert_eq!(bench::read_csvs(&p, &kinds).unwrap(), all.to_vec());
    assert_ne!(row.series(), plain.series(), "one chart line per estimator");
    assert_ne!(row.series(), pre.series(), "one chart line per integration");
}

#[test]
fn a_run_counts_passes_and_scores_against_the_cached_truth() {
    let Some(ctx) = gpu() else { return };
    let vol = mspp::volume::synthetic::sphere(24);
    let tf = TransferFunction::preset("synthetic").unwrap();
    let mut r = Renderer::new(ctx, 48, 40).unwrap();
    r.set_volume(&vol).unwrap();
    r.set_transfer_function(&tf);
    let configs = bench::configs(
        &[Method::HalfAngle, Method::Mspp, Method::Floor],
        &[MsppVariant::Prefix, MsppVariant::Paper],
        &[true],
        &[SliceCount::Fixed(40)],
        &[4],
        &[ShadowEstimator::Midpoint],
        &[Integration::Point],
    );
    let dir = std::env::temp_dir().join(format!("mspp-truth-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let opts = BenchOptions {
        frames: 2,
        warmup: 1,
        accuracy: true,
        cache_dir: dir.clone(),
        gpu_timer: true,
        rounds: 2,
        base: Default::default(),
    };
    let mut seen = 0;
    let rows = bench::run(
        &mut r,
        &vol,
        &tf,
        &Scene::default(),
        &configs,
        &opts,
        |_, _| seen += 1,
    )
    .unwrap();
    assert_eq!(
        (rows.len(), seen),
        (configs.len(), 2 * configs.len()),
        "two rounds"
    );
    // The ground truth was cached on disk, once for the scene.
    let cached: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .collect();
    assert_eq!(
        cached
            .iter()
            .filter(|e| e.path().extension().is_some_and(|x| x == "png"))
            .count(),
        1
    );
    let truth = bench::cached_truth(&vol, &tf, &[], &Scene::default(), 48, 40, &dir).unwrap();
    let fresh =
        mspp::reference::render(&vol, &tf, &Scene::default().check().unwrap(), 48, 40).to_rgb8();
    assert_eq!(truth, fresh, "the cache returns the ground truth itself");
    for row in &rows {
        assert_eq!(
            (row.width, row.height, row.frames, row.slices),
            (48, 40, 2, 40)
        );
        assert!(row.p10_ms <= row.median_ms && row.median_ms <= row.p90_ms);
        assert!(row.gpu_bytes > 0);
        match row.method.as_str() {
            "floor" => assert_eq!((row.passes, row.psnr_db), (2, None)),
            m => {
                let p = row.psnr_db.expect("PSNR with --accuracy");
                assert!(p > 20.0 && p.is_finite(), "{m}: {p}");
            }
        }
    }
    // The PSNR is that of the frame against the cached truth: recompute one.
    let has = rows.iter().find(|x| x.method == "half-angle").unwrap();
    r.render(&Scene::default(), &configs[0].settings()).unwrap();
    let again = mspp::metrics::psnr(&r.read_rgb8().unwrap(), &truth);
    assert!((again - has.psnr_db.unwrap()).abs() < 1e-9);
    // Passes follow the algorithms for the slices drawn.
    let drawn = r
        .render(&Scene::default(), &configs[0].settings())
        .unwrap()
        .drawn_slices;
    let g = drawn.div_ceil(4);
    let find = |m: &str| rows.iter().find(|x| x.method == m).unwrap().passes;
    // Early ray termination adds its mask updates (the scene composites front to back).
    let masks = |r: &Renderer| {
        let p = r.view().plan().unwrap();
        p.passes()
            .filter(|s| **s == mspp::plan::Pass::Terminate)
            .count() as u32
    };
    let m = masks(&r);
    assert_eq!(find("half-angle"), 2 * drawn + m);
    // The sphere's light buffer is about the image's size: eye and light passes share.
    let prefix = configs.iter().find(|c| c.label() == "mspp").unwrap();
    assert!(
        r.render(&Scene::default(), &prefix.settings())
            .unwrap()
            .fused
    );
    assert_eq!(find("mspp"), g + 1 + masks(&r));
    let paper = configs.iter().find(|c| c.label() == "mspp-paper").unwrap();
    r.render(&Scene::default(), &paper.settings()).unwrap();
    assert_eq!(find("mspp-paper"), 3 * g + masks(&r));
}

#[test]
fn tables_and_charts_come_out_of_rows() {
    let mut rows = Vec::new();
    for (method, spp, ms) in [
        ("half-angle", 1, 40.0),
        ("mspp", 4, 20.0),
        ("floor", 4, 10.0),
    ] {
        for &n in &[32u32, 64, 128, 256, 512] {
            rows.push(BenchRow {
                estimator: ShadowEstimator::Midpoint,
                integration: Integration::Point,
                method: method.into(),
                shadows: true,
                slices: n,
                spp,
                width: 128,
                height: 128,
                frames: 3,
                median_ms: ms * n as f64 / 512.0,
                p10_ms: 0.0,
                p90_ms: 0.0,
                passes: 1,
                draw_calls: 1,
                gpu_bytes: 1,
                psnr_db: (method != "floor").then_some(20.0 + n as f64 / 16.0),
                fragments: None,
                build_ms: None,
                light_bytes: None,
            });
        }
    }
    let t2 = mspp::bench::tables::table2(&rows);
    // MSPP m=4 at 512 slices: 40 / 20 = 2x here, against the paper's 41.70 / 10.62.
    assert!(
        t2.contains("| D | mspp | 4 |") && t2.contains("2.00 / 3.93"),
        "{t2}"
    );
    let sat = mspp::bench::tables::saturation(&rows);
    assert!(
        sat.contains("half-angle, mspp m=4"),
        "same errors share a row: {sat}"
    );
    let dir = std::env::temp_dir().join(format!("mspp-chart-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("c.png");
    mspp::bench::chart::speed_vs_accuracy(&rows, true, &p, "test").unwrap();
    let img = image::open(&p).unwrap();
    assert_eq!((img.width(), img.height()), (1000, 650));
    let front =
        mspp::bench::chart::pareto_front(&[(1.0, 10.0), (2.0, 5.0), (3.0, 20.0), (0.5, 1.0)]);
    assert_eq!(front, vec![(0.5, 1.0), (1.0, 10.0), (3.0, 20.0)]);
}

/// The integrations table reads fragments and fronts right: here a pre-integrated fragment costs
/// twice a point one, and the pre-integrated front reaches each PSNR in half the point front's
/// time (so it is 2x faster), except past the point front's best.
#[test]
fn integrations_table_compares_fronts_at_equal_psnr() {
    let mut rows = Vec::new();
    for (integration, ms_per_slice, db0) in [
        (Integration::Point, 0.1, 20.0),
        (Integration::Preintegrated, 0.2, 30.0),
    ] {
        for (k, n) in [32u32, 64, 128, 256].into_iter().enumerate() {
            rows.push(BenchRow {
                estimator: ShadowEstimator::Midpoint,
                integration,
                method: "half-angle".into(),
                shadows: false,
                slices: n,
                spp: 1,
                width: 64,
                height: 64,
                frames: 3,
                median_ms: ms_per_slice * n as f64,
                p10_ms: 0.0,
                p90_ms: 0.0,
                passes: 1,
                draw_calls: 1,
                gpu_bytes: 1,
                // Point: 20, 30, 40, 50 dB; pre-integrated 10 dB more at the same slices.
                psnr_db: Some(db0 + 10.0 * k as f64),
                fragments: Some(1000 * n as u64),
                build_ms: None,
                light_bytes: None,
            });
        }
    }
    // Pre-integrated at half the time per slice: it reaches each level at half point's time.
    for r in rows
        .iter_mut()
        .filter(|r| r.integration == Integration::Preintegrated)
    {
        r.median_ms *= 0.5;
        r.fragments = Some(r.fragments.unwrap() / 4);
    }
    let t = mspp::bench::tables::integrations(&rows);
    // ns per fragment: point 0.1 ms / 1000 = 100 ns; pre 0.1 / 250 = 400 ns; 4x; a quarter the
    // fragments.
    assert!(
        t.contains("| half-angle | off | 100.0 | 400.0 | 4.00 | 0.25 |"),
        "{t}"
    );
    // Pre-integrated at 40 dB: 6.4 ms; point reaches 40 dB at 12.8 ms: 2x.
    assert!(
        t.contains("| pre-integrated | 40.0 | 6.4 | 12.8 | 2.00x |"),
        "{t}"
    );
    assert!(
        t.contains("| pre-integrated | 60.0 | 25.6 | beyond its best (50.0 dB) | - |"),
        "{t}"
    );
    // Point at 40 dB (12.8 ms) against pre-integrated's 6.4 ms: 0.5x.
    assert!(t.contains("| point | 40.0 | 12.8 | 6.4 | 0.50x |"), "{t}");
    // One integration: nothing to compare.
    let one: Vec<_> = rows
        .iter()
        .filter(|r| r.integration == Integration::Point)
        .cloned()
        .collect();
    assert!(mspp::bench::tables::integrations(&one).is_empty());
}
