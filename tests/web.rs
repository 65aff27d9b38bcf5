//! The web build in a real browser: headless Chromium opens the page `scripts/web.sh build` made
//! (web/dist), served here on localhost, draws fixed scenes through the link's `png=1` hook on
//! its WebGPU adapter (SwiftShader), and the pictures are compared with the native lavapipe
//! render of the same options; the viewer itself draws a canvas a simulated drag changes.
//! Where the page or the browser is missing the tests say SKIPPED (and fail under CI, which
//! builds the page and installs Chromium: scripts/test.sh, scripts/setup.sh --web).

mod common;

use std::io::{BufRead, BufReader, Write};
use std::net::TcpListener;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use image::RgbImage;

/// A browser's frame against the native render of the same options: the two differ only in
/// their rasterisers' rounding (SwiftShader against lavapipe, f16/f32 blending alike), far below
/// what a method's error is (half-angle at 128 slices is 52 dB from the truth on this head).
const WEB_MIN_PSNR: f64 = 40.0;
/// How long a page may take to say what it was asked (SwiftShader draws 256 slices with shadows
/// at 128x128 in a few seconds; a cold start compiles the module first).
const PAGE_TIMEOUT: Duration = Duration::from_secs(180);

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The built page and the browser, or None (said; a failure under CI).
fn ready() -> Option<(PathBuf, PathBuf)> {
    let dist = root().join("web/dist");
    let browser = std::env::var_os("CHROMIUM")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("/usr/bin/chromium"));
    let why = if !dist.join("mspp_bg.wasm").exists() {
        "web/dist is not built (scripts/web.sh build)"
    } else if !browser.exists() {
        "no Chromium (scripts/setup.sh --web)"
    } else {
        return Some((dist, browser));
    };
    if std::env::var_os("CI").is_some() {
        panic!("CI is set but {why}");
    }
    let _ = writeln!(std::io::stderr(), "SKIPPED web test: {why}");
    None
}

/// The built page served here (its URL) and the browser, or None (said; a failure under CI).
fn page() -> Option<(String, PathBuf)> {
    ready().map(|(dist, browser)| (serve(&dist), browser))
}

/// Serves `dir` on a free localhost port, a thread per connection, and under `data/` the
/// volumes of ../shared/data/formats and tests/fixtures/formats; the URL's root.
fn serve(dir: &Path) -> String {
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let port = listener.local_addr().unwrap().port();
    let dir = dir.to_path_buf();
    std::thread::spawn(move || {
        for stream in listener.incoming().flatten() {
            let dir = dir.clone();
            std::thread::spawn(move || answer(stream, &dir));
        }
    });
    format!("http://127.0.0.1:{port}")
}

/// Where a served path's file is.
fn served(dir: &Path, path: &str) -> PathBuf {
    if let Some(p) = path.strip_prefix("data/fixtures/") {
        return root().join("tests/fixtures/formats").join(p);
    }
    if let Some(p) = path.strip_prefix("data/") {
        return root().join("../shared/data/formats").join(p);
    }
    dir.join(path)
}

/// One GET: the file under `dir` with its type, or 404.
fn answer(mut stream: std::net::TcpStream, dir: &Path) {
    let mut line = String::new();
    let mut reader = BufReader::new(stream.try_clone().unwrap());
    if reader.read_line(&mut line).is_err() {
        return;
    }
    // The headers are read and ignored.
    let mut h = String::new();
    while reader.read_line(&mut h).is_ok_and(|n| n > 2) {
        h.clear();
    }
    let path = line.split_whitespace().nth(1).unwrap_or("/");
    let path = path
        .split('?')
        .next()
        .unwrap_or("/")
        .trim_start_matches('/');
    let path = if path.is_empty() { "index.html" } else { path };
    let file = served(dir, path);
    let (status, body) = match (path.contains(".."), std::fs::read(&file)) {
        (false, Ok(b)) => ("200 OK", b),
        _ => ("404 Not Found", b"not found".to_vec()),
    };
    let kind = match file.extension().and_then(|e| e.to_str()) {
        Some("html") => "text/html",
        Some("js") => "text/javascript",
        Some("wasm") => "application/wasm",
        _ => "application/octet-stream",
    };
    let _ = write!(
        stream,
        "HTTP/1.1 {status}\r\nContent-Type: {kind}\r\nContent-Length: {}\r\nConnection: close\r\n\r\n",
        body.len()
    );
    let _ = stream.write_all(&body);
}

/// Opens `url` in headless Chromium and returns the page's console lines up to the first that
/// starts with one of `until`, `count` times; Err with what it said up to an `mspp-error:` line
/// or a timeout. The page draws on SwiftShader's WebGPU; its canvas is shown through Chromium's
/// Vulkan compositor (the default GL one has no swap buffer for a WebGPU canvas headless, and
/// loses the device at the first present).
fn console(browser: &Path, url: &str, until: &[&str]) -> Result<Vec<String>, String> {
    console_n(browser, url, until, 1, &WEBGPU)
}

/// What gives the page WebGPU (SwiftShader's, on a machine without a GPU) and shows its canvas
/// (see [`console`]).
const WEBGPU: [&str; 3] = [
    "--enable-unsafe-webgpu",
    "--use-angle=vulkan",
    "--enable-features=Vulkan,VulkanFromANGLE,DefaultANGLEVulkan",
];

/// [`console`] until `count` such lines, with `flags` for Chromium besides ([`WEBGPU`] for a
/// page with WebGPU).
fn console_n(
    browser: &Path,
    url: &str,
    until: &[&str],
    count: usize,
    flags: &[&str],
) -> Result<Vec<String>, String> {
    // One browser at a time: six headless Chromiums drawing on SwiftShader at once on two cores
    // starved the drop test past its timeout once (a page waiting 180 s for its second frame);
    // alone, each page takes seconds.
    static ONE_AT_A_TIME: std::sync::Mutex<()> = std::sync::Mutex::new(());
    let _turn = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let profile = common::tmp_in("mspp-web", &format!("profile-{}", rand_suffix()));
    let mut child = Command::new(browser)
        .args([
            "--headless=new",
            "--no-sandbox",
            "--enable-logging=stderr",
            "--v=0",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--disable-quic",
            "--window-size=800,600",
        ])
        .args(flags)
        .arg(format!("--user-data-dir={}", profile.display()))
        .arg(url)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start chromium");
    let (tx, rx) = mpsc::channel();
    let stderr = child.stderr.take().unwrap();
    std::thread::spawn(move || {
        for l in BufReader::new(stderr).lines().map_while(|l| l.ok()) {
            if tx.send(l).is_err() {
                return;
            }
        }
    });
    let start = Instant::now();
    let mut said = Vec::new();
    let outcome = loop {
        let left = PAGE_TIMEOUT.saturating_sub(start.elapsed());
        match rx.recv_timeout(left) {
            Ok(l) => {
                let Some(m) = page_line(&l) else { continue };
                said.push(m.clone());
                // An error the page says, or one the browser says for it (a trap in the module).
                if m.starts_with("mspp-error:") || m.starts_with("Uncaught") {
                    break Err(format!("the page failed: {m}"));
                }
                let done = said
                    .iter()
                    .filter(|m| until.iter().any(|u| m.starts_with(u)));
                if done.count() >= count {
                    break Ok(());
                }
            }
            Err(_) => {
                break Err(format!(
                    "no {until:?} within {PAGE_TIMEOUT:?}; said {said:?}"
                ))
            }
        }
    };
    let _ = child.kill();
    let _ = child.wait();
    let _ = std::fs::remove_dir_all(&profile);
    outcome.map(|_| said).map_err(|e| format!("{url}: {e}"))
}

fn rand_suffix() -> u128 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_nanos()
}

/// What the page said in a line of Chromium's log (`...:INFO:CONSOLE(1)] "text", source: ...`).
fn page_line(l: &str) -> Option<String> {
    let i = l.find(":CONSOLE")?;
    let rest = &l[i..];
    let a = rest.find("] \"")? + 3;
    let b = rest.rfind("\", source:")?;
    (b > a).then(|| rest[a..b].to_string())
}

/// The page's picture of `options` (render's flags as link parameters).
fn web_picture(browser: &Path, base: &str, options: &[(&str, &str)]) -> RgbImage {
    let query: Vec<String> = options.iter().map(|(k, v)| format!("{k}={v}")).collect();
    let url = format!("{base}/?png=1&{}", query.join("&"));
    let said = console(browser, &url, &["mspp-png:"]).unwrap();
    decode_png(said.last().unwrap(), "mspp-png:")
}

/// A console line `TAG` followed by a PNG data URL, decoded.
fn decode_png(line: &str, tag: &str) -> RgbImage {
    let data = line.trim_start_matches(tag);
    let b64 = data
        .strip_prefix("data:image/png;base64,")
        .expect("a PNG data URL");
    use base64::Engine;
    let bytes = base64::engine::general_purpose::STANDARD
        .decode(b64)
        .expect("base64");
    image::load_from_memory(&bytes).unwrap().to_rgb8()
}

/// `mspp render` of the same options on this machine's adapter (lavapipe).
fn native_picture(options: &[(&str, &str)]) -> RgbImage {
    let out = common::tmp_in("mspp-web", &format!("native-{}.png", rand_suffix()));
    let mut args = vec!["render".to_string()];
    for (k, v) in options {
        // The link's `volume=` is render's positional argument.
        if *k != "volume" {
            args.push(format!("--{k}"));
        }
        args.push(v.to_string());
    }
    args.push("--out".into());
    args.push(out.display().to_string());
    let refs: Vec<&str> = args.iter().map(String::as_str).collect();
    let (ok, _, err) = common::mspp(&refs);
    assert!(ok, "mspp render {args:?}: {err}");
    let img = image::open(&out).unwrap().to_rgb8();
    let _ = std::fs::remove_file(&out);
    img
}

#[test]
fn the_browser_draws_what_the_desktop_draws() {
    let Some((base, browser)) = page() else {
        return;
    };
    let common_opts = [
        ("size", "128x128"),
        ("slices", "128"),
        ("camera", "30,20,3"),
    ];
    let scenes: [(&str, &[(&str, &str)]); 5] = [
        (
            "view-aligned",
            &[("method", "view-aligned"), ("shadows", "off")],
        ),
        ("half-angle", &[("method", "half-angle"), ("shadows", "on")]),
        (
            "mspp m 4",
            &[("method", "mspp"), ("spp", "4"), ("shadows", "on")],
        ),
        (
            "mspp m 8",
            &[("method", "mspp"), ("spp", "8"), ("shadows", "on")],
        ),
        // Its light built by a compute pass into a 3D storage texture, read through a filter.
        (
            "light volume",
            &[("method", "light-volume"), ("shadows", "on")],
        ),
    ];
    let mut web = Vec::new();
    for (name, opts) in scenes {
        let all: Vec<(&str, &str)> = common_opts.iter().chain(opts.iter()).copied().collect();
        let w = web_picture(&browser, &base, &all);
        let n = native_picture(&all);
        common::assert_shows_something(&w);
        let p = mspp::metrics::psnr(&w, &n);
        eprintln!(
            "{name}: browser vs native {p:.1} dB, max {} levels",
            mspp::metrics::max_diff(&w, &n)
        );
        assert!(p >= WEB_MIN_PSNR, "{name}: browser vs native {p:.1} dB");
        web.push(w);
    }
    // MSPP is half-angle's shadow "without loss" in the browser too.
    for (i, m) in [(2, 4), (3, 8)] {
        let d = mspp::metrics::max_diff(&web[1], &web[i]);
        eprintln!("browser: MSPP m = {m} vs half-angle, max {d} levels");
        assert!(
            d <= common::SAME_MODEL_MAX_DIFF,
            "browser: MSPP m = {m} differs from half-angle by {d} levels"
        );
    }
}

#[test]
fn a_bad_link_says_one_error() {
    let Some((base, browser)) = page() else {
        return;
    };
    let url = format!("{base}/?png=1&slices=banana");
    let err = console(&browser, &url, &["mspp-png:"]).expect_err("a bad link drew a picture");
    let errors = err.matches("mspp-error:").count();
    assert!(errors == 1 && err.contains("banana"), "{err}");
}

#[test]
fn files_the_link_names_open_in_the_browser() {
    // Volumes fetched by the page (bytes, mounted in memory, read by the desktop's readers):
    // NIfTI (gzip), NRRD, MetaImage, and an RLE DICOM series named file by file.
    let Some(data) = common::shared_data() else {
        return;
    };
    let Some((base, browser)) = page() else {
        return;
    };
    let series = root().join("tests/fixtures/formats/dcm_ct_rle");
    let mut names: Vec<String> = std::fs::read_dir(&series)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    let series_link: Vec<String> = names
        .iter()
        .map(|n| format!("data/fixtures/dcm_ct_rle/{n}"))
        .collect();
    let shared = data.join("formats");
    let cases = [
        (
            "data/mrbrain.nii.gz".to_string(),
            shared.join("mrbrain.nii.gz"),
        ),
        ("data/mrbrain.nrrd".to_string(), shared.join("mrbrain.nrrd")),
        ("data/mrbrain.mha".to_string(), shared.join("mrbrain.mha")),
        (series_link.join(","), series.clone()),
    ];
    for (link, file) in cases {
        let file = file.display().to_string();
        let opts = [
            ("size", "96x96"),
            ("slices", "96"),
            ("shadows", "on"),
            ("camera", "40,25,3"),
        ];
        let mut web_opts = opts.to_vec();
        web_opts.push(("volume", &link));
        let w = web_picture(&browser, &base, &web_opts);
        let mut native_opts = opts.to_vec();
        native_opts.push(("volume", &file));
        let n = native_picture(&native_opts);
        common::assert_shows_something(&w);
        let p = mspp::metrics::psnr(&w, &n);
        eprintln!("{file}: browser vs native {p:.1} dB");
        assert!(p >= WEB_MIN_PSNR, "{file}: browser vs native {p:.1} dB");
    }
    // What the web build does not decode is one error, not a trap: JPEG 2000 (see dicom/codec.rs).
    let j2k = root().join("tests/fixtures/formats/dcm_ct_j2k");
    let mut link: Vec<String> = std::fs::read_dir(&j2k)
        .unwrap()
        .flatten()
        .map(|e| {
            format!(
                "data/fixtures/dcm_ct_j2k/{}",
                e.file_name().to_string_lossy()
            )
        })
        .collect();
    link.sort();
    let url = format!("{base}/?png=1&size=32x32&volume={}", link.join(","));
    let err = console(&browser, &url, &["mspp-png:"]).expect_err("JPEG 2000 drew a picture");
    assert!(
        err.contains("mspp-error:") && err.contains("JPEG 2000"),
        "{err}"
    );
}

/// The `ui_test` hook's two pictures of the viewer's canvas (before and after what it does).
fn ui_shots(browser: &Path, url: &str) -> (RgbImage, RgbImage) {
    let said = console_n(browser, url, &["mspp-ui-png:"], 2, &WEBGPU).unwrap();
    let mut shots = said
        .iter()
        .filter(|l| l.starts_with("mspp-ui-png:"))
        .map(|l| decode_png(l, "mspp-ui-png:"));
    (shots.next().unwrap(), shots.next().unwrap())
}

/// The canvas's right half: the 3D view beside the panel.
fn view_half(img: &RgbImage) -> RgbImage {
    let (w, h) = img.dimensions();
    image::imageops::crop_imm(img, w / 2, 0, w / 2, h).to_image()
}

#[test]
fn the_viewer_draws_and_a_drag_turns_it() {
    let Some((base, browser)) = page() else {
        return;
    };
    let (before, after) = ui_shots(&browser, &format!("{base}/?ui_test=1"));
    // The right half is the 3D view: the head, lit, on its background.
    let (v0, v1) = (view_half(&before), view_half(&after));
    common::assert_shows_something(&v0);
    let lit = v0.pixels().filter(|p| p.0.iter().any(|&c| c > 40)).count();
    assert!(
        lit * 20 > (v0.width() * v0.height()) as usize,
        "the 3D view shows almost nothing: {lit} lit pixels"
    );
    // The panel's text: many grey levels on the left.
    let panel = image::imageops::crop_imm(&before, 0, 0, before.width() / 3, before.height());
    let levels: std::collections::BTreeSet<u8> =
        panel.to_image().pixels().map(|p| p.0[0]).collect();
    assert!(
        levels.len() > 20,
        "the panel draws {} grey levels",
        levels.len()
    );
    let d = mspp::metrics::psnr(&v0, &v1);
    eprintln!("the 3D view before and after the drag: {d:.1} dB apart, {lit} lit pixels");
    assert!(d < 30.0, "the drag did not turn the view ({d:.1} dB apart)");
}

#[test]
fn a_browser_without_webgpu_is_told_why() {
    // No WebGPU (Chromium's is behind a flag on Linux): wgpu falls back to WebGL2, which the
    // light passes cannot run on; one error.
    let Some((base, browser)) = page() else {
        return;
    };
    let url = format!("{base}/?png=1&size=32x32");
    let flags = ["--enable-unsafe-swiftshader"];
    let err =
        console_n(&browser, &url, &["mspp-png:"], 1, &flags).expect_err("WebGL2 drew a picture");
    assert_eq!(err.matches("mspp-error:").count(), 1, "{err}");
    assert!(err.contains("WebGL2, not WebGPU"), "{err}");
}

#[test]
fn a_file_dropped_on_the_page_opens() {
    // A person drags a NIfTI file onto the page: the page reads it, the panel's loader opens it
    // and the 3D view shows the new volume (the MR brain's NIfTI copy after the embedded head).
    if common::shared_data().is_none() {
        return;
    }
    let Some((base, browser)) = page() else {
        return;
    };
    let url = format!("{base}/?ui_test=1&drop=data/mrbrain.nii.gz&slices=128");
    let (before, after) = ui_shots(&browser, &url);
    common::assert_shows_something(&view_half(&after));
    let d = mspp::metrics::psnr(&view_half(&before), &view_half(&after));
    eprintln!("the 3D view before and after the drop: {d:.1} dB apart");
    assert!(d < 30.0, "the dropped file did not open ({d:.1} dB apart)");
}
