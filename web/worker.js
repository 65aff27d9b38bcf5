// mspp's loader worker: decodes a volume off the page's thread with a second instance of the
// page's module (src/app/worker.rs sends the source and its files, and takes the volume back).
import init, { decode_in_worker } from "./mspp.js";

const ready = init();

self.onmessage = async (e) => {
  const { source, paths, buffers } = e.data;
  try {
    await ready;
    const [json, values] = decode_in_worker(source, paths, buffers);
    self.postMessage({ json, values }, [values.buffer]);
  } catch (err) {
    self.postMessage({ error: String(err) });
  }
};
