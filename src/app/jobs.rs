//! The viewer's background work, off the UI thread: loading a volume file (with the bytes read so
//! far), and the CPU ground truth on one worker thread where a newer request cancels the one
//! running, so at most one runs and the picture it finishes belongs to the latest request.
//! A browser's page has one thread: there a load runs on it after the frame that says so (the
//! page waits for it) and the ground truth and the recorder are not offered (see
//! `Platform::threads`). Which of the two runs is the build's (`std::thread` cannot start a
//! thread in wasm32), so it is chosen here by `cfg`.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicU32, AtomicU64, AtomicUsize, Ordering};
use std::sync::mpsc::{channel, Receiver, TryRecvError};
use std::sync::{Arc, Condvar, Mutex};
use std::thread::JoinHandle;

use crate::error::Result;
use crate::render::key::PictureKey;
use crate::session::{ContentCheck, Source};
use crate::volume::formats;
use crate::volume::Volume;

/// Runs `f` on a thread of its own named `name`; in a browser, on the page's thread once a frame
/// has shown that it began (the page then waits for it).
#[cfg(not(target_arch = "wasm32"))]
fn run_apart(name: &str, f: impl FnOnce() + Send + 'static) {
    std::thread::Builder::new()
        .name(name.into())
        .spawn(f)
        .unwrap_or_else(|e| panic!("spawn the {name} thread: {e}"));
}

#[cfg(target_arch = "wasm32")]
fn run_apart(_name: &str, f: impl FnOnce() + 'static) {
    use wasm_bindgen::JsCast;
    /// Long enough for the frame that says "loading" to be drawn first.
    const AFTER_MS: i32 = 50;
    let f = wasm_bindgen::closure::Closure::once_into_js(f);
    let started = web_sys::window().and_then(|w| {
        w.set_timeout_with_callback_and_timeout_and_arguments_0(f.unchecked_ref(), AFTER_MS)
            .ok()
    });
    if started.is_none() {
        // No window to wait on (a worker): nothing else could run it.
        let _ = f
            .unchecked_ref::<js_sys::Function>()
            .call0(&wasm_bindgen::JsValue::NULL);
    }
}

/// Called from a worker when it has something for the UI (the window wakes its event loop).
pub type Waker = Arc<dyn Fn() + Send + Sync>;

/// The one result a worker thread sends, once it is there; a thread that ended without one
/// (it panicked) is an error naming `who`.
fn one_result<T>(rx: &Receiver<Result<T>>, who: &str) -> Option<Result<T>> {
    match rx.try_recv() {
        Ok(r) => Some(r),
        Err(TryRecvError::Empty) => None,
        Err(TryRecvError::Disconnected) => Some(Err(crate::Error::Gpu(format!(
            "{who} thread ended without a result"
        )))),
    }
}

/// A volume file loading on its own thread (in a web page: in a worker, see
/// [`super::worker`]). Dropping it cancels the load: its result is not waited for (a page's
/// worker is stopped; a desktop thread finishes into a closed channel).
pub struct Loader {
    pub path: PathBuf,
    read: Arc<AtomicU64>,
    total: u64,
    rx: Receiver<Result<Volume>>,
    #[cfg(target_arch = "wasm32")]
    _worker: Option<super::worker::WorkerLoad>,
}

impl Loader {
    /// Starts reading what `source` names (a file's bytes counted for the progress bar), and
    /// checks it against `check` where a session saw it (hashing off the UI thread).
    pub fn start(source: Source, check: Option<ContentCheck>, waker: Waker) -> Loader {
        let (tx, rx) = channel();
        let read = Arc::new(AtomicU64::new(0));
        let path = PathBuf::from(source.path.clone().unwrap_or_default());
        let total = formats::total_bytes(&path);
        // A page's file decodes in a worker (the embedded and synthetic volumes are made in
        // place: nothing to read).
        #[cfg(target_arch = "wasm32")]
        if total > 0 {
            let w = waker.clone();
            let worker = super::worker::WorkerLoad::start(&source, tx.clone(), move || w());
            let worker = worker.map_err(|e| {
                let _ = tx.send(Err(e));
            });
            return Loader {
                path,
                read,
                total: 0,
                rx,
                _worker: worker.ok(),
            };
        }
        let counter = read.clone();
        run_apart("mspp loader", move || {
            let what = source.path.clone().unwrap_or_else(|| "(embedded)".into());
            let res = source
                .open(None, Some(&counter))
                .and_then(|v| match &check {
                    Some(c) => c.verify(&v, &what).map(|_| v),
                    None => Ok(v),
                });
            let _ = tx.send(res);
            waker();
        });
        Loader {
            path,
            read,
            total,
            rx,
            #[cfg(target_arch = "wasm32")]
            _worker: None,
        }
    }

    /// 0..1 of the file read so far, where it is counted (not in a page's worker).
    pub fn progress(&self) -> Option<f32> {
        (self.total > 0).then(|| self.read.load(Ordering::Relaxed) as f32 / self.total as f32)
    }

    /// The result, once there.
    pub fn poll(&self) -> Option<Result<Volume>> {
        one_result(&self.rx, "the loader")
    }
}

/// One ground truth to compute.
#[cfg_attr(target_arch = "wasm32", allow(dead_code))]
struct TruthRequest {
    key: PictureKey,
    volume: Arc<Volume>,
    /// The layers the views draw over it (the key's volume count changes with them).
    layers: Vec<crate::model::layers::Layer>,
}

/// How many ground truths were started, finished and cancelled (for tests and the stats).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct JobCounts {
    pub started: u64,
    pub finished: u64,
    pub cancelled: u64,
}

#[derive(Default)]
struct WorkerState {
    pending: Option<TruthRequest>,
    /// The running job's cancel flag.
    running: Option<Arc<AtomicBool>>,
    counts: JobCounts,
    shutdown: bool,
    /// Jobs wait before their first pixel while held (tests: a job then runs for as long as the
    /// test needs, whatever the machine's speed, and only a cancel or a release lets it go).
    held: bool,
}

/// The ground-truth worker: one thread, the newest request wins.
pub struct TruthWorker {
    state: Arc<(Mutex<WorkerState>, Condvar)>,
    done: Arc<AtomicUsize>,
    results: Receiver<(PictureKey, image::RgbImage)>,
    thread: Option<JoinHandle<()>>,
    /// The latest request's key.
    wanted: Option<PictureKey>,
}

impl TruthWorker {
    pub fn new(waker: Waker) -> TruthWorker {
        let state: Arc<(Mutex<WorkerState>, Condvar)> = Arc::default();
        let done = Arc::new(AtomicUsize::new(0));
        let (tx, results) = channel();
        let (st, counter) = (state.clone(), done.clone());
        let thread = Self::start_thread(st, counter, tx, waker);
        TruthWorker {
            state,
            done,
            results,
            thread,
            wanted: None,
        }
    }

    /// No thread in a browser: nothing is computed there (the panel says why).
    #[cfg(target_arch = "wasm32")]
    fn start_thread(
        _: Arc<(Mutex<WorkerState>, Condvar)>,
        _: Arc<AtomicUsize>,
        _: std::sync::mpsc::Sender<(PictureKey, image::RgbImage)>,
        _: Waker,
    ) -> Option<JoinHandle<()>> {
        None
    }

    #[cfg(not(target_arch = "wasm32"))]
    fn start_thread(
        st: Arc<(Mutex<WorkerState>, Condvar)>,
        counter: Arc<AtomicUsize>,
        tx: std::sync::mpsc::Sender<(PictureKey, image::RgbImage)>,
        waker: Waker,
    ) -> Option<JoinHandle<()>> {
        let thread = std::thread::Builder::new()
            .name("mspp ground truth".into())
            .spawn(move || loop {
                let (req, cancel) = {
                    let (lock, cv) = &*st;
                    let mut s = lock.lock().unwrap();
                    while s.pending.is_none() && !s.shutdown {
                        s = cv.wait(s).unwrap();
                    }
                    if s.shutdown {
                        return;
                    }
                    let cancel = Arc::new(AtomicBool::new(false));
                    s.running = Some(cancel.clone());
                    s.counts.started += 1;
                    (s.pending.take().unwrap(), cancel)
                };
                {
                    let (lock, cv) = &*st;
                    let mut s = lock.lock().unwrap();
                    while s.held && !s.shutdown && !cancel.load(Ordering::Relaxed) {
                        s = cv.wait(s).unwrap();
                    }
                }
                counter.store(0, Ordering::Relaxed);
                let [w, h] = req.key.size;
                let job = crate::reference::Job {
                    done: Some(&counter),
                    cancel: Some(&cancel),
                };
                // The viewer's scenes come from its own controls, always within the model's
                // ranges; one that is not draws no truth (as a cancelled one).
                let img = req.key.scene.check().ok().and_then(|scene| {
                    crate::reference::render_layers(
                        &req.volume,
                        &req.key.tf,
                        &req.layers,
                        &scene,
                        (w, h),
                        crate::reference::Fineness::default(),
                        &job,
                    )
                });
                {
                    let mut s = st.0.lock().unwrap();
                    s.running = None;
                    match &img {
                        Some(_) => s.counts.finished += 1,
                        None => s.counts.cancelled += 1,
                    }
                }
                if let Some(img) = img {
                    let _ = tx.send((req.key, img.to_rgb8()));
                    waker();
                }
            })
            .expect("spawn the ground-truth thread");
        Some(thread)
    }

    /// Asks for the ground truth of `key` with `layers` over `volume` (nothing happens when it
    /// is the latest request already): a job still running for an older key is cancelled, a
    /// pending one replaced.
    pub fn request(
        &mut self,
        key: PictureKey,
        volume: Arc<Volume>,
        layers: &[crate::model::layers::Layer],
    ) {
        if self.wanted.as_ref() == Some(&key) {
            return;
        }
        self.wanted = Some(key.clone());
        let (lock, cv) = &*self.state;
        let mut s = lock.lock().unwrap();
        if let Some(c) = &s.running {
            c.store(true, Ordering::Relaxed);
        }
        s.pending = Some(TruthRequest {
            key,
            volume,
            layers: layers.to_vec(),
        });
        cv.notify_all();
    }

    /// Holds jobs before their first pixel, or lets them go (see `WorkerState::held`).
    pub fn hold(&self, held: bool) {
        let (lock, cv) = &*self.state;
        lock.lock().unwrap().held = held;
        cv.notify_all();
    }

    /// Drops whatever is asked for or running (the view no longer compares with the truth).
    pub fn cancel(&mut self) {
        self.wanted = None;
        let (lock, cv) = &*self.state;
        let mut s = lock.lock().unwrap();
        s.pending = None;
        if let Some(c) = &s.running {
            c.store(true, Ordering::Relaxed);
        }
        cv.notify_all();
    }

    /// A finished ground truth of the latest request; older ones are dropped.
    pub fn poll(&mut self) -> Option<(PictureKey, image::RgbImage)> {
        let mut out = None;
        while let Ok((key, img)) = self.results.try_recv() {
            if self.wanted.as_ref() == Some(&key) {
                out = Some((key, img));
            }
        }
        out
    }

    /// Whether a job is pending or running.
    pub fn busy(&self) -> bool {
        let s = self.state.0.lock().unwrap();
        s.pending.is_some() || s.running.is_some()
    }

    /// 0..1 of the running job's pixels, while one runs.
    pub fn progress(&self, pixels: usize) -> Option<f32> {
        self.busy()
            .then(|| self.done.load(Ordering::Relaxed) as f32 / pixels.max(1) as f32)
    }

    pub fn counts(&self) -> JobCounts {
        self.state.0.lock().unwrap().counts
    }

    /// The latest request's key.
    pub fn wanted(&self) -> Option<&PictureKey> {
        self.wanted.as_ref()
    }
}

impl Drop for TruthWorker {
    fn drop(&mut self) {
        {
            let mut s = self.state.0.lock().unwrap();
            s.shutdown = true;
            s.pending = None;
            if let Some(c) = &s.running {
                c.store(true, Ordering::Relaxed);
            }
        }
        self.state.1.notify_all();
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// A turntable movie being recorded on its own thread (its own renderer on the viewer's device,
/// so the window keeps drawing), with its progress and a cancel.
pub struct Recorder {
    pub out: PathBuf,
    done: Arc<AtomicU32>,
    total: u32,
    cancel: Arc<AtomicBool>,
    rx: Receiver<Result<u32>>,
}

/// What a recording draws: the viewer's scene as it is when "record" is pressed.
pub struct Recording {
    pub ctx: crate::gpu::GpuContext,
    pub volume: Arc<Volume>,
    pub tf: crate::model::transfer::TransferFunction,
    /// The layers over the volume, as the viewer draws them.
    pub layers: Vec<crate::model::layers::Layer>,
    pub scene: crate::model::scene::Scene,
    pub settings: crate::model::settings::RenderSettings,
    pub size: (u32, u32),
    pub turntable: crate::movie::Turntable,
    pub out: PathBuf,
}

impl Recorder {
    pub fn start(job: Recording, waker: Waker) -> Recorder {
        let (tx, rx) = channel();
        let done = Arc::new(AtomicU32::new(0));
        let cancel = Arc::new(AtomicBool::new(false));
        let (d, c, out, total) = (
            done.clone(),
            cancel.clone(),
            job.out.clone(),
            job.turntable.frames,
        );
        run_apart("mspp recorder", move || {
            let run = || -> Result<u32> {
                let (w, h) = job.size;
                let mut r = crate::render::Renderer::new(job.ctx, w, h)?;
                r.set_volume(&job.volume)?;
                r.set_transfer_function(&job.tf);
                r.set_layers(job.layers.clone())?;
                let frames = crate::movie::Frames {
                    renderer: Some((&mut r, job.settings)),
                    volume: &job.volume,
                    tf: &job.tf,
                    layers: &job.layers,
                    size: job.size,
                };
                crate::movie::record(frames, &job.scene, &job.turntable, &job.out, &mut |k| {
                    d.store(k, Ordering::Relaxed);
                    waker();
                    !c.load(Ordering::Relaxed)
                })
            };
            let _ = tx.send(run());
            waker();
        });
        Recorder {
            out,
            done,
            total,
            cancel,
            rx,
        }
    }

    /// Frames written so far, of how many.
    pub fn progress(&self) -> (u32, u32) {
        (self.done.load(Ordering::Relaxed), self.total)
    }

    /// Stops after the frame being drawn (what was written stays).
    pub fn cancel(&self) {
        self.cancel.store(true, Ordering::Relaxed);
    }

    pub fn cancelled(&self) -> bool {
        self.cancel.load(Ordering::Relaxed)
    }

    /// The frames written, once done.
    pub fn poll(&self) -> Option<Result<u32>> {
        one_result(&self.rx, "the recorder")
    }
}
