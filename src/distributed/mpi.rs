//! The distributed render over Open MPI (the `mpi` crate, feature `mpi`): one slab per rank,
//! slab k on rank k. Per frame: each rank's light maps, an exclusive product scan of them in
//! light order (`MPI_Exscan`, `MPI_PROD`) and one message to the next rank in that order, the
//! seeded render, then binary-swap compositing in slab order (with a fold first where the rank
//! count is not a power of two) and a gather of the pieces on rank 0.

use std::time::Instant;

use mpi::collective::SystemOperation;
use mpi::datatype::PartitionMut;
use mpi::environment::Universe;
use mpi::topology::{Color, SimpleCommunicator};
use mpi::traits::*;
use mpi::Count;

use super::{in_view_order, light_order, multiply, LightMap, LightOrder, Rgba, SlabView};
use crate::error::{Error, Result};
use crate::model::scene::Scene;
use crate::model::settings::RenderSettings;
use crate::render::FrameStats;
use crate::volume::slab::{face_bound, Slab};
use crate::volume::Volume;

/// The ranks of one `mpirun`, and the same ranks in reverse (light coming from the last slab).
pub struct Cluster {
    world: SimpleCommunicator,
    reversed: SimpleCommunicator,
    // Finalizes MPI when dropped, after the communicators.
    _universe: Universe,
}

/// Where one rank's frame went, in milliseconds of the wall clock (the GPU work is finished
/// by each phase's readback).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PhaseTimes {
    /// The light-only passes and their readback.
    pub light: f64,
    /// The exclusive product scan and the message to the next rank.
    pub scan: f64,
    /// The seeded render and the eye buffer's readback.
    pub render: f64,
    /// Binary swap and the gather on rank 0.
    pub composite: f64,
}

/// One rank's frame.
pub struct RankFrame {
    /// The composited picture, on rank 0 only.
    pub image: Option<Vec<Rgba>>,
    pub times: PhaseTimes,
    pub stats: FrameStats,
    /// Bytes this rank sent over MPI in the frame.
    pub sent: u64,
}

impl Cluster {
    /// Joins the `mpirun` this process was started by (a single process is a cluster of one).
    pub fn init() -> Result<Cluster> {
        let universe = mpi::initialize()
            .ok_or_else(|| Error::Distributed("MPI was initialised already".into()))?;
        let world = universe.world();
        let n = world.size();
        let reversed = world
            .split_by_color_with_key(Color::with_value(0), n - 1 - world.rank())
            .ok_or_else(|| Error::Distributed("could not split the MPI world".into()))?;
        Ok(Cluster {
            world,
            reversed,
            _universe: universe,
        })
    }

    pub fn rank(&self) -> u32 {
        self.world.rank() as u32
    }

    pub fn size(&self) -> u32 {
        self.world.size() as u32
    }

    /// This rank's index among the ranks on its node (shared memory): which of the node's
    /// GPUs it takes.
    pub fn local_rank(&self) -> u32 {
        self.world.split_shared(self.world.rank()).rank() as u32
    }

    /// Every rank's result, agreed: where any rank failed, rank 0 returns the first failing
    /// rank's error (one line) and the others [`Error::OtherRank`], so no rank waits forever in
    /// a collective another never reaches.
    pub fn agree<T>(&self, r: Result<T>) -> Result<T> {
        let mine = r.is_err() as i32;
        let mut any = 0;
        self.world
            .all_reduce_into(&mine, &mut any, SystemOperation::max());
        if any == 0 {
            return r;
        }
        let msg = match &r {
            // The rank is said once, by rank 0.
            Err(Error::Distributed(m)) => m.clone().into_bytes(),
            Err(e) => e.to_string().into_bytes(),
            Ok(_) => Vec::new(),
        };
        let root = self.world.process_at_rank(0);
        if self.world.rank() != 0 {
            let n = msg.len() as Count;
            root.gather_into(&n);
            root.gather_varcount_into(&msg[..]);
            return Err(Error::OtherRank);
        }
        let mut counts = vec![0 as Count; self.size() as usize];
        root.gather_into_root(&(msg.len() as Count), &mut counts[..]);
        let displs: Vec<Count> = counts
            .iter()
            .scan(0, |a, &c| {
                let d = *a;
                *a += c;
                Some(d)
            })
            .collect();
        let mut all = vec![0u8; counts.iter().sum::<Count>() as usize];
        root.gather_varcount_into_root(
            &msg[..],
            &mut PartitionMut::new(&mut all[..], &counts[..], &displs[..]),
        );
        let (k, at) = counts
            .iter()
            .zip(&displs)
            .enumerate()
            .find(|(_, (c, _))| **c > 0)
            .map(|(k, (c, d))| (k, (*d as usize, *c as usize)))
            .unwrap_or((0, (0, 0)));
        let msg = String::from_utf8_lossy(&all[at.0..at.0 + at.1]).to_string();
        Err(Error::RankFailed { rank: k, msg })
    }

    /// The whole volume's range from every slab's (`--range` not given): each rank's slab was
    /// normalised by its own values, and is normalised again by the whole's, as the one-process
    /// load would have.
    pub fn agree_range(&self, vol: &mut Volume) -> Result<()> {
        let (lo, hi) = vol.meta.physical_range.unwrap_or(vol.range);
        let mine = [lo, -hi];
        let mut all = [0.0f64; 2];
        self.world
            .all_reduce_into(&mine[..], &mut all[..], SystemOperation::min());
        vol.renormalize_from_physical((all[0], -all[1]))
    }

    /// The whole volume's visible bounds, the union of every slab's own, given to each slab.
    pub fn agree_bounds(&self, view: &mut SlabView) {
        let b = view.own_bounds();
        let mine = match b {
            Some((lo, hi)) => [lo.x, lo.y, lo.z, -hi.x, -hi.y, -hi.z],
            None => [f64::MAX; 6],
        };
        let mut all = [0.0f64; 6];
        self.world
            .all_reduce_into(&mine[..], &mut all[..], SystemOperation::min());
        let bounds = (all[0] != f64::MAX).then(|| {
            (
                glam::DVec3::new(all[0], all[1], all[2]),
                glam::DVec3::new(-all[3], -all[4], -all[5]),
            )
        });
        view.set_bounds(bounds);
    }

    /// One frame on every rank: light maps, scan, seeded render, composite. Errors are agreed
    /// ([`Cluster::agree`]) at each step that precedes a collective.
    pub fn frame(
        &self,
        view: &mut SlabView,
        scene: &Scene,
        s: &RenderSettings,
        size: [u32; 2],
    ) -> Result<RankFrame> {
        let mut times = PhaseTimes::default();
        let mut sent = 0u64;
        let shadows = s.lit(scene.shadows);
        let mut incoming: Option<LightMap> = None;
        if shadows && self.size() > 1 {
            let order = light_order(scene);
            let comm = match order {
                LightOrder::Ascending => &self.world,
                LightOrder::Descending => &self.reversed,
            };
            let (q, k) = (comm.rank(), comm.size());
            let t = Instant::now();
            // The last slab in light order shadows no other: it draws no light maps.
            let maps = if q + 1 < k {
                view.light_maps(scene, s, false)
            } else {
                Ok((None, FrameStats::default()))
            };
            times.light = ms(t);
            let maps = self.agree(maps)?.0;
            let t = Instant::now();
            // A slab that shows nothing lets all light through; every rank's maps share a size.
            let mine = maps.as_ref().map_or([0, 0], |m| m.0 .1);
            let mut dims = [0u32; 2];
            self.world
                .all_reduce_into(&mine[..], &mut dims[..], SystemOperation::max());
            let n = (dims[0] * dims[1]) as usize;
            if n > 0 {
                let (g, f) = match maps {
                    Some((g, f)) => (g.0, f.0),
                    None => (vec![1.0; n], vec![1.0; n]),
                };
                let mut e = vec![1.0f32; n];
                comm.exclusive_scan_into(&f[..], &mut e[..], SystemOperation::product());
                let mut h = g;
                if q > 0 {
                    // MPI leaves the first rank's exclusive result undefined.
                    multiply(&mut h, &e);
                }
                let mut t_in = vec![1.0f32; n];
                mpi::request::scope(|sc| {
                    let req =
                        (q + 1 < k).then(|| comm.process_at_rank(q + 1).immediate_send(sc, &h[..]));
                    if q > 0 {
                        comm.process_at_rank(q - 1).receive_into(&mut t_in[..]);
                    }
                    if let Some(r) = req {
                        r.wait();
                    }
                });
                sent += n as u64 * 4 * (1 + (q + 1 < k) as u64);
                if q > 0 {
                    incoming = Some((t_in, dims));
                }
            }
            times.scan = ms(t);
        }
        let t = Instant::now();
        let drawn = view.render(scene, s, incoming.as_ref());
        times.render = ms(t);
        let (px, stats) = self.agree(drawn)?;
        let t = Instant::now();
        let (image, bytes) = self.composite(view, scene, px, size);
        sent += bytes;
        times.composite = ms(t);
        Ok(RankFrame {
            image,
            times,
            stats,
            sent,
        })
    }

    /// Binary swap over the slabs in order, then the pieces gathered on rank 0. Returns the
    /// picture on rank 0, and the bytes this rank sent.
    fn composite(
        &self,
        view: &SlabView,
        scene: &Scene,
        mut img: Vec<Rgba>,
        size: [u32; 2],
    ) -> (Option<Vec<Rgba>>, u64) {
        let slab = view.slab();
        let (k, r) = (self.size() as usize, self.rank() as usize);
        let nz = slab.whole[2];
        let ez = view.extent_z();
        // Where slab j starts: the cut below it.
        let cut = |j: usize| {
            let s = Slab::part(slab.whole, j as u32, k as u32).expect("every rank's slab exists");
            face_bound(s.own.0, nz, ez)
        };
        let [w, h] = size.map(|x| x as usize);
        let mut sent = 0u64;
        let p = if k.is_power_of_two() {
            k
        } else {
            k.next_power_of_two() / 2
        };
        let extra = k - p;
        // Fold: rank 2i + 1 hands its picture to 2i (adjacent slabs) for i < extra.
        let world_of = |a: usize| if a < extra { 2 * a } else { a + extra };
        let active = if r < 2 * extra {
            if r % 2 == 1 {
                self.world
                    .process_at_rank(r as i32 - 1)
                    .send(as_floats(&img));
                sent += (img.len() * 16) as u64;
                None
            } else {
                let mut up = vec![[0f32; 4]; w * h];
                self.world
                    .process_at_rank(r as i32 + 1)
                    .receive_into(as_floats_mut(&mut up));
                img = in_view_order(scene, cut(r + 1), &img, &up);
                Some(r / 2)
            }
        } else {
            Some(r - extra)
        };
        let mut rows = (0, h);
        if let Some(a) = active {
            let mut b = 1;
            while b < p {
                let partner = self.world.process_at_rank(world_of(a ^ b) as i32);
                let mid = (rows.0 + rows.1) / 2;
                let low = a & b == 0;
                let (keep, give) = if low {
                    ((rows.0, mid), (mid, rows.1))
                } else {
                    ((mid, rows.1), (rows.0, mid))
                };
                let part = |x: (usize, usize)| (x.0 - rows.0) * w..(x.1 - rows.0) * w;
                let mut theirs = vec![[0f32; 4]; (keep.1 - keep.0) * w];
                let give_px = &img[part(give)];
                mpi::request::scope(|sc| {
                    let req = partner.immediate_send(sc, as_floats(give_px));
                    partner.receive_into(as_floats_mut(&mut theirs));
                    req.wait();
                });
                sent += (give_px.len() * 16) as u64;
                let mine = &img[part(keep)];
                // The pair's upper group starts at this active index; its first slab is its cut.
                let upper = world_of((a & !(2 * b - 1)) + b);
                let (lower, higher) = if low {
                    (mine, &theirs[..])
                } else {
                    (&theirs[..], mine)
                };
                img = in_view_order(scene, cut(upper), lower, higher);
                rows = keep;
                b *= 2;
            }
        }
        // Gather every active rank's rows on rank 0 (the folded ranks send nothing).
        let mine: &[Rgba] = if active.is_some() { &img } else { &[] };
        let root = self.world.process_at_rank(0);
        if r != 0 {
            root.gather_varcount_into(as_floats(mine));
            sent += (mine.len() * 16) as u64;
            return (None, sent);
        }
        let mut counts = vec![0 as Count; k];
        let mut displs = vec![0 as Count; k];
        for a in 0..p {
            let (r0, r1) = region(a, p, h);
            counts[world_of(a)] = ((r1 - r0) * w * 4) as Count;
            displs[world_of(a)] = (r0 * w * 4) as Count;
        }
        let mut out = vec![[0f32; 4]; w * h];
        root.gather_varcount_into_root(
            as_floats(mine),
            &mut PartitionMut::new(as_floats_mut(&mut out), &counts[..], &displs[..]),
        );
        (Some(out), sent)
    }

    /// Gathers one record per rank on rank 0 (None elsewhere), as the bytes of a plain struct.
    pub fn gather<T: bytemuck::Pod>(&self, mine: &T) -> Option<Vec<T>> {
        let root = self.world.process_at_rank(0);
        let bytes = bytemuck::bytes_of(mine);
        if self.world.rank() != 0 {
            root.gather_into(bytes);
            return None;
        }
        let mut all = vec![0u8; std::mem::size_of::<T>() * self.size() as usize];
        root.gather_into_root(bytes, &mut all[..]);
        Some(
            all.chunks_exact(std::mem::size_of::<T>())
                .map(bytemuck::pod_read_unaligned)
                .collect(),
        )
    }

    /// Waits for every rank.
    pub fn barrier(&self) {
        self.world.barrier();
    }
}

/// The rows `[r0, r1)` active rank `a` of `p` holds after binary swap over `h` rows.
fn region(a: usize, p: usize, h: usize) -> (usize, usize) {
    let mut rows = (0, h);
    let mut b = 1;
    while b < p {
        let mid = (rows.0 + rows.1) / 2;
        rows = if a & b == 0 {
            (rows.0, mid)
        } else {
            (mid, rows.1)
        };
        b *= 2;
    }
    rows
}

fn as_floats(px: &[Rgba]) -> &[f32] {
    bytemuck::cast_slice(px)
}

fn as_floats_mut(px: &mut [Rgba]) -> &mut [f32] {
    bytemuck::cast_slice_mut(px)
}

fn ms(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}
