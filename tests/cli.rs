//! `mspp render` end to end: the flags later checks rely on, and one clear error line for bad input.

use std::path::PathBuf;
use std::process::Command;

mod common;

use common::{error_line, has_gpu, mspp};

fn tmp(name: &str) -> PathBuf {
    common::tmp_in("mspp-cli", name)
}

#[test]
fn renders_every_method_to_png() {
    if !has_gpu() {
        return;
    }
    for method in ["view-aligned", "half-angle", "mspp", "reference"] {
        let out = tmp(&format!("{method}.png"));
        let (ok, stdout, stderr) = mspp(&[
            "render",
            "synth:sphere",
            "--synth-size",
            "24",
            "--size",
            "48x32",
            "--slices",
            "32",
            "--method",
            method,
            "--stats",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(ok, "{method}: {stderr}");
        let img = image::open(&out).unwrap().to_rgb8();
        assert_eq!(img.dimensions(), (48, 32));
        assert!(
            img.pixels().any(|p| p.0 != [0, 0, 0]),
            "{method}: blank image"
        );
        if method != "reference" {
            assert!(stdout.contains("passes:"), "{stdout}");
        }
    }
    // The embedded default, and a shared file named in the open-scivis convention.
    let out = tmp("default.png");
    let (ok, _, stderr) = mspp(&["render", "--size", "40x30", "--out", out.to_str().unwrap()]);
    assert!(ok, "{stderr}");
}

/// A successful run from a plain shell (no XDG_RUNTIME_DIR, as cron or ssh give) says nothing on
/// stderr; negative numbers in value ranges (a CT window in HU) are values, not flags.
#[test]
fn a_plain_shell_render_is_quiet_and_takes_negative_ranges() {
    if !has_gpu() {
        return;
    }
    let raw = tmp("hu_4x4x4_uint16.raw");
    std::fs::write(
        &raw,
        (0..64u16)
            .flat_map(|v| (v * 50).to_le_bytes())
            .collect::<Vec<u8>>(),
    )
    .unwrap();
    let out = tmp("plain.png");
    let run = |args: &[&str]| {
        Command::new(env!("CARGO_BIN_EXE_mspp"))
            .args(args)
            .env("MSPP_ADAPTER", "cpu")
            .env_remove("XDG_RUNTIME_DIR")
            .env_remove("NODEVICE_SELECT")
            .output()
            .expect("run mspp")
    };
    for args in [
        vec![
            "render",
            "synth:sphere",
            "--synth-size",
            "16",
            "--size",
            "24x24",
        ],
        vec![
            "render",
            raw.to_str().unwrap(),
            "--range",
            "-1000,2000",
            "--size",
            "24x24",
        ],
    ] {
        let mut a = args.clone();
        a.extend(["--out", out.to_str().unwrap()]);
        let o = run(&a);
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert!(o.status.success(), "{args:?}: {stderr}");
        assert_eq!(stderr, "", "{args:?}: a successful run printed on stderr");
    }
}

#[test]
fn bad_input_gets_one_error_line_and_nonzero_exit() {
    let gpu = has_gpu();
    let wrong_size = tmp("w_4x4x4_uint8.raw");
    std::fs::write(&wrong_size, [0u8; 10]).unwrap();
    let nan = tmp("n_2x1x1_float32.raw");
    std::fs::write(
        &nan,
        [1.0f32, f32::NAN]
            .iter()
            .flat_map(|f| f.to_le_bytes())
            .collect::<Vec<u8>>(),
    )
    .unwrap();
    let wide = tmp("wide_4200x1x1_uint8.raw");
    std::fs::write(&wide, vec![7u8; 4200]).unwrap();
    let out = tmp("x.png");
    let o = out.to_str().unwrap();
    let mut cases: Vec<(Vec<&str>, &str)> = vec![
        (
            vec![wrong_size.to_str().unwrap()],
            "has 10 bytes but 4x4x4 uint8 voxels need 64 bytes",
        ),
        (vec![nan.to_str().unwrap()], "is NaN"),
        (
            vec![wrong_size.to_str().unwrap(), "--dims", "0x4x4"],
            "at least 1",
        ),
        (
            vec![wrong_size.to_str().unwrap(), "--dtype", "int7"],
            "unknown voxel type",
        ),
        (vec!["synth:nope"], "unknown synthetic volume"),
        (
            vec!["synth:sphere", "--downsample", "0"],
            "--downsample must be at least 1",
        ),
        (
            vec!["synth:sphere", "--tf", "nope"],
            "unknown transfer-function preset",
        ),
        (vec!["synth:sphere", "--size", "0x10"], "image size 0x10"),
        (
            vec!["synth:sphere", "--shading", "1.5"],
            "shading 1.5 must be in [0, 1]",
        ),
        (
            vec!["synth:sphere", "--shading", "-0.1"],
            "shading -0.1 must be in [0, 1]",
        ),
        (
            vec!["synth:sphere", "--shading", "nan"],
            "shading NaN must be in [0, 1]",
        ),
        (
            vec!["synth:sphere", "--soft-shadows", "-1"],
            "soft-shadows -1 must be a finite spread >= 0",
        ),
        (
            vec!["synth:sphere", "--soft-shadows", "NaN"],
            "soft-shadows NaN must be a finite spread",
        ),
        (
            vec!["synth:sphere", "--soft-shadows", "inf"],
            "soft-shadows inf must be a finite spread",
        ),
        (
            vec!["synth:sphere", "--shading", "x"],
            "invalid value 'x' for '--shading",
        ),
    ];
    if gpu {
        cases.extend([
            (
                vec!["synth:sphere", "--slices", "0"],
                "slice count 0 is out of range",
            ),
            (
                vec!["synth:sphere", "--slices", "100000"],
                "slice count 100000 is out of range",
            ),
            (
                vec!["synth:sphere", "--spp", "0"],
                "slices per pass 0 is out of range",
            ),
            (
                vec!["synth:sphere", "--spp", "33"],
                "slices per pass 33 is out of range",
            ),
            (
                vec!["synth:sphere", "--light-res", "0"],
                "light-buffer size 0",
            ),
            (vec![wide.to_str().unwrap()], "try --downsample"),
        ]);
    }
    for (args, want) in cases {
        let mut a = vec!["render"];
        a.extend(args.iter());
        a.extend(["--size", "32x32", "--out", o]);
        if let Some(i) = a.iter().rposition(|x| *x == "--size") {
            // keep a case's own --size (it comes first)
            if a.iter().filter(|x| **x == "--size").count() > 1 {
                a.drain(i..i + 2);
            }
        }
        let (ok, _, stderr) = mspp(&a);
        assert!(!ok, "{args:?} must fail");
        let line = error_line(&stderr);
        assert!(line.contains(want), "{args:?}: got '{line}', want '{want}'");
        assert!(!stderr.contains("panicked"), "{args:?} panicked: {stderr}");
    }
    if gpu {
        // The suggested fix works: 4200 voxels wide, halved, fits lavapipe's 4096 limit.
        let (ok, _, stderr) = mspp(&[
            "render",
            wide.to_str().unwrap(),
            "--downsample",
            "2",
            "--slices",
            "64",
            "--size",
            "16x16",
            "--out",
            o,
        ]);
        assert!(ok, "{stderr}");
    }
}

/// `mspp info`: one `key: value` line per header fact (issue 12), nothing on stderr, and a
/// negative `--range` taken as a range, not a flag.
#[test]
fn info_prints_the_header_facts() {
    let fx = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/formats");
    let cases: &[(&str, &[&str], &[&str])] = &[
        (
            "dcm_ct_oblique",
            &[],
            &[
                "format: DICOM",
                "dims: 11x9x7",
                "type: uint16",
                "spacing: 0.6, 0.7, 2",
                "rescale: slope 1, intercept -1024",
                "physical range: -1024..1199",
                "modality: CT",
                "units: Hounsfield",
                "orientation: (0.866025, 0.5, 0) (-0.5, 0.866025, 0) (0, 0, 1)",
                "origin: -20, 15, -8",
                "compression: explicit VR little endian (uncompressed)",
            ],
        ),
        (
            "dcm_ct_j2k",
            &["--range", "-1000,2000"],
            &[
                "compression: JPEG 2000 lossless",
                "mapped to 0..1: -1000..2000",
                "type: int16",
            ],
        ),
        (
            "nii_pair_be.hdr",
            &[],
            &[
                "format: NIfTI-1",
                "type: uint8",
                "spacing: 1, 1, 1.2",
                "space: RAS (sform)",
            ],
        ),
        (
            "nii_i16_slope.nii.gz",
            &[],
            &["rescale: slope 0.5, intercept -100", "compression: gzip"],
        ),
        (
            "nrrd_i16_big_gzip.nrrd",
            &["--spacing", "1,2,3"],
            &[
                "format: NRRD",
                "type: int16",
                "spacing: 1, 2, 3",
                "origin: 10, -5, 3",
            ],
        ),
        (
            "mha_i16_zlib.mha",
            &["--hu"],
            &[
                "format: MetaImage",
                "compression: zlib",
                "units: Hounsfield",
                "modality: CT",
            ],
        ),
        (
            "tif_u16_lzw.tif",
            &[],
            &["format: TIFF", "compression: LZW"],
        ),
        (
            "nii_4d.nii.gz",
            &[],
            &["note: a 4-D file of 2 volumes: the first is shown"],
        ),
    ];
    for (file, extra, want) in cases {
        let path = fx.join(file);
        let mut args = vec!["info", path.to_str().unwrap()];
        args.extend_from_slice(extra);
        let (ok, stdout, stderr) = mspp(&args);
        assert!(ok, "{file}: {stderr}");
        assert!(stderr.is_empty(), "{file}: stderr {stderr:?}");
        for w in *want {
            assert!(
                stdout.lines().any(|l| l == *w),
                "{file}: no line {w:?} in\n{stdout}"
            );
        }
    }
    let jxl = fx.join("dcm_ct_jpegxl");
    let (ok, _, stderr) = mspp(&["info", jxl.to_str().unwrap()]);
    assert!(!ok);
    assert!(error_line(&stderr).contains("JPEG XL lossless, has no decoder here"));
}

/// `mspp info` on every file of `../shared/data/formats` (skipped where the folder is absent,
/// never under CI): the facts their headers give (checked against the headers by hand).
#[test]
fn info_prints_the_shared_files_facts() {
    let Some(d) = common::shared_data() else {
        return;
    };
    let d = d.join("formats");
    let mri = [
        "dims: 128x128x84",
        "type: uint8",
        "spacing: 1, 1, 1",
        "physical range: 0..202",
    ];
    let ct = [
        "dims: 256x256x108",
        "spacing: 0.957, 0.957, 1.5",
        "physical range: -1024..2986",
    ];
    let cases: &[(&str, &[&str], &[&str])] = &[
        (
            "mrbrain.mha",
            &mri,
            &["format: MetaImage", "compression: none", "space: RAI"],
        ),
        (
            "mrbrain.mhd",
            &mri,
            &["format: MetaImage", "compression: zlib"],
        ),
        (
            "mrbrain.nii.gz",
            &mri,
            &["format: NIfTI-1", "compression: gzip"],
        ),
        ("mrbrain.nrrd", &mri, &["format: NRRD", "compression: gzip"]),
        (
            "mrbrain_detached.nhdr",
            &mri,
            &["format: NRRD", "compression: gzip"],
        ),
        ("mrbrain.tif", &mri, &["format: TIFF", "compression: none"]),
        (
            "cranium_ct_dicom",
            &ct,
            &[
                "format: DICOM",
                "type: uint16",
                "rescale: slope 1, intercept -1024",
                "units: Hounsfield",
                "modality: CT",
                "other series: 0",
            ],
        ),
        (
            "cranium_ct_hu.nii.gz",
            &ct,
            &[
                "format: NIfTI-1",
                "type: int16",
                "units: as stored",
                "space: RAS (sform)",
            ],
        ),
    ];
    for (file, common, own) in cases {
        let path = d.join(file);
        let (ok, stdout, stderr) = mspp(&["info", path.to_str().unwrap()]);
        assert!(ok && stderr.is_empty(), "{file}: {stderr}");
        for w in common.iter().chain(own.iter()) {
            assert!(
                stdout.lines().any(|l| l == *w),
                "{file}: no {w:?} in\n{stdout}"
            );
        }
    }
}

/// A 4-D NIfTI renders its first volume and says so on stderr, in one `note:` line.
#[test]
fn a_4d_file_renders_its_first_volume_with_a_note() {
    if !has_gpu() {
        return;
    }
    let f = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/formats/nii_4d.nii.gz");
    let out = tmp("4d.png");
    let (ok, _, stderr) = mspp(&[
        "render",
        f.to_str().unwrap(),
        "--size",
        "32x32",
        "--slices",
        "16",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(ok, "{stderr}");
    let notes: Vec<&str> = stderr.lines().filter(|l| l.starts_with("note: ")).collect();
    assert_eq!(
        notes,
        ["note: a 4-D file of 2 volumes: the first is shown"],
        "{stderr}"
    );
    assert!(out.exists());
}

/// Bad cuts (issue 20): malformed numbers, a zero normal, a crop pair out of order or outside
/// 0..1, a seventh plane, both crop forms at once: one error line naming the option, a non-zero
/// exit, and no picture written.
#[test]
fn bad_cuts_get_one_error_line_naming_the_option() {
    let seven: Vec<&str> = (0..7)
        .flat_map(|_| ["--clip", "0.5,0.5,0.5,1,0,0"])
        .collect();
    let cases: Vec<(Vec<&str>, &str, &str)> = vec![
        (vec!["--crop", "0,1,0,1,0"], "--crop", "6 comma-separated"),
        (vec!["--crop", "0,1,0,x,0,1"], "--crop", "numbers"),
        (vec!["--crop", "0.5,0.5,0,1,0,1"], "--crop", "keeps nothing"),
        (vec!["--crop", "0,1,0.8,0.2,0,1"], "--crop", "crop y"),
        (vec!["--crop", "0,1.5,0,1,0,1"], "--crop", "within 0..1"),
        (vec!["--crop", "-0.1,1,0,1,0,1"], "--crop", "within 0..1"),
        (
            vec!["--crop-voxels", "0,80,0,10,0,10"],
            "--crop-voxels",
            "within 0..1",
        ),
        (
            vec!["--crop", "0,1,0,1,0,1", "--crop-voxels", "0,8,0,8,0,8"],
            "--crop-voxels",
            "not both",
        ),
        (vec!["--clip", "0.5,0.5,0.5,0,0,0"], "--clip", "zero"),
        (vec!["--clip", "1,2,3"], "--clip", "6 comma-separated"),
        (vec!["--clip", "0.5,0.5,nan,1,0,0"], "--clip", "finite"),
        (seven, "--clip", "seventh"),
    ];
    for (k, (flags, option, want)) in cases.into_iter().enumerate() {
        let out = tmp(&format!("cut-{k}.png"));
        let _ = std::fs::remove_file(&out);
        let mut a = vec![
            "render",
            "synth:sphere",
            "--synth-size",
            "16",
            "--size",
            "16x16",
        ];
        a.extend(flags.iter());
        a.extend(["--out", out.to_str().unwrap()]);
        let (ok, _, stderr) = mspp(&a);
        assert!(!ok, "{flags:?} must fail");
        let line = error_line(&stderr);
        assert!(
            line.contains(option) && line.contains(want),
            "{flags:?}: got '{line}', want '{option}' and '{want}'"
        );
        assert!(!out.exists(), "{flags:?}: a picture was written");
    }
}

/// A cut from the command line renders (and one saved beside a TF is used, unless the flags
/// give another).
#[test]
fn cuts_from_the_command_line_and_from_a_saved_tf() {
    if !has_gpu() {
        return;
    }
    let run = |extra: &[&str], name: &str| {
        let out = tmp(name);
        let mut a = vec![
            "render",
            "synth:sphere",
            "--synth-size",
            "24",
            "--size",
            "32x32",
            "--slices",
            "64",
        ];
        a.extend(extra);
        a.extend(["--out", out.to_str().unwrap()]);
        let (ok, _, stderr) = mspp(&a);
        assert!(ok, "{extra:?}: {stderr}");
        assert_eq!(stderr, "", "{extra:?}: a successful run printed on stderr");
        image::open(&out).unwrap().to_rgb8()
    };
    let whole = run(&[], "cut-whole.png");
    let crop = run(&["--crop", "0,0.5,0,1,0,1"], "cut-crop.png");
    let voxels = run(&["--crop-voxels", "0,12,0,24,0,24"], "cut-voxels.png");
    let clip = run(&["--clip", "0.5,0.5,0.5,-1,0,0"], "cut-clip.png");
    assert_ne!(whole, crop);
    assert_eq!(crop, voxels, "12 of 24 voxels is half");
    // A plane at x = 0.5 keeping x < 0.5 is that crop, but for rounding where the plane's
    // cut and the light buffer's fit are computed apart from the crop's.
    let d = mspp::metrics::max_diff(&crop, &clip);
    assert!(d <= 3, "a plane where the crop ends: {d} levels apart");
    let cut = mspp::model::cut::Cut::new([0.0, 0.5, 0.0, 1.0, 0.0, 1.0], &[]).unwrap();
    let tf = tmp("cut-tf.json");
    let gray = mspp::TransferFunction::preset("synthetic").unwrap();
    std::fs::write(
        &tf,
        mspp::model::transfer::TfFile::to_json(&gray, Some(&cut)),
    )
    .unwrap();
    let tfs = tf.to_str().unwrap();
    assert_eq!(run(&["--tf", "synthetic"], "cut-preset.png"), whole);
    assert_eq!(
        run(&["--tf", tfs], "cut-saved.png"),
        crop,
        "the saved cut is used"
    );
    assert_eq!(
        run(&["--tf", tfs, "--crop", "0,1,0,1,0,1"], "cut-flag.png"),
        whole,
        "flags win over the saved cut"
    );
}

/// `mspp pictures` (scripts/same-pictures.sh's) draws each line as `render` draws its flags: the
/// same picture, a fingerprint line per scene in the list's order, a scene line that asks for a
/// file of its own refused, and the command kept out of `--help`.
#[test]
fn pictures_draws_each_scene_as_render_does() {
    let (ok, help, _) = mspp(&["--help"]);
    assert!(ok && !help.contains("pictures"), "hidden: {help}");
    if !has_gpu() {
        return;
    }
    let flags = [
        "synth:blobs --synth-size 16 --tf synthetic --size 24x20 --method mspp --slices 16 --spp 2",
        "synth:blobs --synth-size 16 --size 24x20 --method view-aligned --slices 16 --shadows off",
    ];
    let list = tmp("scenes.txt");
    let text = format!("# a comment\n\nlit\t{}\nunlit\t{}\n", flags[0], flags[1]);
    std::fs::write(&list, text).unwrap();
    let (out, dir) = (tmp("fingerprints.txt"), tmp("pictures"));
    let (ok, _, err) = mspp(&[
        "pictures",
        list.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--dir",
        dir.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    let lines: Vec<Vec<String>> = std::fs::read_to_string(&out)
        .unwrap()
        .lines()
        .map(|l| l.split('\t').map(String::from).collect())
        .collect();
    assert_eq!(lines.len(), 2, "{lines:?}");
    for (l, key) in lines.iter().zip(["lit", "unlit"]) {
        assert_eq!(l.len(), 4, "{l:?}");
        assert_eq!(l[0], key);
        assert!(l[1].len() == 16 && l[1] != "0".repeat(16), "{l:?}");
        assert!(
            l[3].starts_with("passes=") && l[3].contains(" draws="),
            "{l:?}"
        );
    }
    // Without shadows there is no attenuation image to hash.
    assert_ne!(lines[0][2], "0".repeat(16));
    assert_eq!(lines[1][2], "0".repeat(16));
    for (i, f) in flags.iter().enumerate() {
        let png = tmp(&format!("render-{i}.png"));
        let mut args: Vec<&str> = vec!["render"];
        args.extend(f.split(' '));
        args.extend(["--out", png.to_str().unwrap()]);
        let (ok, _, err) = mspp(&args);
        assert!(ok, "{err}");
        let a = image::open(&png).unwrap().to_rgb8();
        let b = image::open(dir.join(format!("{i:04}.png")))
            .unwrap()
            .to_rgb8();
        assert!(a == b, "scene {i}: pictures' picture differs from render's");
    }
    std::fs::write(&list, format!("x\t{} --out y.png\n", flags[0])).unwrap();
    let (ok, _, err) = mspp(&[
        "pictures",
        list.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(!ok);
    let line = error_line(&err);
    assert!(
        line.contains(":1: x") && line.contains("--out has no place"),
        "{line}"
    );
}
