//! The frame schedule: which picture a UI frame draws. While anything is dragged, a preview at
//! half size and fewer slices, at once, its slice count following the platform's preview
//! budget; when still, the full-quality frame in pieces over the next UI frames, each piece
//! sized so a UI frame takes about [`REFINE_FRAME`]; nothing where the picture on show is still
//! what the model asks for. It decides and keeps the books; the GPU views draw what it says. It
//! is generic over the frame being drawn in pieces so that its decisions are tested without one.

use web_time::{Duration, Instant};

use super::Model;

/// Slices drawn while anything is dragged, to begin with: fewer, so the view keeps up; full
/// quality when still. The count then follows the preview budget within `PREVIEW_SLICES_RANGE`.
pub const PREVIEW_SLICES: u32 = 64;
pub const PREVIEW_SLICES_RANGE: (u32, u32) = (24, 160);
/// While dragging, the 3D view renders at this fraction of its size and is scaled up.
pub const PREVIEW_SCALE: f64 = 0.5;
/// What a UI frame that draws a piece of a full-quality frame should take (piece and paint):
/// about 10 frames a second while a still frame refines, which an input still interrupts at
/// once; smaller pieces would spend more on the UI frames between them than they gain (measured
/// on the head CT at 800x600: 677 ms to the full frame with 50 ms pieces).
pub const REFINE_FRAME: Duration = Duration::from_millis(100);
/// Eye slices in a refining frame's first piece, and the range the pieces keep to.
const REFINE_FIRST: u32 = 64;
const REFINE_RANGE: (u32, u32) = (8, 1024);

/// What the views show: the model (every choice their pictures are made of) at the size and
/// preview slice count they are drawn with, of the volume loaded. Equal keys, the same pictures
/// (a picture alone is keyed by `PictureKey`).
#[derive(Clone, Debug, PartialEq)]
pub struct RenderKey {
    pub model: Model,
    /// The preview's slice count while dragging.
    pub preview: Option<u32>,
    pub size: [u32; 2],
    pub volume: u64,
}

/// What this UI frame draws.
#[derive(Clone, Debug, PartialEq)]
pub enum Step {
    /// Nothing: the picture on show is what the model asks for.
    Keep,
    /// The next piece of the full-quality frame being drawn.
    Piece,
    /// A preview of this key, whole (whatever was being refined is dropped).
    Preview(RenderKey),
    /// A new full-quality frame of this key, begun (whatever was being refined is dropped).
    Begin(RenderKey),
}

/// A full-quality frame being drawn in pieces.
pub struct Refine<F> {
    pub key: RenderKey,
    pub frame: F,
    started: Instant,
    /// When the last piece went to the GPU.
    last_step: Option<Instant>,
}

/// The schedule's state: what was shown, what is being refined, how large the pieces and the
/// previews are.
pub struct Schedule<F> {
    rendered: Option<RenderKey>,
    refine: Option<Refine<F>>,
    /// Eye slices per piece of a refining frame (adapted to [`REFINE_FRAME`]).
    refine_slices: u32,
    /// Slices of the next preview (adapted to the preview budget).
    preview_slices: u32,
    /// What a preview render should take.
    budget: Duration,
    interacting: bool,
    /// Slices of the last full-quality frame: a preview draws no more (`auto` may settle on
    /// fewer than the budget allows, and a preview is never finer than the still frame).
    full_slices: Option<u32>,
}

impl<F> Schedule<F> {
    pub fn new(preview_budget: Duration) -> Schedule<F> {
        Schedule {
            rendered: None,
            refine: None,
            refine_slices: REFINE_FIRST,
            preview_slices: PREVIEW_SLICES,
            budget: preview_budget,
            interacting: false,
            full_slices: None,
        }
    }

    /// A full-quality frame of `slices` was shown.
    pub fn full_frame(&mut self, slices: u32) {
        self.full_slices = Some(slices);
    }

    /// Whether anything is being dragged (the frames then preview).
    pub fn set_interacting(&mut self, on: bool) {
        self.interacting = on;
    }

    pub fn interacting(&self) -> bool {
        self.interacting
    }

    /// Whether a full-quality frame is still being drawn.
    pub fn refining(&self) -> bool {
        self.refine.is_some()
    }

    /// The key of a frame of `model` in a view of `full` pixels now: half size and the
    /// preview's slices while dragging.
    pub fn key(&self, model: &Model, full: [u32; 2], volume: u64) -> RenderKey {
        let scale = if self.interacting { PREVIEW_SCALE } else { 1.0 };
        RenderKey {
            model: model.clone(),
            preview: self
                .interacting
                .then_some((self.preview_slices).min(self.full_slices.unwrap_or(u32::MAX))),
            size: full.map(|x| ((x as f64 * scale) as u32).max(1)),
            volume,
        }
    }

    /// What to draw for `key`.
    pub fn decide(&self, key: &RenderKey) -> Step {
        // While dragging, a frame is as good as the last preview if only the count changed.
        let same = |k: &RenderKey| {
            k == key
                || (key.preview.is_some()
                    && k.preview.is_some()
                    && RenderKey {
                        preview: key.preview,
                        ..k.clone()
                    } == *key)
        };
        if self.rendered.as_ref().is_some_and(same) {
            Step::Keep
        } else if self.refine.as_ref().is_some_and(|r| r.key == *key) {
            Step::Piece
        } else if key.preview.is_some() {
            Step::Preview(key.clone())
        } else {
            Step::Begin(key.clone())
        }
    }

    /// A preview of `slices` took `took`: the next one's slices, for about the budget a frame.
    pub fn previewed(&mut self, slices: u32, took: Duration) {
        let want = slices as f64 * self.budget.as_secs_f64() / took.as_secs_f64().max(1e-3);
        let (lo, hi) = PREVIEW_SLICES_RANGE;
        self.preview_slices = (want.round() as u32).clamp(lo, hi);
    }

    /// The slices the next preview draws.
    pub fn preview_slices(&self) -> u32 {
        self.preview_slices
    }

    /// Drops the frame being refined, if any (a new input replaces it), and hands it back.
    pub fn take_refine(&mut self) -> Option<Refine<F>> {
        self.refine.take()
    }

    /// A full-quality frame of `key` begun at `started`.
    pub fn begin(&mut self, key: RenderKey, frame: F, started: Instant) {
        self.refine = Some(Refine {
            key,
            frame,
            started,
            last_step: None,
        });
    }

    /// The next piece's eye slices, at `now`, and the frame to draw it into: the pieces grow or
    /// shrink so a UI frame (piece and paint) takes about [`REFINE_FRAME`].
    pub fn next_piece(&mut self, now: Instant) -> Option<(u32, &mut F)> {
        let r = self.refine.as_mut()?;
        if let Some(last) = r.last_step {
            let took = now - last;
            let (lo, hi) = REFINE_RANGE;
            self.refine_slices = if took > REFINE_FRAME * 3 / 2 {
                (self.refine_slices * 3 / 4).max(lo)
            } else if took < REFINE_FRAME * 2 / 3 {
                (self.refine_slices * 4 / 3).min(hi)
            } else {
                self.refine_slices
            };
        }
        r.last_step = Some(now);
        Some((self.refine_slices, &mut r.frame))
    }

    /// The refined frame is complete: its key and how long it took since it began.
    pub fn finish(&mut self) -> Option<(RenderKey, Duration)> {
        self.refine.take().map(|r| (r.key, r.started.elapsed()))
    }

    /// `key`'s picture is on show.
    pub fn shown(&mut self, key: RenderKey) {
        self.rendered = Some(key);
    }

    /// Whether the picture on show is of another model than `model` (or there is none).
    pub fn stale(&self, model: &Model) -> bool {
        self.rendered.as_ref().is_none_or(|k| k.model != *model)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::transfer::TransferFunction;

    fn model() -> Model {
        Model::new(
            Default::default(),
            Default::default(),
            TransferFunction::default_for(crate::volume::Modality::Unknown),
        )
    }

    fn schedule() -> Schedule<()> {
        Schedule::new(Duration::from_millis(30))
    }

    #[test]
    fn a_still_view_begins_a_full_frame_then_keeps_it() {
        let mut s = schedule();
        let k = s.key(&model(), [800, 600], 1);
        assert_eq!((k.size, k.preview), ([800, 600], None));
        assert_eq!(s.decide(&k), Step::Begin(k.clone()));
        s.begin(k.clone(), (), Instant::now());
        assert!(s.refining());
        assert_eq!(s.decide(&k), Step::Piece);
        let (done, _) = s.finish().unwrap();
        s.shown(done);
        assert!(!s.refining() && !s.stale(&model()));
        assert_eq!(s.decide(&k), Step::Keep);
        // Another volume, size or model: a new frame.
        for other in [
            s.key(&model(), [800, 600], 2),
            s.key(&model(), [801, 600], 1),
            s.key(
                &Model {
                    show_cut: true,
                    ..model()
                },
                [800, 600],
                1,
            ),
        ] {
            assert_eq!(s.decide(&other), Step::Begin(other.clone()));
        }
    }

    #[test]
    fn a_new_input_replaces_the_frame_being_refined() {
        let mut s = schedule();
        let k = s.key(&model(), [800, 600], 1);
        s.begin(k, (), Instant::now());
        let mut m = model();
        m.scene.camera.azimuth += 5.0;
        let k2 = s.key(&m, [800, 600], 1);
        assert_eq!(s.decide(&k2), Step::Begin(k2.clone()));
        assert!(s.stale(&m));
    }

    #[test]
    fn dragging_previews_at_half_size_and_a_changed_count_alone_keeps_the_preview() {
        let mut s = schedule();
        s.set_interacting(true);
        let k = s.key(&model(), [800, 600], 1);
        assert_eq!((k.size, k.preview), ([400, 300], Some(PREVIEW_SLICES)));
        assert_eq!(s.decide(&k), Step::Preview(k.clone()));
        s.shown(k);
        // Twice the budget: half the slices next time; the same view is kept all the same.
        s.previewed(PREVIEW_SLICES, Duration::from_millis(60));
        assert_eq!(s.preview_slices(), PREVIEW_SLICES / 2);
        let k2 = s.key(&model(), [800, 600], 1);
        assert_eq!(k2.preview, Some(PREVIEW_SLICES / 2));
        assert_eq!(s.decide(&k2), Step::Keep);
        // Let go: the full frame.
        s.set_interacting(false);
        let still = s.key(&model(), [800, 600], 1);
        assert_eq!(s.decide(&still), Step::Begin(still.clone()));
    }

    #[test]
    fn the_preview_count_keeps_to_its_range() {
        let mut s = schedule();
        s.previewed(64, Duration::from_secs(10));
        assert_eq!(s.preview_slices(), PREVIEW_SLICES_RANGE.0);
        s.previewed(64, Duration::ZERO);
        assert_eq!(s.preview_slices(), PREVIEW_SLICES_RANGE.1);
    }

    #[test]
    fn pieces_shrink_when_slow_and_grow_when_quick() {
        let mut s = schedule();
        assert!(s.next_piece(Instant::now()).is_none(), "nothing to refine");
        let t0 = Instant::now();
        s.begin(s.key(&model(), [8, 8], 1), (), t0);
        assert_eq!(s.next_piece(t0).unwrap().0, REFINE_FIRST);
        // A UI frame of twice REFINE_FRAME: three quarters.
        let t1 = t0 + REFINE_FRAME * 2;
        assert_eq!(s.next_piece(t1).unwrap().0, REFINE_FIRST * 3 / 4);
        // About REFINE_FRAME: as it was.
        let t2 = t1 + REFINE_FRAME;
        assert_eq!(s.next_piece(t2).unwrap().0, REFINE_FIRST * 3 / 4);
        // A quick one: four thirds.
        let t3 = t2 + REFINE_FRAME / 4;
        assert_eq!(s.next_piece(t3).unwrap().0, REFINE_FIRST);
    }
}
