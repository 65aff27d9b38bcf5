//! The scene model's cut: the kept region K, a crop box in texture coordinates intersected with
//! up to six clip half-spaces. Outside K nothing absorbs or emits, for the eye and for the light.
//! Here: the cut as the user gives it ([`Cut`], checked), and in world coordinates ([`Region`]):
//! whether a point is kept, where a ray is inside K, the bounds of K within a box, and convex
//! polygons cut to K. No GPU; the slicer, frame setup, the shaders' uniforms and the ground truth
//! all read it from here.

use glam::DVec3;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// Most clip planes a cut has (the scene model's six).
pub const MAX_PLANES: usize = 6;

/// A clip plane: a point and a normal in texture coordinates; it keeps the points `t` with
/// `normal . (t - point) >= 0` (the side the normal points to).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, Default)]
pub struct ClipPlane {
    pub point: [f64; 3],
    pub normal: [f64; 3],
}

impl ClipPlane {
    /// The plane through `point` keeping the side `normal` points to; a zero or non-finite
    /// normal, or a non-finite point, is refused.
    pub fn new(point: [f64; 3], normal: [f64; 3]) -> Result<Self> {
        let n = DVec3::from_array(normal);
        if !point.iter().chain(&normal).all(|v| v.is_finite()) {
            return Err(Error::Parse(format!(
                "clip plane {point:?} {normal:?}: every number must be finite"
            )));
        }
        if n.length() < 1e-12 {
            return Err(Error::Parse(format!(
                "clip plane through {point:?}: its normal {normal:?} is zero"
            )));
        }
        Ok(ClipPlane { point, normal })
    }

    /// The same plane keeping the other side.
    pub fn flipped(&self) -> Self {
        ClipPlane {
            point: self.point,
            normal: self.normal.map(|v| -v),
        }
    }
}

/// The kept region as the user gives it: the crop box `[x0, x1] x [y0, y1] x [z0, z1]` in texture
/// coordinates (fractions of the volume along its index axes) and the clip planes. The default
/// keeps everything: the scene model without a cut. In JSON `{"crop": [x0, x1, y0, y1, z0, z1],
/// "planes": [{"point": [..], "normal": [..]}, ..]}`, checked as it is read.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "CutFile", into = "CutFile")]
pub struct Cut {
    /// `[x0, x1, y0, y1, z0, z1]`, each pair ascending within 0..1.
    pub crop: [f64; 6],
    planes: [ClipPlane; MAX_PLANES],
    count: usize,
}

/// [`Cut`] as JSON has it.
#[derive(Serialize, Deserialize)]
struct CutFile {
    crop: [f64; 6],
    #[serde(default)]
    planes: Vec<ClipPlane>,
}

impl TryFrom<CutFile> for Cut {
    type Error = Error;
    fn try_from(f: CutFile) -> Result<Cut> {
        Cut::new(f.crop, &f.planes)
    }
}

impl From<Cut> for CutFile {
    fn from(c: Cut) -> CutFile {
        CutFile {
            crop: c.crop,
            planes: c.planes().to_vec(),
        }
    }
}

impl Default for Cut {
    fn default() -> Self {
        Cut {
            crop: [0.0, 1.0, 0.0, 1.0, 0.0, 1.0],
            planes: [ClipPlane::default(); MAX_PLANES],
            count: 0,
        }
    }
}

impl Cut {
    /// Moves crop face `axis` (its upper one where `upper`) by `d` in texture coordinates,
    /// keeping it within 0..1 and at least a voxel (of `dims`) from its opposite face, or where
    /// it is if the crop is already thinner than that (a checked crop may be).
    pub fn move_face(&mut self, axis: usize, upper: bool, d: f64, dims: [u32; 3]) {
        let gap = 1.0 / dims[axis].max(1) as f64;
        let (lo, hi) = (self.crop[2 * axis], self.crop[2 * axis + 1]);
        if upper {
            let least = (lo + gap).min(hi);
            self.crop[2 * axis + 1] = (hi + d).clamp(least, 1.0_f64.max(least));
        } else {
            let most = (hi - gap).max(lo);
            self.crop[2 * axis] = (lo + d).clamp(0.0_f64.min(most), most);
        }
    }

    /// A checked cut: every crop pair ascending within 0..1 (`x0 < x1`), at most
    /// [`MAX_PLANES`] planes, each with a non-zero normal.
    pub fn new(crop: [f64; 6], planes: &[ClipPlane]) -> Result<Self> {
        for (a, pair) in crop.chunks_exact(2).enumerate() {
            let axis = ["x", "y", "z"][a];
            let (lo, hi) = (pair[0], pair[1]);
            if !(lo.is_finite() && hi.is_finite() && (0.0..=1.0).contains(&lo) && hi <= 1.0) {
                return Err(Error::Parse(format!(
                    "crop {axis} {lo},{hi} must lie within 0..1"
                )));
            }
            if lo >= hi {
                return Err(Error::Parse(format!(
                    "crop {axis} {lo},{hi} keeps nothing: the first must be below the second"
                )));
            }
        }
        if planes.len() > MAX_PLANES {
            return Err(Error::Parse(format!(
                "{} clip planes: at most {MAX_PLANES}",
                planes.len()
            )));
        }
        let mut c = Cut {
            crop,
            ..Cut::default()
        };
        for p in planes {
            c.push(ClipPlane::new(p.point, p.normal)?)?;
        }
        Ok(c)
    }

    pub fn planes(&self) -> &[ClipPlane] {
        &self.planes[..self.count]
    }

    /// Adds a plane, or refuses a seventh.
    pub fn push(&mut self, p: ClipPlane) -> Result<()> {
        if self.count == MAX_PLANES {
            return Err(Error::Parse(format!(
                "a seventh clip plane: at most {MAX_PLANES}"
            )));
        }
        self.planes[self.count] = p;
        self.count += 1;
        Ok(())
    }

    /// Removes plane `i` (the later ones move down).
    pub fn remove(&mut self, i: usize) {
        if i < self.count {
            self.planes.copy_within(i + 1..self.count, i);
            self.count -= 1;
            self.planes[self.count] = ClipPlane::default();
        }
    }

    /// Plane `i`, to edit (moving or turning it keeps its normal non-zero: the caller's care).
    pub fn plane_mut(&mut self, i: usize) -> Option<&mut ClipPlane> {
        self.planes[..self.count].get_mut(i)
    }

    /// Whether the crop box is the whole volume.
    pub fn uncropped(&self) -> bool {
        self.crop == Cut::default().crop
    }

    /// Whether nothing is cut away.
    pub fn is_whole(&self) -> bool {
        self.uncropped() && self.count == 0
    }

    /// The region in the world of a volume whose box is `[-e/2, e/2]`.
    pub fn region(&self, e: DVec3) -> Region {
        let c = &self.crop;
        let lo = DVec3::new((c[0] - 0.5) * e.x, (c[2] - 0.5) * e.y, (c[4] - 0.5) * e.z);
        let hi = DVec3::new((c[1] - 0.5) * e.x, (c[3] - 0.5) * e.y, (c[5] - 0.5) * e.z);
        let planes = self
            .planes()
            .iter()
            .map(|p| {
                // t = p / e + 0.5: n . (t - c) >= 0 is (n / e) . p >= n . (c - 0.5).
                let n = DVec3::from_array(p.normal);
                let c = DVec3::from_array(p.point);
                let w = n / e;
                let len = w.length();
                (w / len, n.dot(c - 0.5) / len)
            })
            .collect();
        Region {
            lo,
            hi,
            planes,
            cropped: !self.uncropped(),
        }
    }
}

/// The kept region in world coordinates: the crop box `[lo, hi]` and half-spaces `n . p >= d`
/// (unit world normals).
#[derive(Clone, Debug, PartialEq)]
pub struct Region {
    pub lo: DVec3,
    pub hi: DVec3,
    pub planes: Vec<(DVec3, f64)>,
    /// The crop box is smaller than the volume's.
    pub cropped: bool,
}

impl Region {
    /// The whole box `[-e/2, e/2]`.
    pub fn whole(e: DVec3) -> Region {
        Cut::default().region(e)
    }

    /// Whether nothing is cut away.
    pub fn is_whole(&self) -> bool {
        !self.cropped && self.planes.is_empty()
    }

    pub fn contains(&self, p: DVec3) -> bool {
        p.cmpge(self.lo).all()
            && p.cmple(self.hi).all()
            && self.planes.iter().all(|(n, d)| n.dot(p) >= *d)
    }

    /// Where the ray `o + s dir` (s >= 0) is inside the region: `(s_in, s_out)`, or None.
    pub fn ray(&self, o: DVec3, dir: DVec3) -> Option<(f64, f64)> {
        let (mut t0, mut t1) = (0.0f64, f64::MAX);
        for a in 0..3 {
            if dir[a].abs() < 1e-300 {
                if o[a] < self.lo[a] || o[a] > self.hi[a] {
                    return None;
                }
                continue;
            }
            let (mut ta, mut tb) = ((self.lo[a] - o[a]) / dir[a], (self.hi[a] - o[a]) / dir[a]);
            if ta > tb {
                std::mem::swap(&mut ta, &mut tb);
            }
            t0 = t0.max(ta);
            t1 = t1.min(tb);
        }
        for (n, d) in &self.planes {
            // n . (o + s dir) >= d: s >= (d - n.o) / n.dir where n.dir > 0, <= where < 0.
            let (h, nd) = (n.dot(o) - d, n.dot(dir));
            if nd.abs() < 1e-300 {
                if h < 0.0 {
                    return None;
                }
                continue;
            }
            let s = -h / nd;
            if nd > 0.0 {
                t0 = t0.max(s);
            } else {
                t1 = t1.min(s);
            }
        }
        (t1 > t0).then_some((t0, t1))
    }

    /// Whether the box `[lo, hi]` lies wholly outside the region (outside the crop box, or all
    /// its corners outside one plane): such a box can hold nothing kept.
    pub fn excludes_box(&self, lo: DVec3, hi: DVec3) -> bool {
        if lo.cmpgt(self.hi).any() || hi.cmplt(self.lo).any() {
            return true;
        }
        self.planes.iter().any(|(n, d)| {
            // The corner farthest along n.
            let far = DVec3::select(n.cmpge(DVec3::ZERO), hi, lo);
            n.dot(far) < *d
        })
    }

    /// The box `[lo, hi]` cut to the crop box (exactly: each face is one of the two boxes'), or
    /// None where that keeps nothing.
    pub fn crop_box(&self, lo: DVec3, hi: DVec3) -> Option<(DVec3, DVec3)> {
        let (a, b) = (lo.max(self.lo), hi.min(self.hi));
        a.cmplt(b).all().then_some((a, b))
    }

    /// The smallest box holding the region's part of `[lo, hi]`: the bounds of the convex
    /// polyhedron (the box's and crop box's faces and the planes), from its vertices. None where
    /// it is empty.
    pub fn bounds_within(&self, lo: DVec3, hi: DVec3) -> Option<(DVec3, DVec3)> {
        let (lo, hi) = self.crop_box(lo, hi)?;
        if self.planes.is_empty() {
            return Some((lo, hi));
        }
        // Every face as n . p >= d: six of the box, then the planes.
        let mut faces: Vec<(DVec3, f64)> = Vec::with_capacity(6 + self.planes.len());
        for a in 0..3 {
            let mut n = DVec3::ZERO;
            n[a] = 1.0;
            faces.push((n, lo[a]));
            faces.push((-n, -hi[a]));
        }
        faces.extend(self.planes.iter().copied());
        let scale = (hi - lo).max_element().max(1e-12);
        let inside = |p: DVec3| faces.iter().all(|(n, d)| n.dot(p) >= *d - 1e-9 * scale);
        let (mut a, mut b) = (DVec3::splat(f64::MAX), DVec3::splat(f64::MIN));
        let mut any = false;
        for i in 0..faces.len() {
            for j in i + 1..faces.len() {
                for k in j + 1..faces.len() {
                    let Some(p) = meet(faces[i], faces[j], faces[k]) else {
                        continue;
                    };
                    if inside(p) {
                        a = a.min(p);
                        b = b.max(p);
                        any = true;
                    }
                }
            }
        }
        // A region thinner than rounding along an axis still has a box: no wider than the box.
        any.then(|| (a.max(lo), b.min(hi)))
            .filter(|(a, b)| a.cmple(*b).all())
    }

    /// The convex polygon `poly` (corners in order) cut by the planes (Sutherland-Hodgman; convex
    /// stays convex), or empty where nothing is kept. A point where a plane crosses an edge is
    /// computed from the edge's two ends in one order whichever way the polygon walks it, so two
    /// polygons sharing an edge get the same point there to the last bit, and the rasteriser
    /// still covers each pixel of a slice once.
    pub fn clip_polygon(&self, poly: &[DVec3]) -> Vec<DVec3> {
        let mut cur: Vec<DVec3> = poly.to_vec();
        for &(n, d) in &self.planes {
            if cur.len() < 3 {
                return Vec::new();
            }
            let h: Vec<f64> = cur.iter().map(|p| n.dot(*p) - d).collect();
            if h.iter().all(|&x| x >= 0.0) {
                continue;
            }
            let mut next = Vec::with_capacity(cur.len() + 1);
            for i in 0..cur.len() {
                let j = (i + 1) % cur.len();
                let (a, b, ha, hb) = (cur[i], cur[j], h[i], h[j]);
                if ha >= 0.0 {
                    next.push(a);
                }
                if (ha >= 0.0) != (hb >= 0.0) {
                    next.push(crossing(a, b, ha, hb));
                }
            }
            // Exact repeats (a plane through a corner) are one corner.
            next.dedup();
            if next.len() > 1 && next.first() == next.last() {
                next.pop();
            }
            cur = next;
        }
        if cur.len() < 3 {
            return Vec::new();
        }
        cur
    }
}

/// Where the edge from `a` (at signed distance `ha`) to `b` (`hb`) crosses the plane, computed
/// with the ends in the order of their coordinates, so either walk gives the same point.
fn crossing(a: DVec3, b: DVec3, ha: f64, hb: f64) -> DVec3 {
    let key = |p: DVec3| [p.x, p.y, p.z];
    let swap = key(b)
        .iter()
        .zip(key(a))
        .find(|(x, y)| *x != y)
        .is_some_and(|(x, y)| *x < y);
    let (a, b, ha, hb) = if swap { (b, a, hb, ha) } else { (a, b, ha, hb) };
    a + (b - a) * (ha / (ha - hb))
}

/// The point on three planes `n . p = d`, where they meet in one.
fn meet(a: (DVec3, f64), b: (DVec3, f64), c: (DVec3, f64)) -> Option<DVec3> {
    let det = a.0.dot(b.0.cross(c.0));
    if det.abs() < 1e-12 {
        return None;
    }
    Some((b.0.cross(c.0) * a.1 + c.0.cross(a.0) * b.1 + a.0.cross(b.0) * c.1) / det)
}
