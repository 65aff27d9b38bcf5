//! The real binary in a real window under Xvfb: first frame, a mouse drag, screenshots before and
//! after, and a clean exit on request. Needs Xvfb, xdotool and ImageMagick (`scripts/setup.sh
//! --window` installs them); under CI their absence fails the test.

use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

fn have(tool: &str) -> bool {
    Command::new("sh")
        .args(["-c", &format!("command -v {tool}")])
        .stdout(Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
}

struct Kill(Child);
impl Drop for Kill {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn screenshot(display: &str, path: &std::path::Path) -> image::RgbImage {
    let ok = Command::new("import")
        .args(["-window", "root", path.to_str().unwrap()])
        .env("DISPLAY", display)
        .status()
        .expect("run import");
    assert!(ok.success(), "import failed");
    image::open(path).expect("screenshot").to_rgb8()
}

/// Pixels of the 3D view (right of the controls panel) that are not black.
fn lit_pixels(img: &image::RgbImage) -> usize {
    img.enumerate_pixels()
        .filter(|(x, y, p)| *x > 350 && *y < 700 && p.0.iter().any(|&c| c > 40))
        .count()
}

fn wait_until(limit: Duration, mut f: impl FnMut() -> bool) -> bool {
    let t = Instant::now();
    while t.elapsed() < limit {
        if f() {
            return true;
        }
        std::thread::sleep(Duration::from_millis(500));
    }
    false
}

#[test]
fn viewer_draws_follows_a_drag_and_quits() {
    if !(have("Xvfb") && have("xdotool") && have("import")) {
        assert!(
            std::env::var_os("CI").is_none(),
            "CI must have Xvfb, xdotool and ImageMagick"
        );
        eprintln!("skipping: Xvfb, xdotool or ImageMagick missing");
        return;
    }
    let display = format!(":{}", 90 + std::process::id() % 100);
    let _x = Kill(
        Command::new("Xvfb")
            .args([
                display.as_str(),
                "-screen",
                "0",
                "1280x800x24",
                "-nolisten",
                "tcp",
            ])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("start Xvfb"),
    );
    std::thread::sleep(Duration::from_secs(1));
    let xdg = std::env::temp_dir().join(format!("mspp-xdg-{}", std::process::id()));
    std::fs::create_dir_all(&xdg).unwrap();
    let frame_log = std::env::temp_dir().join(format!("mspp-frames-{}.log", std::process::id()));
    let mut app = Kill(
        Command::new(env!("CARGO_BIN_EXE_mspp"))
            .args(["view", "synth:blobs", "--synth-size", "48", "--log-frames"])
            .stderr(std::fs::File::create(&frame_log).unwrap())
            .env("DISPLAY", &display)
            .env_remove("WAYLAND_DISPLAY")
            .env("XDG_RUNTIME_DIR", &xdg)
            .spawn()
            .expect("start mspp view"),
    );
    let dir = std::env::temp_dir();
    let (a, b) = (dir.join("mspp-window-a.png"), dir.join("mspp-window-b.png"));
    // The first frame: the 3D view shows the volume.
    let mut first = None;
    assert!(
        wait_until(Duration::from_secs(90), || {
            let img = screenshot(&display, &a);
            let ok = lit_pixels(&img) > 500;
            first = Some(img);
            ok
        }),
        "no picture in the window"
    );
    let first = first.unwrap();
    // Still, the window draws nothing: no busy loop (a loop would draw ~10 frames a second here).
    let frames = || {
        std::fs::read_to_string(&frame_log)
            .unwrap_or_default()
            .lines()
            .filter(|l| l.starts_with("frame "))
            .count()
    };
    std::thread::sleep(Duration::from_secs(1));
    let before = frames();
    std::thread::sleep(Duration::from_secs(3));
    let idle = frames() - before;
    assert!(idle <= 2, "{idle} frames drawn in 3 idle seconds");
    // Drag across the 3D view: the camera orbits.
    let drag = Command::new("xdotool")
        .args([
            "mousemove",
            "760",
            "360",
            "mousedown",
            "1",
            "mousemove",
            "820",
            "360",
            "mousemove",
            "900",
            "370",
            "mousemove",
            "980",
            "380",
            "mouseup",
            "1",
        ])
        .env("DISPLAY", &display)
        .status()
        .expect("xdotool");
    assert!(drag.success());
    let mut changed = false;
    wait_until(Duration::from_secs(60), || {
        let img = screenshot(&display, &b);
        changed = lit_pixels(&img) > 500 && mspp::metrics::max_diff(&img, &first) > 30;
        changed
    });
    assert!(changed, "the picture did not change after the drag");
    // Quit on request: the process exits by itself, successfully.
    // No window manager under Xvfb: give the window the focus, then press q.
    let _ = Command::new("xdotool")
        .args([
            "search",
            "--name",
            "mspp",
            "windowfocus",
            "--sync",
            "key",
            "q",
        ])
        .env("DISPLAY", &display)
        .status();
    let mut status = None;
    wait_until(Duration::from_secs(30), || {
        status = app.0.try_wait().ok().flatten();
        status.is_some()
    });
    let status = status.expect("the viewer did not exit on 'q'");
    assert!(status.success(), "viewer exited with {status}");
}
