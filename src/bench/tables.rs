//! The paper's Tables 1 and 2 beside ours, as markdown: times, and speed-ups over half-angle.

use std::fmt::Write;

use super::BenchRow;

/// Table 1 of the paper (no shadows, Engine 256^3, 800x600, RTX 2070 Max-Q), ms, slices 16..512.
pub const PAPER_TABLE1: &[(&str, &str, u32, [f64; 6])] = &[
    ("A", "view-aligned", 1, [1.00, 1.04, 1.05, 1.06, 1.15, 1.61]),
    ("B", "half-angle", 1, [1.25, 1.77, 2.78, 4.81, 9.58, 19.34]),
    ("C", "mspp", 4, [1.05, 1.06, 1.34, 1.85, 2.87, 5.28]),
    ("D", "mspp", 8, [1.06, 1.06, 1.10, 1.33, 1.85, 2.93]),
    ("E", "mspp", 16, [1.08, 1.07, 1.15, 1.33, 1.69, 2.30]),
];
pub const TABLE1_SLICES: [u32; 6] = [16, 32, 64, 128, 256, 512];

/// Table 2 of the paper (shadows), ms, slices 32..512.
pub const PAPER_TABLE2: &[(&str, &str, u32, [f64; 5])] = &[
    ("A", "half-angle", 1, [2.84, 4.69, 8.93, 19.13, 41.70]),
    ("B", "mspp", 2, [1.87, 3.04, 5.25, 10.24, 19.52]),
    ("C", "mspp", 3, [1.54, 2.29, 3.45, 7.01, 12.22]),
    ("D", "mspp", 4, [1.47, 2.08, 3.34, 5.81, 10.62]),
    ("E", "mspp", 5, [1.62, 2.42, 3.91, 6.95, 14.71]),
    ("F", "mspp", 6, [1.80, 2.72, 4.41, 7.77, 13.86]),
];
pub const TABLE2_SLICES: [u32; 5] = [32, 64, 128, 256, 512];

fn find<'a>(
    rows: &'a [BenchRow],
    method: &str,
    spp: u32,
    shadows: bool,
    n: u32,
) -> Option<&'a BenchRow> {
    rows.iter().find(|r| {
        r.method == method && r.shadows == shadows && r.slices == n && (spp == 1 || r.spp == spp)
    })
}

fn cell(v: Option<f64>) -> String {
    v.map(|x| format!("{x:.2}")).unwrap_or_else(|| "—".into())
}

fn table<const K: usize>(
    rows: &[BenchRow],
    paper: &[(&str, &str, u32, [f64; K])],
    slices: [u32; K],
    shadows: bool,
    extra: &[(&str, &str)],
) -> String {
    let mut s = String::new();
    let head: Vec<String> = slices.iter().map(|n| n.to_string()).collect();
    writeln!(s, "Median frame time, ms: ours / the paper's.\n").unwrap();
    writeln!(s, "| case | method | m | {} |", head.join(" | ")).unwrap();
    writeln!(s, "|---|---|---|{}", "---|".repeat(K)).unwrap();
    for (case, method, m, times) in paper {
        let cells: Vec<String> = (0..K)
            .map(|i| {
                format!(
                    "{} / {:.2}",
                    cell(find(rows, method, *m, shadows, slices[i]).map(|r| r.median_ms)),
                    times[i]
                )
            })
            .collect();
        writeln!(s, "| {case} | {method} | {m} | {} |", cells.join(" | ")).unwrap();
    }
    for (method, label) in extra {
        for m in rows
            .iter()
            .filter(|r| r.method == *method && r.shadows == shadows)
            .map(|r| r.spp)
            .collect::<std::collections::BTreeSet<_>>()
        {
            let cells: Vec<String> = (0..K)
                .map(|i| cell(find(rows, method, m, shadows, slices[i]).map(|r| r.median_ms)))
                .collect();
            writeln!(s, "| | {label} | {m} | {} |", cells.join(" | ")).unwrap();
        }
    }
    writeln!(
        s,
        "\nSpeed-up over half-angle in the same run: ours / the paper's.\n"
    )
    .unwrap();
    writeln!(s, "| case | method | m | {} |", head.join(" | ")).unwrap();
    writeln!(s, "|---|---|---|{}", "---|".repeat(K)).unwrap();
    let base = paper.iter().find(|p| p.1 == "half-angle").map(|p| p.3);
    for (case, method, m, times) in paper.iter().filter(|p| p.1 != "half-angle") {
        let cells: Vec<String> = (0..K)
            .map(|i| {
                let ours = find(rows, "half-angle", 1, shadows, slices[i])
                    .zip(find(rows, method, *m, shadows, slices[i]))
                    .map(|(h, x)| h.median_ms / x.median_ms);
                let theirs = base.map(|b| b[i] / times[i]);
                format!("{} / {}", cell(ours), cell(theirs))
            })
            .collect();
        writeln!(s, "| {case} | {method} | {m} | {} |", cells.join(" | ")).unwrap();
    }
    s
}

/// Table 1 (no shadows), with the no-overhead floor.
pub fn table1(rows: &[BenchRow]) -> String {
    table(
        rows,
        PAPER_TABLE1,
        TABLE1_SLICES,
        false,
        &[("floor", "floor (no pass overhead)")],
    )
}

/// Table 2 (shadows), both MSPP variants and the floor.
pub fn table2(rows: &[BenchRow]) -> String {
    let mut s = table(
        rows,
        PAPER_TABLE2,
        TABLE2_SLICES,
        true,
        &[
            ("mspp-paper", "mspp-paper"),
            ("floor", "floor (no pass overhead)"),
        ],
    );
    writeln!(s, "\nmspp-paper's speed-up over half-angle (ours):\n").unwrap();
    writeln!(
        s,
        "| m | {} |",
        TABLE2_SLICES.map(|n| n.to_string()).join(" | ")
    )
    .unwrap();
    writeln!(s, "|---|{}", "---|".repeat(5)).unwrap();
    for m in 2..=6 {
        let cells: Vec<String> = TABLE2_SLICES
            .iter()
            .map(|&n| {
                cell(
                    find(rows, "half-angle", 1, true, n)
                        .zip(find(rows, "mspp-paper", m, true, n))
                        .map(|(h, x)| h.median_ms / x.median_ms),
                )
            })
            .collect();
        writeln!(s, "| {m} | {} |", cells.join(" | ")).unwrap();
    }
    s
}

/// PSNR at which the image is within one 8-bit level (RMS) of the truth: 20 log10(255).
pub const ONE_LEVEL_PSNR: f64 = 48.13;

/// One row of the saturation table: series with the same errors share it.
struct SatRow {
    names: Vec<String>,
    shadows: bool,
    psnr: Vec<(u32, f64)>,
    times: Vec<(u32, f64)>,
}

/// Per method, the slice count past which more slices stop paying: the image is within one 8-bit
/// level RMS of the truth, or doubling the slices gains under 0.5 dB (error flat, time rising).
/// Series with the same errors (MSPP at every m draws half-angle's discretisation) share a row.
pub fn saturation(rows: &[BenchRow]) -> String {
    let mut keys: Vec<(String, bool)> = rows
        .iter()
        .filter(|r| r.psnr_db.is_some())
        .map(|r| (r.series(), r.shadows))
        .collect();
    keys.sort();
    keys.dedup();
    let mut table: Vec<SatRow> = Vec::new();
    for (series, sh) in keys {
        let mut pts: Vec<&BenchRow> = rows
            .iter()
            .filter(|r| r.series() == series && r.shadows == sh && r.psnr_db.is_some())
            .collect();
        pts.sort_by_key(|r| r.slices);
        let psnr: Vec<(u32, f64)> = pts.iter().map(|r| (r.slices, r.psnr_db.unwrap())).collect();
        let same = |t: &&mut SatRow| {
            t.shadows == sh
                && t.psnr.len() == psnr.len()
                && t.psnr
                    .iter()
                    .zip(&psnr)
                    .all(|(a, b)| a.0 == b.0 && (a.1 - b.1).abs() < 0.05)
        };
        match table.iter_mut().find(same) {
            Some(t) => t.names.push(series),
            None => table.push(SatRow {
                names: vec![series],
                shadows: sh,
                times: pts.iter().map(|r| (r.slices, r.median_ms)).collect(),
                psnr,
            }),
        }
    }
    let fmt = |v: &[(u32, f64)]| {
        v.iter()
            .map(|p| format!("{}: {:.1}", p.0, p.1))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let mut s = String::from(
        "| method | shadows | PSNR (dB) by slices | median ms by slices (first of the row) | stops paying at |\n|---|---|---|---|---|\n",
    );
    for t in table {
        let at = t
            .psnr
            .iter()
            .enumerate()
            .find(|(i, p)| {
                p.1 >= ONE_LEVEL_PSNR || t.psnr.get(i + 1).is_some_and(|n| n.1 - p.1 < 0.5)
            })
            .map(|(_, p)| p.0.to_string())
            .unwrap_or_else(|| "beyond the range".into());
        writeln!(
            s,
            "| {} | {} | {} | {} | {at} |",
            t.names.join(", "),
            if t.shadows { "on" } else { "off" },
            fmt(&t.psnr),
            fmt(&t.times)
        )
        .unwrap();
    }
    s
}

/// Point sampling against pre-integrated slabs, from rows of both: what a fragment costs with
/// each (the median over slice counts of time over counted fragments), and on each integration's
/// Pareto front (over every method) the time the other needs for the same PSNR, interpolated
/// along its front in log time. Empty where the rows hold one integration.
pub fn integrations(rows: &[BenchRow]) -> String {
    use crate::model::settings::Integration;
    let (p, q) = (Integration::Point, Integration::Preintegrated);
    if !rows.iter().any(|r| r.integration == p) || !rows.iter().any(|r| r.integration == q) {
        return String::new();
    }
    let median = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        (!v.is_empty()).then(|| v[v.len() / 2])
    };
    let mut s = String::from(
        "| series | shadows | ns per fragment, point | pre-integrated | ratio | fragments, pre-integrated over point |\n|---|---|---|---|---|---|\n",
    );
    let mut keys: Vec<(String, bool)> = rows
        .iter()
        .filter(|r| r.integration == p && r.method != "floor")
        .map(|r| (r.series(), r.shadows))
        .collect();
    let mut seen = std::collections::HashSet::new();
    keys.retain(|k| seen.insert(k.clone()));
    for (series, sh) in keys {
        let of = |i: Integration| -> Vec<&BenchRow> {
            rows.iter()
                .filter(|r| {
                    r.integration == i
                        && r.shadows == sh
                        && r.series().trim_end_matches(" [preintegrated]") == series
                })
                .collect()
        };
        let (a, b) = (of(p), of(q));
        let ns = |v: &[&BenchRow]| {
            median(
                v.iter()
                    .filter_map(|r| r.fragments.map(|f| r.median_ms * 1e6 / f.max(1) as f64))
                    .collect(),
            )
        };
        let more = median(
            a.iter()
                .filter_map(|r| {
                    let o = b.iter().find(|o| o.slices == r.slices)?;
                    Some(o.fragments? as f64 / r.fragments?.max(1) as f64)
                })
                .collect(),
        );
        let (na, nb) = (ns(&a), ns(&b));
        let f = |v: Option<f64>, d: usize| v.map_or("-".into(), |v| format!("{v:.d$}"));
        writeln!(
            s,
            "| {series} | {} | {} | {} | {} | {} |",
            if sh { "on" } else { "off" },
            f(na, 1),
            f(nb, 1),
            f(na.zip(nb).map(|(a, b)| b / a), 2),
            f(more, 2)
        )
        .unwrap();
    }
    for sh in [false, true] {
        let front = |i: Integration| {
            let pts: Vec<(f64, f64)> = rows
                .iter()
                .filter(|r| r.integration == i && r.shadows == sh)
                .filter_map(|r| {
                    r.psnr_db
                        .filter(|v| v.is_finite())
                        .map(|v| (r.median_ms, v))
                })
                .collect();
            super::chart::pareto_front(&pts)
        };
        let (fp, fq) = (front(p), front(q));
        if fp.is_empty() || fq.is_empty() {
            continue;
        }
        // The time a front needs for `db`: between its two points around it, log-linear in time.
        let time_for = |f: &[(f64, f64)], db: f64| -> Option<f64> {
            if db <= f[0].1 {
                return Some(f[0].0);
            }
            f.windows(2).find(|w| db <= w[1].1).map(|w| {
                let t = (db - w[0].1) / (w[1].1 - w[0].1);
                (w[0].0.ln() + t * (w[1].0.ln() - w[0].0.ln())).exp()
            })
        };
        writeln!(
            s,
            "\nShadows {}: each front's points, and the time the other integration's front needs for the same PSNR (faster: how many times the front's own point is faster).\n\n| front | PSNR dB | ms | the other's ms | faster |\n|---|---|---|---|---|",
            if sh { "on" } else { "off" }
        )
        .unwrap();
        for (name, own, other) in [("point", &fp, &fq), ("pre-integrated", &fq, &fp)] {
            for &(t, db) in own.iter() {
                let o = time_for(other, db);
                writeln!(
                    s,
                    "| {name} | {db:.1} | {t:.1} | {} | {} |",
                    o.map_or(
                        format!("beyond its best ({:.1} dB)", other.last().unwrap().1),
                        |o| { format!("{o:.1}") }
                    ),
                    o.map_or("-".into(), |o| format!("{:.2}x", o / t))
                )
                .unwrap();
            }
        }
    }
    s
}
