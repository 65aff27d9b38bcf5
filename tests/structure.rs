//! The shape of the code, checked: no import cycle among the files of src/, dependencies only
//! downward through the homes of [`RANKS`], no file in src/ longer than [`MAX_FILE_LINES`] lines
//! and no function longer than [`MAX_FN_LINES`]. A file is a module; a module that names
//! another's items, by a `crate::`, `super::`, `self::` or `mspp::` path (an item the crate root
//! re-exports counted where it lives) or by a child module's name, depends on it. A module naming
//! its own ancestors' items does not count: a child is part of its parent (it sees the parent's
//! private items; `impl App` split over app/'s files is one type), so what must not loop is the
//! parent and its siblings, and siblings among themselves.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// A function longer than this reads as several steps that want names of their own.
const MAX_FN_LINES: usize = 150;

/// A file longer than this holds more than one thing to understand at a time: split it where
/// its parts would read alone.
const MAX_FILE_LINES: usize = 700;

/// The homes of src/ (its top-level modules, each with its submodules), lowest first: a home
/// may import from homes of lower ranks only, never from one of its own rank or above, so each
/// reads without those above it. The library's homes, then the binary's; the crate roots
/// (lib.rs, main.rs), which declare and re-export them all, stand above every rank.
const RANKS: &[&[&str]] = &[
    // 0: the one error type every home returns.
    &["error"],
    // 1: leaves over the standard library: the file store (bytes from disk or the web page's
    // memory) and the image metrics.
    &["files", "metrics"],
    // 2: volumes: the voxel grid, its readers and the synthetic volumes.
    &["volume"],
    // 3: the scene model's vocabulary: scene, cut, TF, settings, device caps, the 8-bit image.
    &["model"],
    // 4: the CPU's geometry of a frame: which bricks show, the slices' polygons, the passes.
    &["occupancy", "slicer", "plan"],
    // 5: the CPU ground truth, which the GPU's pictures are measured against.
    &["reference"],
    // 6: the GPU's own vocabulary: device, textures, pipelines, readback.
    &["gpu"],
    // 7: the renderer: frames drawn from the model with the gpu's means.
    &["render"],
    // 8: what drives the renderer: sessions, movies, benchmarks, frames across MPI ranks.
    &["session", "movie", "bench", "distributed"],
    // 9: the viewer: the windowless app the shells host.
    &["app"],
    // 10 (the binary from here): the command line's flags, which shells and subcommands read.
    &["flags"],
    // 11: the shells: the desktop window and the web page around the app.
    &["shell"],
    // 12: the subcommands.
    &["cli"],
];

type Module = Vec<String>;

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).expect("src/ is readable").flatten() {
        let p = e.path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// The module a file is: its path under src/ without `.rs`, `mod.rs` its folder's; lib.rs and
/// main.rs the crate root (empty).
fn module_of(src: &Path, file: &Path) -> Module {
    let rel = file.strip_prefix(src).unwrap().with_extension("");
    let mut m: Module = rel
        .components()
        .map(|c| c.as_os_str().to_string_lossy().into_owned())
        .collect();
    if m.last().is_some_and(|x| x == "mod") {
        m.pop();
    }
    if m == ["lib"] || m == ["main"] {
        m.clear();
    }
    m
}

/// The text without comments, string and char literals (their contents blanked, lines kept).
fn code_only(text: &str) -> String {
    let b: Vec<char> = text.chars().collect();
    let mut out = String::with_capacity(text.len());
    let mut i = 0;
    while i < b.len() {
        let c = b[i];
        let next = b.get(i + 1).copied();
        if c == '/' && next == Some('/') {
            while i < b.len() && b[i] != '\n' {
                i += 1;
            }
        } else if c == '/' && next == Some('*') {
            let mut depth = 0;
            while i < b.len() {
                if b[i] == '/' && b.get(i + 1) == Some(&'*') {
                    depth += 1;
                    i += 2;
                } else if b[i] == '*' && b.get(i + 1) == Some(&'/') {
                    depth -= 1;
                    i += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    if b[i] == '\n' {
                        out.push('\n');
                    }
                    i += 1;
                }
            }
        } else if c == 'r'
            && (next == Some('"') || next == Some('#'))
            && !ident(b.get(i.wrapping_sub(1)))
        {
            // Raw strings: r"..." or r#"..."#.
            let mut j = i + 1;
            let mut hashes = 0;
            while b.get(j) == Some(&'#') {
                hashes += 1;
                j += 1;
            }
            if b.get(j) != Some(&'"') {
                out.push(c);
                i += 1;
                continue;
            }
            j += 1;
            loop {
                if j >= b.len() {
                    break;
                }
                if b[j] == '"' && (0..hashes).all(|k| b.get(j + 1 + k) == Some(&'#')) {
                    j += 1 + hashes;
                    break;
                }
                if b[j] == '\n' {
                    out.push('\n');
                }
                j += 1;
            }
            out.push_str("\"\"");
            i = j;
        } else if c == '"' {
            i += 1;
            while i < b.len() && b[i] != '"' {
                if b[i] == '\\' {
                    i += 1;
                } else if b[i] == '\n' {
                    out.push('\n');
                }
                i += 1;
            }
            i += 1;
            out.push_str("\"\"");
        } else if c == '\'' {
            // A char literal ('x', '\n', '\u{..}') or a lifetime ('a): only the former is skipped.
            let close = if next == Some('\\') {
                (i + 2..b.len().min(i + 12)).find(|&k| b[k] == '\'')
            } else {
                (b.get(i + 2) == Some(&'\'')).then_some(i + 2)
            };
            match close {
                Some(k) => {
                    out.push_str("' '");
                    i = k + 1;
                }
                None => {
                    out.push(c);
                    i += 1;
                }
            }
        } else {
            out.push(c);
            i += 1;
        }
    }
    out
}

fn ident(c: Option<&char>) -> bool {
    c.is_some_and(|c| c.is_alphanumeric() || *c == '_')
}

/// A path the code names: its head (`crate`, `super`, `self`, `mspp` or a name), its segments,
/// and the inline modules (`mod x { .. }` in the file) it is named from.
struct Named {
    head: String,
    segs: Vec<String>,
    inline: Vec<String>,
}

/// The paths a module's code names: `base::a::b`, and every item of `base::{a, b::{c, d}}`.
fn paths(code: &str) -> Vec<Named> {
    let b: Vec<char> = code.chars().collect();
    let mut out = Vec::new();
    // Inline modules open here: (their name, the brace depth inside them).
    let mut inline: Vec<(String, usize)> = Vec::new();
    let mut depth = 0usize;
    let mut last_word = String::new();
    let mut pending_mod: Option<String> = None;
    let mut i = 0;
    while i < b.len() {
        match b[i] {
            '{' => {
                depth += 1;
                if let Some(m) = pending_mod.take() {
                    inline.push((m, depth));
                }
                i += 1;
                continue;
            }
            '}' => {
                if inline.last().is_some_and(|m| m.1 == depth) {
                    inline.pop();
                }
                depth = depth.saturating_sub(1);
                i += 1;
                continue;
            }
            ';' => {
                pending_mod = None;
                i += 1;
                continue;
            }
            _ => {}
        }
        if !ident(b.get(i))
            || ident(b.get(i.wrapping_sub(1)))
            || b.get(i.wrapping_sub(1)) == Some(&':')
        {
            i += 1;
            continue;
        }
        let start = i;
        while ident(b.get(i)) {
            i += 1;
        }
        let word: String = b[start..i].iter().collect();
        if last_word == "mod" {
            pending_mod = Some(word.clone());
        }
        if b.get(i) == Some(&':') && b.get(i + 1) == Some(&':') {
            let names: Vec<String> = inline.iter().map(|m| m.0.clone()).collect();
            i = tail(&b, i, &mut out, &word, Vec::new(), &names);
        }
        last_word = word;
    }
    out
}

/// Reads `::a::b` or `::{...}` after a path head into `out` (each item of a brace group as a
/// path of its own); returns where it ends.
fn tail(
    b: &[char],
    mut i: usize,
    out: &mut Vec<Named>,
    head: &str,
    mut segs: Vec<String>,
    inline: &[String],
) -> usize {
    while b.get(i) == Some(&':') && b.get(i + 1) == Some(&':') {
        i += 2;
        while b.get(i).is_some_and(|c| c.is_whitespace()) {
            i += 1;
        }
        if b.get(i) == Some(&'{') {
            i += 1;
            loop {
                while b.get(i).is_some_and(|c| c.is_whitespace() || *c == ',') {
                    i += 1;
                }
                match b.get(i) {
                    None => return i,
                    Some('}') => return i + 1,
                    _ => {}
                }
                let s = i;
                while ident(b.get(i)) {
                    i += 1;
                }
                if s == i {
                    i += 1;
                    continue;
                }
                let mut inner = segs.clone();
                inner.push(b[s..i].iter().collect());
                i = tail(b, i, out, head, inner, inline);
                // Skip `as name` and the like up to the next item.
                while b.get(i).is_some_and(|c| *c != ',' && *c != '}') {
                    i += 1;
                }
            }
        }
        let s = i;
        while ident(b.get(i)) {
            i += 1;
        }
        if s == i {
            break;
        }
        segs.push(b[s..i].iter().collect());
    }
    out.push(Named {
        head: head.to_string(),
        segs,
        inline: inline.to_vec(),
    });
    i
}

/// One dependency of a module: the file that has it, the path it names as written, and the
/// module that path leads to.
struct Import {
    from: Module,
    file: PathBuf,
    named: String,
    to: Module,
}

/// The names the library's root re-exports (`pub use render::Renderer;` in lib.rs) and the
/// modules that hold them: `crate::Renderer` depends on render, not on the root.
fn reexports(
    src: &Path,
    resolve: &dyn Fn(&[String]) -> Option<Module>,
) -> BTreeMap<String, Module> {
    let Ok(text) = std::fs::read_to_string(src.join("lib.rs")) else {
        return BTreeMap::new();
    };
    let mut out = BTreeMap::new();
    for Named { head, segs, .. } in paths(&code_only(&text)) {
        let full: Module = std::iter::once(head).chain(segs).collect();
        if let (Some(name), Some(m)) = (full.last(), resolve(&full)) {
            out.insert(name.clone(), m);
        }
    }
    out
}

/// Every dependency of every module of src/.
fn imports(src: &Path) -> (Vec<Module>, Vec<Import>) {
    let mut files = Vec::new();
    rust_files(src, &mut files);
    let mods: BTreeMap<Module, PathBuf> = files
        .iter()
        .map(|f| (module_of(src, f), f.clone()))
        .collect();
    let resolve = |p: &[String]| -> Option<Module> {
        (1..=p.len())
            .rev()
            .map(|k| p[..k].to_vec())
            .find(|m| mods.contains_key(m))
    };
    let root = reexports(src, &resolve);
    let mut out = Vec::new();
    // lib.rs and main.rs are both the root module: each file read, not only the one `mods` keeps.
    for file in &files {
        let m = module_of(src, file);
        let code = code_only(&std::fs::read_to_string(file).unwrap());
        for Named { head, segs, inline } in paths(&code) {
            let named = std::iter::once(head.clone())
                .chain(segs.iter().cloned())
                .collect::<Vec<_>>()
                .join("::");
            // Where the code stands: the file's module and the inline modules around it.
            let here: Module = m.iter().cloned().chain(inline).collect();
            let path: Module = match head.as_str() {
                "crate" | "mspp" => match (resolve(&segs), segs.first()) {
                    (None, Some(first)) if root.contains_key(first) => root[first].clone(),
                    _ => segs,
                },
                "self" => here.into_iter().chain(segs).collect(),
                "super" => {
                    let mut base = here;
                    base.pop();
                    let mut rest = segs.as_slice();
                    while rest.first().is_some_and(|s| s == "super") {
                        base.pop();
                        rest = &rest[1..];
                    }
                    base.into_iter().chain(rest.iter().cloned()).collect()
                }
                // A child module named by its name: `slab::Part` in volume/mod.rs.
                child => {
                    let mut p = m.clone();
                    p.push(child.to_string());
                    if !mods.contains_key(&p) {
                        continue;
                    }
                    p.extend(segs);
                    p
                }
            };
            let ancestor = |t: &Module| t.len() < m.len() && m.starts_with(t);
            if let Some(t) = resolve(&path).filter(|t| *t != m && !ancestor(t)) {
                out.push(Import {
                    from: m.clone(),
                    file: file.clone(),
                    named,
                    to: t,
                });
            }
        }
    }
    (mods.into_keys().collect(), out)
}

/// The modules of src/ and what each depends on.
fn graph(src: &Path) -> BTreeMap<Module, BTreeSet<Module>> {
    let (mods, found) = imports(src);
    let mut edges: BTreeMap<Module, BTreeSet<Module>> =
        mods.into_iter().map(|m| (m, BTreeSet::new())).collect();
    for i in found {
        edges.entry(i.from).or_default().insert(i.to);
    }
    edges
}

/// Strongly connected components of more than one module (Tarjan).
fn cycles(g: &BTreeMap<Module, BTreeSet<Module>>) -> Vec<Vec<Module>> {
    struct T<'a> {
        g: &'a BTreeMap<Module, BTreeSet<Module>>,
        index: BTreeMap<&'a Module, usize>,
        low: BTreeMap<&'a Module, usize>,
        stack: Vec<&'a Module>,
        on: BTreeSet<&'a Module>,
        out: Vec<Vec<Module>>,
    }
    fn visit<'a>(t: &mut T<'a>, v: &'a Module) {
        let n = t.index.len();
        t.index.insert(v, n);
        t.low.insert(v, n);
        t.stack.push(v);
        t.on.insert(v);
        for w in &t.g[v] {
            if !t.index.contains_key(w) {
                visit(t, w);
                let lw = t.low[w];
                let lv = t.low.get_mut(v).unwrap();
                *lv = (*lv).min(lw);
            } else if t.on.contains(w) {
                let iw = t.index[w];
                let lv = t.low.get_mut(v).unwrap();
                *lv = (*lv).min(iw);
            }
        }
        if t.low[v] == t.index[v] {
            let mut comp = Vec::new();
            loop {
                let w = t.stack.pop().unwrap();
                t.on.remove(w);
                comp.push(w.clone());
                if w == v {
                    break;
                }
            }
            if comp.len() > 1 {
                t.out.push(comp);
            }
        }
    }
    let mut t = T {
        g,
        index: BTreeMap::new(),
        low: BTreeMap::new(),
        stack: Vec::new(),
        on: BTreeSet::new(),
        out: Vec::new(),
    };
    for v in g.keys() {
        if !t.index.contains_key(v) {
            visit(&mut t, v);
        }
    }
    t.out
}

fn name(m: &Module) -> String {
    m.join("::")
}

#[test]
fn no_module_of_src_depends_on_itself_through_others() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let g = graph(&src);
    // The reader sees what it should: a few edges every version of this code has.
    for (from, to) in [
        ("render::view", "render::frame"),
        ("plan", "model::settings"),
    ] {
        let f: Module = from.split("::").map(String::from).collect();
        let t: Module = to.split("::").map(String::from).collect();
        assert!(
            g[&f].contains(&t),
            "{from} should depend on {to}: {:?}",
            g[&f]
        );
    }
    let found = cycles(&g);
    let text: Vec<String> = found
        .iter()
        .map(|c| {
            let set: BTreeSet<&Module> = c.iter().collect();
            let edges: Vec<String> = c
                .iter()
                .flat_map(|a| {
                    g[a].iter()
                        .filter(|b| set.contains(b))
                        .map(move |b| format!("{} -> {}", name(a), name(b)))
                })
                .collect();
            edges.join(", ")
        })
        .collect();
    assert!(found.is_empty(), "import cycles in src/: {text:#?}");
}

#[test]
fn the_cycle_check_finds_a_cycle() {
    // Siblings naming each other, one by `super::`, one by `crate::` from an inline module; a
    // child naming its parent's items is no cycle.
    let dir = std::env::temp_dir().join(format!("mspp-structure-{}", std::process::id()));
    std::fs::create_dir_all(dir.join("a")).unwrap();
    std::fs::write(dir.join("lib.rs"), "pub mod a;\npub mod c;\n").unwrap();
    std::fs::write(
        dir.join("a/mod.rs"),
        "mod b;\npub struct X;\nfn f() { b::g(); }\n",
    )
    .unwrap();
    std::fs::write(
        dir.join("a/b.rs"),
        "use super::{X, Y as Z};\n// crate::c::nothing\nfn g() { \"crate::c\"; }\n",
    )
    .unwrap();
    std::fs::write(
        dir.join("c.rs"),
        "mod m {\n    use super::super::a::X;\n}\n",
    )
    .unwrap();
    let g = graph(&dir);
    assert!(
        cycles(&g).is_empty(),
        "comments, strings, a child's parent: {g:?}"
    );
    std::fs::write(dir.join("a/b.rs"), "use crate::{c::Q};\n").unwrap();
    let g = graph(&dir);
    let _ = std::fs::remove_dir_all(&dir);
    assert_eq!(cycles(&g).len(), 1, "a -> a::b -> c -> a: {g:?}");
}

/// A home's rank in [`RANKS`]; the crate roots' is above every rank. None for a home the table
/// leaves out.
fn rank(m: &Module) -> Option<usize> {
    let Some(home) = m.first() else {
        return Some(RANKS.len());
    };
    RANKS.iter().position(|r| r.contains(&home.as_str()))
}

/// Every import from a home into one of its own rank or above, as `file: path (home rank ->
/// home rank)`, and every home [`RANKS`] does not place.
fn upward(src: &Path) -> Vec<String> {
    let (mods, found) = imports(src);
    let mut bad: Vec<String> = mods
        .iter()
        .filter(|m| rank(m).is_none())
        .map(|m| format!("{}: home {} has no rank in RANKS", name(m), m[0]))
        .collect();
    for i in found {
        let (Some(a), Some(b)) = (rank(&i.from), rank(&i.to)) else {
            continue;
        };
        if i.from.first() != i.to.first() && a <= b {
            bad.push(format!(
                "{}: {} ({} rank {a} -> {} rank {b})",
                i.file.strip_prefix(src).unwrap_or(&i.file).display(),
                i.named,
                i.from.first().map_or("the crate root", |h| h.as_str()),
                i.to[0]
            ));
        }
    }
    bad.sort();
    bad.dedup();
    bad
}

#[test]
fn homes_depend_only_on_lower_ranks() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    // The reader sees what it should: every home has a rank, the table names no home src/
    // lacks, and a few home edges every version of this code has are found (the binary's
    // `crate::` paths and a name the library's root re-exports among them).
    let (mods, found) = imports(&src);
    let homes: BTreeSet<String> = mods.iter().filter_map(|m| m.first().cloned()).collect();
    let edges: BTreeSet<(String, String)> = found
        .iter()
        .filter_map(|i| Some((i.from.first()?.clone(), i.to[0].clone())))
        .collect();
    for (from, to) in [("render", "gpu"), ("shell", "app"), ("cli", "flags")] {
        assert!(
            edges.contains(&(from.to_string(), to.to_string())),
            "{from} should import {to}"
        );
    }
    assert!(
        found
            .iter()
            .any(|i| i.named == "mspp::Renderer" && i.to == ["render"]),
        "mspp::Renderer should lead to render"
    );
    for h in RANKS.iter().flat_map(|r| r.iter()) {
        assert!(
            homes.contains(*h),
            "RANKS names {h}, which src/ does not have"
        );
    }
    let bad = upward(&src);
    assert!(
        bad.is_empty(),
        "imports against the ranks of RANKS: {bad:#?}"
    );
}

#[test]
fn the_rank_check_finds_an_upward_import() {
    // error (rank 0) naming render (7) directly and through the root's re-export, files naming
    // metrics (both rank 1); render naming error is allowed.
    let dir = std::env::temp_dir().join(format!("mspp-ranks-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(dir.join("render")).unwrap();
    let files = [
        (
            "lib.rs",
            "pub mod error;\npub mod files;\npub mod metrics;\npub mod render;\npub use render::Renderer;\n",
        ),
        ("error.rs", "fn f(_: crate::Renderer) {}\n"),
        ("files.rs", "use crate::metrics::psnr;\n"),
        ("metrics.rs", "pub fn psnr() {}\n"),
        ("render/mod.rs", "mod inner;\npub struct Renderer;\n"),
        ("render/inner.rs", "use crate::error::E;\nuse super::Renderer;\n"),
    ];
    for (f, text) in files {
        std::fs::write(dir.join(f), text).unwrap();
    }
    let bad = upward(&dir);
    std::fs::write(
        dir.join("error.rs"),
        "fn f() { crate::render::inner::g(); }\n",
    )
    .unwrap();
    std::fs::write(dir.join("files.rs"), "").unwrap();
    let direct = upward(&dir);
    let _ = std::fs::remove_dir_all(&dir);
    assert_eq!(
        bad,
        [
            "error.rs: crate::Renderer (error rank 0 -> render rank 7)",
            "files.rs: crate::metrics::psnr (files rank 1 -> metrics rank 1)",
        ],
        "{bad:#?}"
    );
    assert_eq!(
        direct,
        ["error.rs: crate::render::inner::g (error rank 0 -> render rank 7)"],
        "{direct:#?}"
    );
}

#[test]
fn no_file_in_src_is_longer_than_the_limit() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    assert!(
        files.len() > 50,
        "only {} files found: the walk is broken",
        files.len()
    );
    let mut long: Vec<String> = files
        .iter()
        .filter_map(|f| {
            let n = std::fs::read_to_string(f).unwrap().lines().count();
            (n > MAX_FILE_LINES)
                .then(|| format!("{}: {n} lines", f.strip_prefix(&src).unwrap().display()))
        })
        .collect();
    long.sort();
    assert!(
        long.is_empty(),
        "files over {MAX_FILE_LINES} lines: {long:#?}"
    );
}

/// Functions and their lengths in lines: from a line whose code starts a `fn` to the line of the
/// brace that closes its body (rustfmt puts it at the `fn`'s indentation).
fn functions(code: &str) -> Vec<(String, usize, usize)> {
    let lines: Vec<&str> = code.lines().collect();
    let mut out = Vec::new();
    for (k, line) in lines.iter().enumerate() {
        let t = line.trim_start();
        let words: Vec<&str> = t.split_whitespace().collect();
        let Some(at) = words.iter().position(|w| *w == "fn") else {
            continue;
        };
        let before_ok = words[..at].iter().all(|w| {
            [
                "pub",
                "pub(crate)",
                "pub(super)",
                "const",
                "async",
                "unsafe",
                "extern",
            ]
            .contains(w)
                || w.starts_with("pub(")
                || w.starts_with('"')
        });
        if !before_ok || words.len() <= at + 1 {
            continue;
        }
        let indent = line.len() - t.len();
        let name = words[at + 1]
            .split(['(', '<'])
            .next()
            .unwrap_or("")
            .to_string();
        // A declaration without a body (a trait's) ends in `;` before any `{`.
        let mut end = None;
        for (j, l) in lines.iter().enumerate().skip(k) {
            let lt = l.trim_start();
            if j > k && lt.starts_with('}') && l.len() - lt.len() == indent {
                end = Some(j);
                break;
            }
            if l.trim_end().ends_with(';') && !lines[k..=j].iter().any(|x| x.contains('{')) {
                break;
            }
            if j == k && l.trim_end().ends_with('}') {
                end = Some(j);
                break;
            }
        }
        if let Some(j) = end {
            out.push((name, k + 1, j - k + 1));
        }
    }
    out
}

#[test]
fn no_function_in_src_is_longer_than_the_limit() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    let mut long = Vec::new();
    let mut seen = 0;
    for f in &files {
        let code = code_only(&std::fs::read_to_string(f).unwrap());
        for (name, line, n) in functions(&code) {
            seen += 1;
            if n > MAX_FN_LINES {
                long.push(format!("{}:{line} {name}: {n} lines", f.display()));
            }
        }
    }
    assert!(
        seen > 500,
        "only {seen} functions found: the reader is broken"
    );
    assert!(
        long.is_empty(),
        "functions over {MAX_FN_LINES} lines: {long:#?}"
    );
}

#[test]
fn the_length_check_measures_a_function() {
    let code = "impl X {\n    pub fn f(\n        a: u32,\n    ) -> u32 {\n        a\n    }\n\n    fn g() {}\n}\n";
    let f = functions(code);
    assert_eq!(
        f,
        vec![("f".to_string(), 2, 5), ("g".to_string(), 8, 1)],
        "{code}"
    );
}
