//! The files a web link's `layer=` parameters name (`layer=FILE[,labels=T][,tf=F.json]...`,
//! repeatable, URL-encoded as any parameter): the page fetches each before it starts, and the
//! layers then name the fetched copies. Apart from the page's shell so the desktop's tests
//! read it too.

use std::cell::RefCell;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

use mspp::model::layers::LayerSpec;

/// Every file the link's layers name (their volumes, tables, TF files, transforms), each once,
/// in the order given (a layer's TF first); a layer that does not parse names none (the flags refuse it in one line).
#[cfg_attr(not(target_arch = "wasm32"), allow(dead_code))]
pub fn layer_files(pairs: &[(String, String)]) -> Vec<String> {
    let files = RefCell::new(Vec::<String>::new());
    for (_, v) in pairs.iter().filter(|(k, _)| k == "layer") {
        if let Ok(spec) = v.parse::<LayerSpec>() {
            spec.map_paths(|p| {
                let p = p.display().to_string();
                let mut f = files.borrow_mut();
                // A synthetic volume is made, not fetched.
                if !f.contains(&p) && !p.starts_with("synth:") {
                    f.push(p);
                }
                PathBuf::new()
            });
        }
    }
    files.into_inner()
}

/// `spec` naming the fetched copies of its files (`fetched`: the link's path -> where it is
/// mounted); files not fetched stay as they are.
#[cfg_attr(not(target_arch = "wasm32"), allow(dead_code))]
pub fn to_fetched(spec: &LayerSpec, fetched: &HashMap<String, PathBuf>) -> LayerSpec {
    spec.map_paths(|p: &Path| {
        fetched
            .get(&p.display().to_string())
            .cloned()
            .unwrap_or_else(|| p.to_path_buf())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pairs(list: &[(&str, &str)]) -> Vec<(String, String)> {
        list.iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect()
    }

    #[test]
    fn a_links_layers_name_their_files_to_fetch_and_then_the_copies() {
        let p = pairs(&[
            ("volume", "ch2.nii.gz"),
            ("layer", "aal.nii.gz,labels=aal.nii.txt,opacity=0.3"),
            ("method", "mspp"),
            ("layer", "data/dose.dcm,tf=dose.json,range=0:60"),
            ("layer", "aal.nii.gz,labels=aal.nii.txt"),
            ("layer", "synth:sphere"),
            ("layer", "bad.nii,opacity=2x"),
        ]);
        assert_eq!(
            layer_files(&p),
            ["aal.nii.gz", "aal.nii.txt", "dose.json", "data/dose.dcm"]
        );
        let fetched: HashMap<String, PathBuf> = [
            ("aal.nii.gz", "/page-files-1/aal.nii.gz"),
            ("aal.nii.txt", "/page-files-2/aal.nii.txt"),
        ]
        .into_iter()
        .map(|(k, v)| (k.to_string(), PathBuf::from(v)))
        .collect();
        let spec: LayerSpec = "aal.nii.gz,labels=aal.nii.txt,opacity=0.3".parse().unwrap();
        let copy = to_fetched(&spec, &fetched);
        assert_eq!(copy.path, PathBuf::from("/page-files-1/aal.nii.gz"));
        assert_eq!(
            copy.labels.as_deref(),
            Some(Path::new("/page-files-2/aal.nii.txt"))
        );
        assert_eq!(copy.opacity, 0.3);
    }
}
