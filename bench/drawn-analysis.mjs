// Analysis of the drawn-mouth bench (bench/drawn.mjs): the live page's recorded frames and faces
// put on one clock, onsets on irregular traces, and the lag that best aligns two tracks.
//
// Clocks, all in seconds of the stream (the audio the worklet has consumed since the microphone
// started; stream time 0 entered the worklet at context time `origin`):
// - audible: AudioContext.getOutputTimestamp() maps an animation frame's time onto the context
//   time being heard, minus the origin (the "audio clock" of the targets);
// - render: the page's own estimate of how much audio the worklet has consumed (StreamClock),
//   the clock the page draws by; it runs ahead of the audible clock by the output latency.

/** Render quantum of the Web Audio API (samples). */
export const QUANTUM = 128;

export function median(values) {
  const v = values.filter((x) => Number.isFinite(x)).sort((a, b) => a - b);
  if (!v.length) return null;
  return v.length % 2 ? v[(v.length - 1) / 2] : (v[v.length / 2 - 1] + v[v.length / 2]) / 2;
}

export function quantile(values, q) {
  const v = values.filter((x) => Number.isFinite(x)).sort((a, b) => a - b);
  return v.length ? v[Math.min(v.length - 1, Math.floor(q * v.length))] : null;
}

/** Context time of stream time 0, from every face message (constant in a healthy stream). */
export function streamOrigin(faces, sampleRate) {
  const origins = faces.map((f) => f.contextTime + QUANTUM / sampleRate - f.streamTime);
  return { origin: median(origins), spread: quantile(origins, 0.99) - quantile(origins, 0.01) };
}

/** Each drawn frame on the audible and the render clock: [{audible, render, lipHeight}]. */
export function drawnOnClocks(drawn, origin) {
  return drawn
    .filter((d) => d.outputPerformanceTime !== null && d.outputPerformanceTime > 0)
    .map((d) => ({
      audible: d.outputContextTime + (d.at - d.outputPerformanceTime) / 1000 - origin,
      render: d.streamTime,
      lipHeight: d.lipHeight,
    }));
}

/** A track sampled at increasing times, linearly interpolated (NaN outside it). */
export function interpolator(times, values) {
  return (t) => {
    if (!(t >= times[0] && t <= times[times.length - 1])) return NaN;
    let lo = 0;
    let hi = times.length - 1;
    while (hi - lo > 1) {
      const mid = (lo + hi) >> 1;
      if (times[mid] <= t) lo = mid;
      else hi = mid;
    }
    const span = times[hi] - times[lo];
    const a = span > 0 ? (t - times[lo]) / span : 0;
    return values[lo] + (values[hi] - values[lo]) * a;
  };
}

export function pearson(a, b) {
  const n = a.length;
  let ma = 0;
  let mb = 0;
  for (let i = 0; i < n; i++) {
    ma += a[i];
    mb += b[i];
  }
  ma /= n;
  mb /= n;
  let sab = 0;
  let saa = 0;
  let sbb = 0;
  for (let i = 0; i < n; i++) {
    sab += (a[i] - ma) * (b[i] - mb);
    saa += (a[i] - ma) ** 2;
    sbb += (b[i] - mb) ** 2;
  }
  return saa > 0 && sbb > 0 ? sab / Math.sqrt(saa * sbb) : NaN;
}

/**
 * The lag (s) at which `reference(t - lag)` best correlates with the samples (t, v): positive =
 * the samples are late. Lags from `from` to `to` in 1 ms steps; also the correlation at lag 0.
 */
export function bestLag(samples, reference, { from = -0.1, to = 0.25 } = {}) {
  let best = { lagMs: null, r: -Infinity };
  let atZero = NaN;
  for (let ms = Math.round(from * 1000); ms <= Math.round(to * 1000); ms++) {
    const xs = [];
    const ys = [];
    for (const s of samples) {
      const y = reference(s.t - ms / 1000);
      if (Number.isFinite(y) && Number.isFinite(s.v)) {
        xs.push(s.v);
        ys.push(y);
      }
    }
    if (xs.length < 50) continue;
    const r = pearson(xs, ys);
    if (ms === 0) atZero = r;
    if (r > best.r) best = { lagMs: ms, r };
  }
  return { ...best, rAtZero: atZero };
}

/**
 * Onset and release of an irregular trace [{t, v}] against bursts [{onset, offset}] (stream
 * seconds), as bench/latency.mjs does for quantum traces: the first time the trace reaches 50 %
 * of the way from its level in the 300 ms before the burst to its peak during it, minus the
 * onset; release: back below that, minus the burst's end. Medians over the bursts.
 */
export function onsets(trace, bursts) {
  const values = trace.map((s) => s.v);
  const range = Math.max(...values) - Math.min(...values);
  const per = [];
  for (const { onset, offset } of bursts) {
    const before = trace.filter((s) => s.t >= onset - 0.3 && s.t < onset).map((s) => s.v);
    const during = trace.filter((s) => s.t >= onset && s.t <= offset + 0.3);
    if (before.length < 3 || during.length < 3) {
      per.push({ onset, responded: false, reason: 'not recorded' });
      continue;
    }
    const baseline = median(before);
    const peak = Math.max(...during.map((s) => s.v));
    if (!(range > 0 && peak - baseline > 0.1 * range)) {
      per.push({ onset, responded: false, reason: 'no opening' });
      continue;
    }
    const half = baseline + 0.5 * (peak - baseline);
    const up = during.find((s) => s.v >= half);
    const down = trace.find((s) => s.t >= Math.max(offset, up.t) && s.v < half);
    per.push({ onset, responded: true, onsetMs: (up.t - onset) * 1000, releaseMs: down ? (down.t - offset) * 1000 : null });
  }
  const ok = per.filter((b) => b.responded);
  return {
    bursts: bursts.length,
    responded: ok.length,
    onsetMs: median(ok.map((b) => b.onsetMs)),
    releaseMs: median(ok.map((b) => b.releaseMs)),
    perBurst: per,
  };
}

/**
 * Stream time -> file time from the page's 10 ms levels aligned to the looping input file
 * window by window (`piecewiseAlignment`: level k + shift ms is file time; the fake microphone
 * drops or repeats a few ms under load, so one offset and drift would not do). Returns a function
 * of stream seconds giving file seconds (modulo the loop), or NaN before the first aligned window.
 */
export function fileClock(alignment, loopSeconds) {
  const windows = alignment.windows.filter((w) => w.shiftMs !== null);
  return (t) => {
    const k = t * 100;
    let w = null;
    for (const candidate of windows) {
      if (candidate.from <= k) w = candidate;
      else break;
    }
    if (!w) return NaN;
    const f = t + w.shiftMs / 1000;
    return ((f % loopSeconds) + loopSeconds) % loopSeconds;
  };
}
