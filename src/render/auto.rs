//! `--slices auto`: where more slices stop paying. Probe renders of 32, 45, 64, 90, 128, ...
//! slices, each held against its doubling from the top down; the smallest count within
//! [`AUTO_RMS_LEVELS`] of its doubling is taken, at most the Nyquist count. The search is here;
//! the view draws the probes ([`converge`] asks it for each).

use image::RgbImage;

use super::cache::BoundedCache;
use super::key::PictureKey;
use crate::error::Result;
use crate::metrics::mse;
use crate::model::settings::{EmptySpace, RenderSettings, SliceCount};

/// The first slice count `SliceCount::Auto` tries, and how close a count's picture must come to
/// its doubling's (RMS over 8-bit channels) to be taken.
pub const AUTO_FIRST: u32 = 32;
pub const AUTO_RMS_LEVELS: f64 = 1.0;

/// The probe renders' longest side: enough pixels to see wood grain and shadow steps, few enough
/// that probing up to the Nyquist count costs a fraction of one full frame.
pub const PROBE_SIDE: u32 = 160;

/// Counts found for recent frames (the viewer's still frames, a bench's configurations).
const KEPT: usize = 8;

/// The counts `SliceCount::Auto` may draw: 32, 45, 64, 90, 128, ... (steps of about sqrt 2, so
/// every other rung doubles exactly), up to the first at or past `nyquist`. Rung k is held against
/// rung k + 2, its doubling.
pub fn auto_ladder(nyquist: u32) -> Vec<u32> {
    let mut v = Vec::new();
    let mut even = AUTO_FIRST;
    let mut odd = (AUTO_FIRST as f64 * std::f64::consts::SQRT_2).round() as u32;
    loop {
        for n in [even, odd] {
            v.push(n);
            if n >= nyquist.max(4 * AUTO_FIRST) {
                return v;
            }
        }
        even *= 2;
        odd *= 2;
    }
}

/// The probe's size for an image of `size`: its longest side [`PROBE_SIDE`] (or the image's).
pub fn probe_size(size: [u32; 2]) -> [u32; 2] {
    let scale = (PROBE_SIDE as f64 / size[0].max(size[1]) as f64).min(1.0);
    size.map(|x| ((x as f64 * scale).round() as u32).max(8))
}

/// A probe's settings for `n` slices. One box, not bricks: at the probe's few pixels the
/// bricks' many triangles cost more than the fragments they save (same picture). The light
/// buffer shrinks with the image, or it would cost more than it.
pub fn probe_settings(s: &RenderSettings, n: u32) -> RenderSettings {
    RenderSettings {
        slices: SliceCount::Fixed(n),
        empty_space: EmptySpace::Bounds,
        light_res: Some(PROBE_SIDE),
        ..*s
    }
}

/// The smallest rung of the ladder to `nyquist` whose picture (`draw(n)`) lies within
/// [`AUTO_RMS_LEVELS`] RMS of its doubling's; `nyquist` where none converges before it. Every
/// rung is drawn at most once and held against its doubling, two rungs on, from the top down: a
/// count that fails takes the one above it (a count below a failing one fails too), so a volume
/// that never converges costs two probes.
pub fn converge(nyquist: u32, mut draw: impl FnMut(u32) -> Result<RgbImage>) -> Result<u32> {
    let ladder = auto_ladder(nyquist);
    let mut drawn: Vec<Option<RgbImage>> = vec![None; ladder.len()];
    let mut chosen = nyquist;
    for k in (0..ladder.len().saturating_sub(2)).rev() {
        for j in [k + 2, k] {
            if drawn[j].is_none() {
                drawn[j] = Some(draw(ladder[j])?);
            }
        }
        let (Some(a), Some(b)) = (&drawn[k], &drawn[k + 2]) else {
            unreachable!("both rungs were drawn above");
        };
        if mse(a, b).sqrt() > AUTO_RMS_LEVELS {
            break;
        }
        chosen = ladder[k];
    }
    Ok(chosen.min(nyquist))
}

/// The counts found for recent frames, by what their pictures depend on but the slice count.
pub struct Converged {
    found: BoundedCache<PictureKey, u32>,
}

impl Default for Converged {
    fn default() -> Self {
        Converged {
            found: BoundedCache::new(KEPT),
        }
    }
}

impl Converged {
    /// The key of a frame: its settings with the slice count left out.
    pub fn key(mut key: PictureKey) -> PictureKey {
        if let Some(s) = key.settings.as_mut() {
            s.slices = SliceCount::Fixed(0);
        }
        key
    }

    pub fn get(&self, key: &PictureKey) -> Option<u32> {
        self.found.get(key).copied()
    }

    pub fn insert(&mut self, key: PictureKey, n: u32) {
        self.found.insert(key, n);
    }
}
