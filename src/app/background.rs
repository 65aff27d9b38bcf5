//! The viewer's background jobs as one part: the volume loading (and the session to apply once
//! it is there), the CPU ground truth and the turntable being recorded, each at most one at a
//! time. It starts, polls and cancels them and says how each went as a status line; the app
//! puts what they produce on show. The headerless-raw form that asks what a load needs lives
//! here too, beside the loader it feeds.

use std::path::PathBuf;

use crate::error::{Error, Result};
use crate::session::{Orient, Session, Source};
use crate::volume::formats::raw::parse_dims;
use crate::volume::Volume;

use super::jobs::{Loader, Recorder, Recording, TruthWorker, Waker};

/// The dims/type/spacing form shown when a `.raw` name does not carry them.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RawForm {
    /// The file the answers are for.
    pub path: PathBuf,
    pub dims: String,
    pub dtype: String,
    pub spacing: String,
}

impl RawForm {
    /// The form's answers as what to load (placed as `orient` says), checked.
    pub fn source(&self, orient: Orient) -> Result<Source> {
        let bad = || Error::Parse(format!("spacing '{}' must be SX,SY,SZ", self.spacing));
        let spacing: Vec<f64> = self
            .spacing
            .split(',')
            .map(|x| x.trim().parse::<f64>())
            .collect::<std::result::Result<_, _>>()
            .map_err(|_| bad())?;
        let spacing: [f64; 3] = spacing.try_into().map_err(|_| bad())?;
        parse_dims(&self.dims)?;
        self.dtype.parse::<crate::volume::VoxelType>()?;
        Ok(Source {
            dims: Some(self.dims.trim().to_string()),
            dtype: Some(self.dtype.trim().to_string()),
            spacing: Some(spacing),
            ..Source::file(&self.path, orient)
        })
    }
}

/// A load that finished: the volume (or why not), what it was read from, and the session to
/// apply to it.
pub struct Loaded {
    pub volume: Result<Volume>,
    pub source: Source,
    pub session: Option<Session>,
}

/// The background jobs.
pub struct Jobs {
    loader: Option<Loader>,
    /// What the loader reads, and the session to apply once it is there.
    loading: Option<(Source, Option<Session>)>,
    recorder: Option<Recorder>,
    pub truth: TruthWorker,
    waker: Waker,
}

impl Jobs {
    /// No job running; `waker` wakes the window when one has something.
    pub fn new(waker: Waker) -> Jobs {
        Jobs {
            loader: None,
            loading: None,
            recorder: None,
            truth: TruthWorker::new(waker.clone()),
            waker,
        }
    }

    /// The load under way, if any.
    pub fn loader(&self) -> Option<&Loader> {
        self.loader.as_ref()
    }

    /// Loads `source` on a worker (`session`, if any, is applied once it is there); the status
    /// line that says so, or why not (one load at a time).
    pub fn start_load(&mut self, source: Source, session: Option<Session>) -> String {
        if self.loader.is_some() {
            return "a volume is still loading".into();
        }
        let status = format!(
            "loading {}…",
            source.path.as_deref().unwrap_or("the embedded volume")
        );
        let check = session.as_ref().and_then(|s| s.content.clone());
        self.loader = Some(Loader::start(source.clone(), check, self.waker.clone()));
        self.loading = Some((source, session));
        status
    }

    /// Stops waiting for the volume being loaded (a page's worker is stopped); whether one was.
    pub fn cancel_load(&mut self) -> bool {
        self.loading = None;
        self.loader.take().is_some()
    }

    /// The load, once it finished.
    pub fn poll_load(&mut self) -> Option<Loaded> {
        let volume = self.loader.as_ref().and_then(Loader::poll)?;
        self.loader = None;
        let (source, session) = self.loading.take().unwrap_or_default();
        Some(Loaded {
            volume,
            source,
            session,
        })
    }

    /// Records `job` in the background; the status line that says so, or why not.
    pub fn record(&mut self, job: Recording) -> String {
        if self.recorder.is_some() {
            return "a turntable is still being recorded".into();
        }
        if let Err(e) = job.turntable.check() {
            return format!("error: {e}");
        }
        let status = format!("recording {}…", job.out.display());
        self.recorder = Some(Recorder::start(job, self.waker.clone()));
        status
    }

    /// The recording's frames written and its total, while one runs.
    pub fn recording(&self) -> Option<(u32, u32)> {
        self.recorder.as_ref().map(Recorder::progress)
    }

    /// Stops the recording after its current frame.
    pub fn cancel_recording(&self) {
        if let Some(r) = &self.recorder {
            r.cancel();
        }
    }

    /// How the recording went, once it is over.
    pub fn poll_recording(&mut self) -> Option<String> {
        let res = self.recorder.as_ref().and_then(Recorder::poll)?;
        let r = self.recorder.take().expect("polled above");
        let (_, total) = r.progress();
        Some(match res {
            Ok(n) if n < total => {
                format!("cancelled after {n} of {total} frames: {}", r.out.display())
            }
            Ok(n) => format!("wrote {n} frames to {}", r.out.display()),
            Err(e) => format!("error: {e}"),
        })
    }

    /// Whether any job runs (its progress bar then moves).
    pub fn busy(&self) -> bool {
        self.loader.is_some() || self.truth.busy() || self.recorder.is_some()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;
    use std::sync::Arc;
    use web_time::{Duration, Instant};

    fn jobs() -> Jobs {
        Jobs::new(Arc::new(|| {}))
    }

    /// Polls until the load is done (a worker thread), at most a minute.
    fn wait(j: &mut Jobs) -> Loaded {
        let t = Instant::now();
        loop {
            if let Some(l) = j.poll_load() {
                return l;
            }
            assert!(
                t.elapsed() < Duration::from_secs(60),
                "the load never ended"
            );
            std::thread::sleep(std::time::Duration::from_millis(5));
        }
    }

    fn synth(name: &str) -> Source {
        Source {
            path: Some(format!("synth:{name}")),
            synth_size: 16,
            ..Default::default()
        }
    }

    #[test]
    fn one_load_at_a_time_and_its_volume_comes_with_its_source() {
        let mut j = jobs();
        assert_eq!(j.start_load(synth("sphere"), None), "loading synth:sphere…");
        assert!(j.busy());
        assert_eq!(
            j.start_load(synth("blobs"), None),
            "a volume is still loading"
        );
        let l = wait(&mut j);
        assert_eq!(l.source, synth("sphere"));
        assert!(l.session.is_none());
        assert_eq!(l.volume.unwrap().dims.iter().max(), Some(&16));
        assert!(j.loader().is_none() && !j.busy());
    }

    #[test]
    fn a_missing_file_loads_as_an_error_and_a_cancelled_load_is_forgotten() {
        let mut j = jobs();
        let missing = Source::file(Path::new("/no/such/volume.nrrd"), Orient::Index);
        j.start_load(missing, None);
        assert!(wait(&mut j).volume.is_err());
        j.start_load(synth("blobs"), None);
        assert!(j.cancel_load());
        assert!(!j.cancel_load(), "nothing left to cancel");
        assert!(j.poll_load().is_none());
        assert_eq!(j.recording(), None);
        assert_eq!(j.poll_recording(), None);
    }

    #[test]
    fn the_raw_form_checks_its_answers() {
        let form = RawForm {
            path: "/tmp/x.raw".into(),
            dims: "4x5x6".into(),
            dtype: "u16".into(),
            spacing: "1, 1, 2".into(),
        };
        let s = form.source(Orient::Index).unwrap();
        assert_eq!(s.dims.as_deref(), Some("4x5x6"));
        assert_eq!(s.spacing, Some([1.0, 1.0, 2.0]));
        let bad = RawForm {
            spacing: "1,1".into(),
            ..form
        };
        assert!(bad.source(Orient::Index).is_err());
    }
}
