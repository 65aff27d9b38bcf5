// Soft shadows' blur of a light buffer across the light: a Gaussian along the light buffer's x
// (`blur_rows`: one invocation a row, from a light set's blur channel into the row buffer), then
// along its y (`blur_cols`: one a column, from the row buffer into the column buffer, which the
// blurred seed pass writes back into a light set), an invocation a line. Gaussians run as
// Young and van Vliet's recursive filter (three taps forward, three back, whatever the spread),
// spreads under about a texel as three taps of the same variance. Beyond the part in use the
// light is 1 (the model's I = 1 far from the box).
// Rust prepends common.wgsl and BLUR_LINES (the encoder's workgroup size).

@group(2) @binding(0) var blur_src: texture_2d_array<f32>;
@group(2) @binding(1) var<storage, read> blur_in: array<f32>;
@group(2) @binding(2) var<storage, read_write> blur_out: array<f32>;

// What a line takes at position i along `axis`: the light set's blur channel (rows) or the row
// buffer (columns), 1 outside the part in use.
fn line_in(axis: u32, line: i32, i: i32) -> f32 {
    let used = vec2<i32>(frame.light_rect.xy);
    let n = select(used.x, used.y, axis == 1u);
    if i < 0 || i >= n {
        return 1.0;
    }
    if axis == 0u {
        let c = frame.group.y;
        let cpa = CHANNELS;
        return textureLoad(blur_src, vec2<i32>(i, line), i32(c / cpa), 0)[c % cpa];
    }
    return blur_in[u32(line) + u32(i) * frame.blur_line.z];
}

// Where position i of a line goes in the output buffer (rows row-major, columns column-major).
fn out_index(axis: u32, line: i32, i: i32) -> u32 {
    let stride = select(frame.blur_line.z, frame.blur_line.w, axis == 1u);
    return u32(line) * stride + u32(i);
}

// Narrow: three taps (a, 1 - 2a, a) along the line, the inputs held in registers as they pass.
fn three_taps(axis: u32, line: i32, n: i32) {
    let a = select(frame.blur.x, frame.blur.y, axis == 1u);
    var before = line_in(axis, line, -1);
    var here = line_in(axis, line, 0);
    for (var i = 0; i < n; i++) {
        let after = line_in(axis, line, i + 1);
        blur_out[out_index(axis, line, i)] = a * (before + after) + (1.0 - 2.0 * a) * here;
        before = here;
        here = after;
    }
}

fn blur_line(axis: u32, line: i32) {
    let used = vec2<i32>(frame.light_rect.xy);
    let n = select(used.x, used.y, axis == 1u);
    let iir = frame.blur_iir[axis];
    if iir.x <= 0.0 {
        three_taps(axis, line, n);
        return;
    }
    // Wide: forward over the line and `pad` more positions of full light, then back from there
    // (what lies past the pad is full light: the filter's state there is 1).
    let pad = i32(select(frame.blur_line.x, frame.blur_line.y, axis == 1u));
    var w1 = 1.0;
    var w2 = 1.0;
    var w3 = 1.0;
    for (var i = 0; i < n + pad; i++) {
        let w = iir.x * line_in(axis, line, i) + iir.y * w1 + iir.z * w2 + iir.w * w3;
        blur_out[out_index(axis, line, i)] = w;
        w3 = w2;
        w2 = w1;
        w1 = w;
    }
    var y1 = 1.0;
    var y2 = 1.0;
    var y3 = 1.0;
    for (var i = n + pad - 1; i >= 0; i--) {
        let at = out_index(axis, line, i);
        let y = iir.x * blur_out[at] + iir.y * y1 + iir.z * y2 + iir.w * y3;
        blur_out[at] = y;
        y3 = y2;
        y2 = y1;
        y1 = y;
    }
}

// A line an invocation (the recursive filter runs along it; rows are rows apart in memory,
// columns side by side).
@compute @workgroup_size(BLUR_LINES)
fn blur_rows(@builtin(global_invocation_id) id: vec3<u32>) {
    if i32(id.x) < i32(frame.light_rect.y) {
        blur_line(0u, i32(id.x));
    }
}

@compute @workgroup_size(BLUR_LINES)
fn blur_cols(@builtin(global_invocation_id) id: vec3<u32>) {
    if i32(id.x) < i32(frame.light_rect.x) {
        blur_line(1u, i32(id.x));
    }
}
