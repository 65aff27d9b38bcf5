//! A web page's volume loads, off its one thread: a Web Worker (`web/worker.js`) runs a second
//! instance of the page's module, is sent the source and the mounted files it names, decodes
//! them with the desktop's readers ([`decode_in_worker`]) and sends the volume back (its facts as
//! JSON, its values as a transferred buffer). The page keeps drawing meanwhile; a cancel (or a
//! newer load) terminates the worker.

use std::path::{Path, PathBuf};
use std::sync::mpsc::Sender;
use std::sync::Arc;

use wasm_bindgen::closure::Closure;
use wasm_bindgen::{JsCast, JsValue};

use crate::error::{Error, Result};
use crate::files;
use crate::session::Source;
use crate::volume::Volume;

/// The worker's script, beside the page.
const SCRIPT: &str = "./worker.js";

/// A load under way in a worker; dropping it stops the worker.
pub struct WorkerLoad {
    worker: web_sys::Worker,
    _on_message: Closure<dyn FnMut(web_sys::MessageEvent)>,
    _on_error: Closure<dyn FnMut(web_sys::ErrorEvent)>,
}

impl Drop for WorkerLoad {
    fn drop(&mut self) {
        self.worker.terminate();
    }
}

fn js_err(what: &str) -> impl Fn(JsValue) -> Error + '_ {
    move |e| Error::Gpu(format!("{what}: {e:?}"))
}

impl WorkerLoad {
    /// Starts decoding `source` in a worker; the volume (or why not) goes to `tx`, then `waker`.
    pub fn start(
        source: &Source,
        tx: Sender<Result<Volume>>,
        waker: impl Fn() + Clone + 'static,
    ) -> Result<Self> {
        let opts = web_sys::WorkerOptions::new();
        opts.set_type(web_sys::WorkerType::Module);
        let worker = web_sys::Worker::new_with_options(SCRIPT, &opts)
            .map_err(js_err("cannot start the loader's worker"))?;
        let (tx2, waker2) = (tx.clone(), waker.clone());
        let on_message = Closure::<dyn FnMut(_)>::new(move |e: web_sys::MessageEvent| {
            let _ = tx.send(volume_of(&e.data()));
            waker();
        });
        let on_error = Closure::<dyn FnMut(_)>::new(move |e: web_sys::ErrorEvent| {
            let _ = tx2.send(Err(Error::Gpu(format!(
                "the loader's worker failed: {}",
                e.message()
            ))));
            waker2();
        });
        worker.set_onmessage(Some(on_message.as_ref().unchecked_ref()));
        worker.set_onerror(Some(on_error.as_ref().unchecked_ref()));
        let json = serde_json::to_string(source).map_err(|e| Error::Session(e.to_string()))?;
        let path = PathBuf::from(source.path.clone().unwrap_or_default());
        let paths = js_sys::Array::new();
        let buffers = js_sys::Array::new();
        for (p, bytes) in files::mounted_beside(&path) {
            paths.push(&JsValue::from_str(&p.to_string_lossy()));
            buffers.push(&js_sys::Uint8Array::from(&bytes[..]));
        }
        let msg = js_sys::Object::new();
        for (k, v) in [
            ("source", JsValue::from_str(&json)),
            ("paths", paths.into()),
            ("buffers", buffers.into()),
        ] {
            js_sys::Reflect::set(&msg, &k.into(), &v).map_err(js_err("message"))?;
        }
        worker
            .post_message(&msg)
            .map_err(js_err("cannot send the files to the loader's worker"))?;
        Ok(WorkerLoad {
            worker,
            _on_message: on_message,
            _on_error: on_error,
        })
    }
}

/// The worker's answer: `{json, values}` or `{error}`.
fn volume_of(data: &JsValue) -> Result<Volume> {
    let get = |k: &str| js_sys::Reflect::get(data, &k.into()).unwrap_or(JsValue::UNDEFINED);
    if let Some(e) = get("error").as_string() {
        return Err(Error::Gpu(e));
    }
    let json = get("json")
        .as_string()
        .ok_or_else(|| Error::Gpu("a bad answer from the loader's worker".into()))?;
    let mut v: Volume = serde_json::from_str(&json).map_err(|e| Error::Gpu(e.to_string()))?;
    v.values = js_sys::Float32Array::new(&get("values")).to_vec();
    Ok(v)
}

/// The worker's side: mounts the files it was sent and opens `source` from them; returns the
/// volume's facts as JSON and its values.
#[wasm_bindgen::prelude::wasm_bindgen]
pub fn decode_in_worker(
    source: String,
    paths: Vec<String>,
    buffers: Vec<js_sys::Uint8Array>,
) -> std::result::Result<js_sys::Array, JsValue> {
    let fail = |e: &dyn std::fmt::Display| JsValue::from_str(&e.to_string());
    let source: Source = serde_json::from_str(&source).map_err(|e| fail(&e))?;
    files::mount_at(
        paths
            .iter()
            .map(Path::new)
            .map(Path::to_path_buf)
            .zip(buffers.iter().map(|b| Arc::from(b.to_vec())))
            .collect(),
    );
    let v = source.open(None, None).map_err(|e| fail(&e))?;
    let json = serde_json::to_string(&v).map_err(|e| fail(&e))?;
    let out = js_sys::Array::new();
    out.push(&JsValue::from_str(&json));
    out.push(&js_sys::Float32Array::from(&v.values[..]).into());
    Ok(out)
}
