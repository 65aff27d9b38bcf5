//! The frame plan on the CPU (no GPU): pass and draw counts of every method, which passes share a
//! render pass, what each pass reads and writes, and where the final light sits.

use mspp::model::caps::{DeviceCaps, LightFormat};
use mspp::plan::{
    fuse_passes, keeps, FramePlan, LayerRef, LightRef, Pass, PlanInput, ShadowLayout, Step,
};
use mspp::{LightPrecision, Method, MsppVariant, RenderSettings};

mod common;

use common::{LAVAPIPE, SMALL};

fn settings(method: Method, variant: MsppVariant, m: u32) -> RenderSettings {
    RenderSettings {
        method,
        variant,
        spp: m,
        light_precision: LightPrecision::Auto,
        terminate: false,
        ..RenderSettings::default()
    }
}

fn input(method: Method, variant: MsppVariant, shadows: bool, n: u32, m: u32) -> PlanInput {
    input_with(settings(method, variant, m), shadows, n)
}

/// A plan's input for these settings, checked against lavapipe's caps as a frame checks them.
fn input_with(s: RenderSettings, shadows: bool, n: u32) -> PlanInput {
    PlanInput {
        settings: s.check(&LAVAPIPE).unwrap(),
        shadows,
        slices: n,
        image: [128, 128],
        light: [121, 150],
        front_to_back: false,
        footprint: [0, 0, 128, 128],
        seeded: false,
        blurred: false,
    }
}

fn plan(i: PlanInput) -> FramePlan {
    FramePlan::new(&LAVAPIPE, &i).unwrap()
}

/// The light volume has no light buffers and no light passes: its eye is one view-aligned pass
/// (or one rays pass, which masks nothing), and its build, where planned, comes first.
#[test]
fn the_light_volume_plans_one_eye_pass_and_its_build_first() {
    use mspp::model::settings::LightVolumeEye;
    for eye in [LightVolumeEye::Slices, LightVolumeEye::Rays] {
        let s = RenderSettings {
            method: Method::LightVolume,
            light_volume_eye: eye,
            terminate: true,
            ..RenderSettings::default()
        };
        let mut i = input_with(s, true, 256);
        i.front_to_back = true;
        let p = plan(i);
        assert!(p.shadow.is_none() && !p.builds_light(), "{eye:?}");
        let want = match eye {
            LightVolumeEye::Slices => (p.pass_count() >= 1, p.terminate),
            LightVolumeEye::Rays => (p.steps == [Step::Pass(Pass::Rays)], false),
        };
        assert!(want.0 && p.terminate == want.1, "{eye:?}: {:?}", p.steps);
        let built = p.clone().building_light();
        assert!(
            built.builds_light() && built.steps[0] == Step::BuildLight,
            "{eye:?}"
        );
        assert_eq!(
            built.pass_count(),
            p.pass_count(),
            "a build is no render pass"
        );
    }
}

#[test]
fn pass_and_draw_counts_follow_the_algorithms() {
    use Method::*;
    use MsppVariant::*;
    for n in [1, 2, 7, 50, 100, 257] {
        let p = plan(input(ViewAligned, Prefix, true, n, 1));
        assert_eq!((p.pass_count(), p.draw_count(), p.shadow), (1, 1, None));
        let p = plan(input(HalfAngle, Prefix, true, n, 1));
        assert_eq!((p.pass_count(), p.draw_count()), (2 * n, 2 * n));
        let p = plan(input(HalfAngle, Prefix, false, n, 1));
        assert_eq!((p.pass_count(), p.draw_count()), (n, n));
        for m in [1, 3, 4, 7, 8, 16, 32] {
            let g = n.div_ceil(m.min(n));
            let p = plan(input(Mspp, Paper, true, n, m));
            assert_eq!(
                (p.pass_count(), p.draw_count()),
                (3 * g, 3 * g),
                "paper n={n} m={m}"
            );
            let p = plan(input(Mspp, Prefix, false, n, m));
            assert_eq!(
                (p.pass_count(), p.draw_count()),
                (g, g),
                "no shadows n={n} m={m}"
            );
            let p = plan(input(Mspp, Prefix, true, n, m));
            let m_used = m.min(n);
            let shared = m_used <= 7;
            assert_eq!(p.shadow.unwrap().layout.shared(), shared, "n={n} m={m}");
            if shared {
                // Group 0's light pass, G - 1 shared passes, the last eye pass.
                assert_eq!(
                    (p.pass_count(), p.draw_count()),
                    (g + 1, 2 * g),
                    "n={n} m={m}"
                );
            } else {
                // Packed layers (m > 8) seed each light pass but the first with a draw; one
                // slice per layer seeds by copies.
                let seeds = if m_used > 8 { g - 1 } else { 0 };
                assert_eq!(
                    (p.pass_count(), p.draw_count()),
                    (2 * g, 2 * g + seeds),
                    "n={n} m={m}"
                );
            }
            let p = plan(input(Floor, Prefix, true, n, m));
            assert_eq!((p.pass_count(), p.draw_count()), (2, 2));
        }
    }
    // Nothing visible: one clearing pass and no light, whatever the method.
    for method in [ViewAligned, HalfAngle, Mspp, Floor] {
        let p = plan(input(method, Prefix, true, 0, 4));
        assert_eq!(p.steps, vec![Step::Pass(Pass::Clear)]);
        assert_eq!(
            (p.pass_count(), p.draw_count(), p.final_light),
            (1, 0, None)
        );
    }
}

#[test]
fn the_first_eye_pass_clears_and_no_other() {
    for (method, variant) in [
        (Method::ViewAligned, MsppVariant::Prefix),
        (Method::HalfAngle, MsppVariant::Prefix),
        (Method::Mspp, MsppVariant::Prefix),
        (Method::Mspp, MsppVariant::Paper),
        (Method::Floor, MsppVariant::Prefix),
    ] {
        for shadows in [true, false] {
            for m in [1, 4, 16] {
                let p = plan(input(method, variant, shadows, 37, m));
                let clears: Vec<bool> = p
                    .passes()
                    .filter_map(|s| match s {
                        Pass::Eye { clear, .. } => Some(*clear),
                        Pass::EyeAndLight { clear_eye, .. } => Some(*clear_eye),
                        _ => None,
                    })
                    .collect();
                assert!(clears[0], "{method:?} {variant:?} m={m}");
                assert!(
                    clears[1..].iter().all(|c| !c),
                    "{method:?} {variant:?} m={m}"
                );
            }
        }
    }
}

/// Each slice is drawn exactly once from the eye and, with shadows, once from the light, in order.
#[test]
fn every_slice_is_drawn_once_from_each_side_in_order() {
    for (method, variant) in [
        (Method::HalfAngle, MsppVariant::Prefix),
        (Method::Mspp, MsppVariant::Prefix),
        (Method::Mspp, MsppVariant::Paper),
    ] {
        for m in [1, 2, 5, 7, 8, 9, 32] {
            let n = 53;
            let p = plan(input(method, variant, true, n, m));
            let (mut eye, mut light) = (Vec::new(), Vec::new());
            for pass in p.passes() {
                match pass {
                    Pass::Eye { slices, .. } => eye.extend(slices.clone()),
                    Pass::Light { slices, .. } => light.extend(slices.clone()),
                    Pass::EyeAndLight {
                        eye: e, light: l, ..
                    } => {
                        eye.extend(e.clone());
                        light.extend(l.clone());
                    }
                    _ => {}
                }
            }
            let all: Vec<u32> = (0..n).collect();
            assert_eq!(eye, all, "{method:?} {variant:?} m={m}");
            assert_eq!(light, all, "{method:?} {variant:?} m={m}");
        }
    }
}

/// No pass reads a light set it writes, and a slice's eye pass comes after the light pass that
/// lights it: the hazards a reordering would bring.
#[test]
fn no_pass_reads_what_it_writes_and_light_comes_before_its_eye_pass() {
    for variant in [MsppVariant::Prefix, MsppVariant::Paper] {
        for m in [1, 3, 6, 7, 8, 12, 32] {
            let p = plan(input(Method::Mspp, variant, true, 40, m));
            let mut lit = 0; // slices whose light pass has run
            for s in &p.steps {
                let Step::Pass(pass) = s else { continue };
                match pass {
                    Pass::Light {
                        into,
                        reads,
                        slices,
                        ..
                    } => {
                        if let Some((a, b)) = reads {
                            assert!(a != into && b != into, "m={m}: {pass:?}");
                        }
                        lit = slices.end;
                    }
                    Pass::Eye { slices, .. } => assert!(slices.end <= lit, "m={m}: {pass:?}"),
                    Pass::EyeAndLight {
                        eye,
                        eye_reads,
                        light_into,
                        light_reads,
                        light,
                        ..
                    } => {
                        assert!(eye.end <= lit, "m={m}: {pass:?}");
                        for (a, b) in [eye_reads.unwrap(), light_reads.unwrap()] {
                            assert!(a != *light_into && b != *light_into, "m={m}: {pass:?}");
                        }
                        lit = light.end;
                    }
                    Pass::Fold { into, reads, .. } => {
                        let (a, b) = reads.unwrap();
                        assert!(a != *into && b != *into, "m={m}: {pass:?}");
                    }
                    Pass::Clear | Pass::Terminate | Pass::Seed { .. } => {}
                    Pass::Rays => panic!("m={m}: the light volume's rays in an MSPP plan"),
                }
            }
        }
    }
}

#[test]
fn seeds_copy_the_last_layer_of_the_other_set_into_every_layer() {
    let p = plan(input(Method::Mspp, MsppVariant::Prefix, true, 12, 4));
    assert_eq!(
        p.shadow.unwrap().layout,
        ShadowLayout::PrefixLayered { shared: true }
    );
    let copies: Vec<_> = p
        .steps
        .iter()
        .filter_map(|s| match s {
            Step::Copy { from, to } => Some((*from, *to)),
            _ => None,
        })
        .collect();
    // Two seeded groups of 5 layers each: set 0's layer 4 into set 1, then back.
    assert_eq!(copies.len(), 10);
    for (i, (from, to)) in copies.iter().enumerate() {
        let (a, b) = if i < 5 { (0, 1) } else { (1, 0) };
        assert_eq!(*from, LayerRef { set: a, layer: 4 });
        assert_eq!(
            *to,
            LayerRef {
                set: b,
                layer: i as u32 % 5
            }
        );
    }
    assert_eq!(p.copy_count(), 10);
}

#[test]
fn the_final_light_is_where_the_last_pass_left_it() {
    let at = |set, layer, component| {
        Some(LightRef {
            set,
            layer,
            component,
        })
    };
    let fl = |method, variant, n, m| plan(input(method, variant, true, n, m)).final_light;
    assert_eq!(
        fl(Method::HalfAngle, MsppVariant::Prefix, 9, 1),
        at(0, 0, 0)
    );
    // prefix, one slice per layer: 10 slices in groups of 4 end in set 0 (group 2) after 2 slices.
    assert_eq!(fl(Method::Mspp, MsppVariant::Prefix, 10, 4), at(0, 2, 0));
    assert_eq!(fl(Method::Mspp, MsppVariant::Prefix, 8, 4), at(1, 4, 0));
    // Packed: 4 slices per texel; 21 slices in groups of 16 end in set 1 after 5: channel 4.
    assert_eq!(fl(Method::Mspp, MsppVariant::Prefix, 21, 16), at(1, 1, 0));
    assert_eq!(fl(Method::Mspp, MsppVariant::Prefix, 32, 16), at(1, 3, 3));
    // paper: the last fold writes attenuation 1 + (groups % 2).
    assert_eq!(fl(Method::Mspp, MsppVariant::Paper, 12, 4), at(2, 0, 0));
    assert_eq!(fl(Method::Mspp, MsppVariant::Paper, 8, 4), at(1, 0, 0));
    // The floor writes every slice into set 0 in one pass (an even group count included: it
    // never writes set 1).
    assert_eq!(fl(Method::Floor, MsppVariant::Prefix, 8, 4), at(0, 4, 0));
    assert_eq!(fl(Method::Floor, MsppVariant::Prefix, 40, 16), at(0, 3, 3));
    // The last pass writes where the final light is said to be.
    for (method, variant) in [
        (Method::HalfAngle, MsppVariant::Prefix),
        (Method::Mspp, MsppVariant::Prefix),
        (Method::Mspp, MsppVariant::Paper),
        (Method::Floor, MsppVariant::Prefix),
    ] {
        for (n, m) in [(8, 4), (10, 4), (9, 3), (33, 16), (5, 32)] {
            let p = plan(input(method, variant, true, n, m));
            let written = p
                .passes()
                .filter_map(|s| match s {
                    Pass::Light { into, .. }
                        if !matches!(p.shadow.unwrap().layout, ShadowLayout::Paper { .. }) =>
                    {
                        Some(*into)
                    }
                    Pass::EyeAndLight { light_into, .. } => Some(*light_into),
                    Pass::Fold { into, .. } => Some(*into),
                    _ => None,
                })
                .last();
            assert_eq!(
                written,
                p.final_light.map(|l| l.set),
                "{method:?} {variant:?} n={n} m={m}"
            );
        }
    }
}

#[test]
fn layouts_follow_the_device() {
    let layout = |caps: &DeviceCaps, variant, m| {
        FramePlan::new(caps, &input(Method::Mspp, variant, true, 64, m))
            .unwrap()
            .shadow
            .unwrap()
    };
    // lavapipe: f32 light buffers; 8 single-channel attachments, 7 beside the eye buffer.
    let s = layout(&LAVAPIPE, MsppVariant::Prefix, 7);
    assert_eq!(
        (s.layout, s.format),
        (
            ShadowLayout::PrefixLayered { shared: true },
            LightFormat::Float32
        )
    );
    assert_eq!(s.layout.layers(7), 8);
    assert_eq!(s.layout.attachments(7), 7);
    assert_eq!(
        layout(&LAVAPIPE, MsppVariant::Prefix, 8).layout,
        ShadowLayout::PrefixLayered { shared: false }
    );
    assert_eq!(
        layout(&LAVAPIPE, MsppVariant::Prefix, 9).layout,
        ShadowLayout::PrefixPacked
    );
    assert_eq!(
        layout(&LAVAPIPE, MsppVariant::Paper, 8).layout,
        ShadowLayout::Paper { channels: 1 }
    );
    assert_eq!(
        layout(&LAVAPIPE, MsppVariant::Paper, 9).layout,
        ShadowLayout::Paper { channels: 4 }
    );
    // 32 bytes per sample: f16, 8 single-channel attachments (16 bytes) but only 4 RGBA ones;
    // the f16 eye buffer (8 bytes) beside m f16 layers fits for m <= 7.
    let s = layout(&SMALL, MsppVariant::Prefix, 7);
    assert_eq!(
        (s.layout, s.format),
        (
            ShadowLayout::PrefixLayered { shared: true },
            LightFormat::Float16
        )
    );
    assert_eq!(LightPrecision::Auto.max_spp(&SMALL).unwrap(), 16);
    assert_eq!(LightPrecision::Auto.max_spp(&LAVAPIPE).unwrap(), 32);
    assert!(LightPrecision::Float32.max_spp(&SMALL).is_err());
    // f32 light buffers on a device that cannot blend them: refused by the one check, before
    // anything is planned.
    let f32_light = RenderSettings {
        light_precision: LightPrecision::Float32,
        ..settings(Method::Mspp, MsppVariant::Prefix, 4)
    };
    assert!(f32_light.check(&SMALL).is_err());
    assert!(f32_light.check(&LAVAPIPE).is_ok());
}

#[test]
fn eye_and_light_passes_share_only_where_the_shared_size_stays_small() {
    // The bench's scene: 128x128 image, 121x150 light buffer.
    assert!(fuse_passes([128, 128], [121, 150], 6, true));
    // A small volume in a large window: the light textures would grow 21-fold.
    assert!(!fuse_passes([800, 600], [150, 150], 6, true));
    // A large volume in a small image: the eye buffer grows instead, at most 4-fold.
    assert!(fuse_passes([128, 128], [250, 250], 6, true));
    assert!(!fuse_passes([400, 32], [32, 400], 6, true));
    // No room for the eye buffer beside the light attachments, or nothing to attach.
    assert!(!fuse_passes([128, 128], [121, 150], 6, false));
    assert!(!fuse_passes([128, 128], [121, 150], 0, true));
    let big = plan(PlanInput {
        image: [800, 600],
        light: [150, 150],
        ..input(Method::Mspp, MsppVariant::Prefix, true, 64, 4)
    });
    assert_eq!(
        big.shadow.unwrap().layout,
        ShadowLayout::PrefixLayered { shared: false }
    );
}

#[test]
fn light_textures_are_kept_while_they_hold_the_frame_and_are_not_too_large() {
    assert!(keeps([128, 128], [128, 128], true));
    assert!(keeps([144, 160], [128, 150], false));
    assert!(
        !keeps([144, 160], [128, 150], true),
        "shared passes need one size"
    );
    assert!(!keeps([128, 128], [129, 64], false), "too narrow");
    assert!(
        !keeps([512, 512], [128, 256], false),
        "more than 4 times the area"
    );
    assert!(keeps([512, 512], [256, 256], false));
}

#[test]
fn early_termination_updates_the_mask_every_few_slices_front_to_back_only() {
    use mspp::plan::TERMINATE_EVERY;
    let t = TERMINATE_EVERY;
    let with = |method, variant, n, m, ftb| {
        let s = RenderSettings {
            terminate: true,
            ..settings(method, variant, m)
        };
        plan(PlanInput {
            front_to_back: ftb,
            ..input_with(s, true, n)
        })
    };
    let masks = |p: &FramePlan| p.passes().filter(|s| **s == Pass::Terminate).count() as u32;
    for (method, variant) in [
        (Method::ViewAligned, MsppVariant::Prefix),
        (Method::HalfAngle, MsppVariant::Prefix),
        (Method::Mspp, MsppVariant::Prefix),
        (Method::Mspp, MsppVariant::Paper),
    ] {
        for m in [1, 4, 7, 8, 16] {
            let n = 10 * t + 3;
            let p = with(method, variant, n, m, true);
            assert!(p.terminate, "{method:?} {variant:?} m={m}");
            // A mask after every t slices (or the group that reaches them), never after the last.
            let per = match method {
                Method::Mspp => t.div_ceil(m.min(t)) * m.min(t),
                _ => t,
            };
            assert_eq!(masks(&p), (n - 1) / per, "{method:?} {variant:?} m={m}");
            let last = p.passes().last().unwrap();
            assert!(*last != Pass::Terminate);
            // Back to front, nothing is opaque until the end: no masks, no depth attachment.
            let b = with(method, variant, n, m, false);
            assert!(!b.terminate && masks(&b) == 0);
        }
    }
    // View-aligned draws its slices in chunks of t between masks.
    let p = with(Method::ViewAligned, MsppVariant::Prefix, 3 * t, 1, true);
    let eyes: Vec<_> = p
        .passes()
        .filter_map(|s| match s {
            Pass::Eye { slices, clear, .. } => Some((slices.clone(), *clear)),
            _ => None,
        })
        .collect();
    assert_eq!(
        eyes,
        vec![(0..t, true), (t..2 * t, false), (2 * t..3 * t, false)]
    );
    assert_eq!((p.pass_count(), p.draw_count()), (5, 5));
    // The floor measures fill alone; few slices are not worth a mask.
    assert!(!with(Method::Floor, MsppVariant::Prefix, 10 * t, 4, true).terminate);
    // Nothing of the volume on screen: no mask to update (and no draw the plan does not count).
    let on = RenderSettings {
        terminate: true,
        ..settings(Method::Mspp, MsppVariant::Prefix, 4)
    };
    let p = plan(PlanInput {
        front_to_back: true,
        footprint: [40, 10, 40, 90],
        ..input_with(on, true, 10 * t)
    });
    assert!(!p.terminate && masks(&p) == 0);
    assert!(!with(Method::HalfAngle, MsppVariant::Prefix, t, 1, true).terminate);
}

/// A frame lit by an incoming map (a slab behind others): the sets its first passes read start
/// from the map, one full-screen draw each, before anything else; what cleared them to full
/// light builds on the seed instead; the rest of the frame is unchanged.
#[test]
fn a_seeded_frame_starts_its_light_from_the_incoming_map() {
    for (method, variant, m, seeds) in [
        (Method::HalfAngle, MsppVariant::Prefix, 1, vec![0]),
        (Method::Mspp, MsppVariant::Prefix, 4, vec![0]),
        (Method::Mspp, MsppVariant::Prefix, 3, vec![0]),
        (Method::Mspp, MsppVariant::Prefix, 12, vec![0, 1]),
        (Method::Mspp, MsppVariant::Paper, 4, vec![1]),
    ] {
        let plain = plan(input(method, variant, true, 20, m));
        let p = plan(PlanInput {
            seeded: true,
            ..input(method, variant, true, 20, m)
        });
        let what = format!("{method:?} {variant:?} m={m}");
        let layout = p.shadow.unwrap().layout;
        // Every seeded set's layers hold the seed before anything reads them: the seed pass
        // writes the attached ones, copies of an attached one the rest.
        let lead: Vec<&Step> = p
            .steps
            .iter()
            .take_while(|s| matches!(s, Step::Pass(Pass::Seed { .. }) | Step::Copy { .. }))
            .collect();
        let seeded: Vec<usize> = lead
            .iter()
            .filter_map(|s| match s {
                Step::Pass(Pass::Seed { into, .. }) => Some(*into),
                _ => None,
            })
            .collect();
        assert_eq!(seeded, seeds, "{what}");
        for &set in &seeds {
            for layer in 0..layout.first_attached() {
                assert!(
                    lead.iter().any(|s| matches!(s, Step::Copy { from, to }
                        if from.set == set && to.set == set && to.layer == layer
                            && from.layer >= layout.first_attached())),
                    "{what}: layer {layer} of set {set} is never seeded"
                );
            }
        }
        let copies = seeds.len() as u32 * layout.first_attached();
        assert_eq!(
            p.pass_count(),
            plain.pass_count() + seeds.len() as u32,
            "{what}"
        );
        assert_eq!(
            p.draw_count(),
            plain.draw_count() + seeds.len() as u32,
            "{what}"
        );
        assert_eq!(p.copy_count(), plain.copy_count() + copies, "{what}");
        let first_light = p.passes().find_map(|x| match x {
            Pass::Light { clear, into, .. } => Some((*clear, *into)),
            _ => None,
        });
        let paper = variant == MsppVariant::Paper;
        // Paper clears its per-slice buffers (set 0) every pass; the others build on the seed.
        assert_eq!(first_light, Some((paper, 0)), "{what}");
        assert!(
            p.passes()
                .all(|x| !matches!(x, Pass::Fold { first: true, .. })),
            "{what}: a fold starts from full light"
        );
        assert_eq!(p.final_light, plain.final_light, "{what}");
    }
    // Without shadows there is no light to seed.
    let p = plan(PlanInput {
        seeded: true,
        ..input(Method::Mspp, MsppVariant::Prefix, false, 20, 4)
    });
    assert!(p.passes().all(|x| !matches!(x, Pass::Seed { .. })));
}

/// Soft shadows (issue 21): the light is blurred between slices (half-angle) or between groups
/// of m (MSPP, both variants): a blur into the blur buffers and a blurred seed
/// back, after every light step but the last; the light pass after a blurred seed builds on
/// it; a packed set's eye pass finds the blurred light where it reads the light reaching its first
/// slice; layered sets' seed layer takes a copy; no pass reads what it writes.
#[test]
fn soft_shadows_blur_between_slices_and_groups() {
    use mspp::plan::SeedFrom;
    for (method, variant, m) in [
        (Method::HalfAngle, MsppVariant::Prefix, 1),
        (Method::Mspp, MsppVariant::Prefix, 4),
        (Method::Mspp, MsppVariant::Prefix, 8),
        (Method::Mspp, MsppVariant::Prefix, 12),
        (Method::Mspp, MsppVariant::Paper, 4),
    ] {
        let n = 40;
        let hard = plan(input(method, variant, true, n, m));
        let p = plan(PlanInput {
            blurred: true,
            ..input(method, variant, true, n, m)
        });
        let what = format!("{method:?} {variant:?} m={m}");
        let sp = p.shadow.unwrap();
        assert!(sp.blurred && !hard.shadow.unwrap().blurred, "{what}");
        assert_eq!(
            sp.sets(),
            hard.shadow.unwrap().sets(),
            "{what}: no set more"
        );
        let steps = n.div_ceil(m) - 1;
        let packed = sp.layout == ShadowLayout::PrefixPacked;
        let blur_x = p.blur_count();
        let seeds = p
            .passes()
            .filter(|x| {
                matches!(
                    x,
                    Pass::Seed {
                        from: SeedFrom::Blurred,
                        ..
                    }
                )
            })
            .count() as u32;
        assert_eq!(blur_x, steps, "{what}");
        assert_eq!(seeds, steps + packed as u32 * steps, "{what}");
        assert_eq!(p.final_light, hard.final_light, "{what}");
        // Read before written: a blurred seed follows its blur; a light pass after a blurred
        // seed does not clear it.
        let mut since_blur = false;
        let mut seeded = false;
        for st in &p.steps {
            let pass = match st {
                Step::Pass(pass) => pass,
                Step::Blur { from } => {
                    assert!(*from < sp.sets(), "{what}");
                    since_blur = true;
                    continue;
                }
                Step::Copy { .. } => continue,
                Step::BuildLight => panic!("{what}: a light volume's build in a sliced plan"),
            };
            match pass {
                Pass::Seed {
                    from: SeedFrom::Blurred,
                    ..
                } => {
                    assert!(since_blur, "{what}: a blurred seed without its blur");
                    seeded = true;
                }
                Pass::Light { clear, .. } => {
                    if seeded {
                        assert!(!clear || matches!(variant, MsppVariant::Paper), "{what}");
                    }
                    seeded = false;
                    since_blur = false;
                }
                _ => {}
            }
        }
    }
}

#[test]
fn a_browsers_default_limits_reach_these_slices_per_pass() {
    // WebGPU's defaults (a browser may give no more): 8 attachments, 32 bytes per sample. RGBA
    // light attachments hold 4 slices each: f16 (8 bytes) fits 4 of them, f32 (16 bytes) 2.
    // SwiftShader in headless Chromium gives 128 bytes: 8 attachments of either.
    let web = |bytes| DeviceCaps {
        max_color_attachments: 8,
        max_color_attachment_bytes_per_sample: bytes,
        max_texture_2d: 8192,
        max_texture_3d: 2048,
        float32_blendable: true,
        float32_filterable: true,
        timestamps: false,
    };
    let reach = |bytes, f| web(bytes).max_spp_at(f);
    assert_eq!(reach(32, LightFormat::Float16), 16);
    assert_eq!(reach(32, LightFormat::Float32), 8);
    assert_eq!(reach(128, LightFormat::Float16), 32);
    assert_eq!(reach(128, LightFormat::Float32), 32);
}
