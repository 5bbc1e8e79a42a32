// The project's speed and latency targets, and the printed tables of bench/results.json. Repeated
// timings are reported as the median run with the fastest and slowest as its spread.
import { drawnLines, drawnTargets } from './drawn-report.mjs';

const ENGINES = ['ours', 'headaudio', 'wlipsync'];

function median(v) {
  if (!v?.length) return null;
  const s = [...v].sort((a, b) => a - b);
  return s.length % 2 ? s[(s.length - 1) / 2] : (s[s.length / 2 - 1] + s[s.length / 2]) / 2;
}

/** Milliseconds of CPU per 40 ms of audio in the worklet, per engine: the median run, and the
 * fastest and slowest runs as its spread. */
export function workletPer40(results) {
  const cpu = results.browser?.workletCpu;
  if (!cpu) return null;
  const frames = cpu.audioSeconds / 0.04;
  const out = {};
  for (const e of ENGINES) {
    const runs = cpu.ms[e];
    out[e] = { median: median(runs) / frames, min: Math.min(...runs) / frames, max: Math.max(...runs) / frames, runs: runs.length };
  }
  return out;
}

/** The worklet soak: face rate, how far faces lag the audio clock, memory. */
export function soakSummary(b) {
  const reps = b?.soak?.reports;
  if (!reps?.length) return null;
  const perFace = b.sampleRate * 0.04;
  // Decisions against the audio consumed; runs recorded before `decisions` existed count faces.
  const lags = reps.map((r) => Math.floor((r.quanta * 128) / perFace) - (r.decisions ?? r.faces));
  const last = reps[reps.length - 1];
  const seconds = (last.quanta * 128) / b.sampleRate;
  return {
    reports: reps.length,
    seconds,
    faces: last.faces,
    facesPerSecond: last.faces / seconds,
    lagMin: Math.min(...lags),
    lagMax: Math.max(...lags),
    memoryFirst: reps[0].memoryBytes,
    memoryLast: last.memoryBytes,
    dropped: last.dropped,
    cpuPer40: last.cpuMs / (seconds / 0.04),
  };
}

export function targetsOf(results) {
  const t = [];
  const w = workletPer40(results);
  const add = (name, target, measured, pass, unit = '') => t.push({ name, target, measured, unit, pass: measured === null || measured === undefined ? null : pass });
  if (w) {
    add('real-time step per 40 ms in the worklet (median)', '<= 0.1 ms', w.ours.median, w.ours.median <= 0.1, 'ms');
    const fastest = Math.min(w.headaudio.median, w.wlipsync.median);
    add('speed vs the fastest peer (peer ms / our ms)', '>= 2x', fastest / w.ours.median, fastest / w.ours.median >= 2, 'x');
  }
  const nw = results.browser?.nodeWasm;
  if (nw) {
    add('real-time step per 40 ms, same wasm in V8 (Node), CPU time, mean', '<= 0.1 ms', nw.live.ours.mean, nw.live.ours.mean <= 0.1, 'ms');
    const fastestCpu = Math.min(nw.live.headaudio.mean, nw.live.wlipsync.mean);
    add('speed vs the fastest peer, V8 CPU time', '>= 2x', fastestCpu / nw.live.ours.mean, fastestCpu / nw.live.ours.mean >= 2, 'x');
  }
  const exact = results.browser?.fileMode?.exact?.timesRealTime;
  add('exact offline synthesis in wasm (Worker, median run)', '>= 100x real time', exact ?? null, exact >= 100, 'x');
  const exactCpu = nw?.file?.exact?.timesRealTime;
  add('exact offline synthesis, same wasm in V8, CPU time, median run', '>= 100x real time', exactCpu ?? null, exactCpu >= 100, 'x');
  const onset = results.browser?.latency?.aah?.ours?.onsetLagMs;
  add('onset latency, "aah" bursts (50 % of peak)', '<= 40 ms', onset ?? null, onset <= 40, 'ms');
  const parse = results.browser?.fetchParse?.parse?.p50;
  add('model parse (Worker, median)', '<= 20 ms', parse ?? null, parse <= 20, 'ms');
  const sk = soakSummary(results.browser);
  if (sk) add(`worklet soak ${Math.round(sk.seconds)} s: faces lag the audio clock by a constant (spread in faces), memory flat`, 'spread <= 1, memory unchanged', sk.lagMax - sk.lagMin, sk.lagMax - sk.lagMin <= 1 && sk.memoryFirst === sk.memoryLast, 'faces');
  const ns = results.native?.soak;
  if (ns) add(`native soak ${ns.audio_seconds} s: no allocation, delay spread (ms)`, '0 allocations, spread <= 2.67 ms', ns.delay_max_ms - ns.delay_min_ms, ns.allocations_while_streaming === 0 && ns.delay_max_ms - ns.delay_min_ms <= 2.67 + 1e-6, 'ms');
  drawnTargets(results.drawn, add);
  const gz = results.sizes?.wasmGzipBytes;
  add('wasm gzipped', '<= 400 KB', gz === undefined ? null : gz / 1000, gz <= 400_000, 'KB');
  return t;
}

/** Feature extraction speed from one run: native (benches/pipeline.rs), the wasm export in Node
 * and in a Chromium Worker (bench/web/frontend.js), in seconds of audio per second. */
export function frontEndSection({ native, node, chromium, loadAverage, simd }) {
  const stage = (key) => native?.stages?.[key]?.audio_seconds_per_second ?? null;
  const wasm = (m, extra) => (m ? { ...extra, batch: m.batch.audioSecondsPerSecond, streaming: m.streaming.audioSecondsPerSecond, range: { batch: m.batch.timesRealTimeRange, streaming: m.streaming.timesRealTimeRange }, frames: { batch: m.batch.frames, streaming: m.streaming.frames }, medianMs: { batch: m.batch.medianMs, streaming: m.streaming.medianMs }, runs: m.batch.ms.length, modelConfig: m.modelConfig } : null);
  const cm = chromium?.frontEnd;
  return {
    generatedAt: new Date().toISOString(),
    unit: 'seconds of audio per second (median run; range from the slowest to the fastest run)',
    audioSeconds: native?.audio_seconds ?? node?.audioSeconds ?? cm?.audioSeconds ?? null,
    sampleRate: native?.sample_rate ?? node?.sampleRate ?? cm?.sampleRate ?? null,
    block: node?.block ?? cm?.block ?? 128,
    simd: simd ?? null,
    native: native ? { clock: native.clock, model: native.model, batch: stage('frontend_batch'), streaming: stage('frontend_streaming'), runs: native.runs } : null,
    wasmNode: wasm(node, { clock: 'process CPU time', node: node?.node }),
    wasmChromium: wasm(cm, { clock: 'performance.now() in a Worker', browser: chromium?.userAgent?.match(/Chrom\w*\/[\d.]+/)?.[0] ?? null, crossOriginIsolated: cm?.crossOriginIsolated ?? null }),
    loadAverage,
  };
}

/** The front-end table: one row per mode, native and wasm side by side. */
export function frontEndLines(fe) {
  const cell = (m, key) => {
    if (!m) return 'n/a';
    const range = m.range?.[key];
    return range ? `${f(m[key], 0)} (${f(range[0], 0)}-${f(range[1], 0)})` : f(m[key], 0);
  };
  const ratio = (m, key) => (m && fe.native?.[key] ? `, ${f(m[key] / fe.native[key], 2)} of native` : '');
  return [
    '',
    `front end, seconds of audio per second: median of ${fe.native?.runs ?? fe.wasmNode?.runs ?? 'n/a'} runs (slowest-fastest); ${f(fe.audioSeconds, 1)} s of espeak-ng speech at ${fe.sampleRate} Hz; ${simdText(fe.simd)}`,
    `| front end | native (${fe.native?.clock ?? 'n/a'}) | wasm in Node ${fe.wasmNode?.node ?? ''} (process CPU time) | wasm in ${fe.wasmChromium?.browser ?? 'Chromium'} Worker (performance.now()) |`,
    '|---|---:|---:|---:|',
    `| batch | ${cell(fe.native, 'batch')} | ${cell(fe.wasmNode, 'batch')}${ratio(fe.wasmNode, 'batch')} | ${cell(fe.wasmChromium, 'batch')}${ratio(fe.wasmChromium, 'batch')} |`,
    `| streaming, ${fe.block}-sample blocks | ${cell(fe.native, 'streaming')} | ${cell(fe.wasmNode, 'streaming')}${ratio(fe.wasmNode, 'streaming')} | ${cell(fe.wasmChromium, 'streaming')}${ratio(fe.wasmChromium, 'streaming')} |`,
  ];
}

/** What the built module's code section says about SIMD (bench/wasm-simd.mjs). */
function simdText(simd) {
  if (!simd) return 'wasm SIMD use not inspected';
  return simd.usesSimd ? `the wasm uses SIMD (${simd.simdInstructions} v128 instructions in ${simd.functions} functions)` : `the wasm uses no SIMD instruction (${simd.functions} functions)`;
}

/** A speed as "median (slowest-fastest)". */
function speedText(m) {
  const range = m.timesRealTimeRange;
  return range ? `${f(m.timesRealTime, 0)}x (${f(range[0], 0)}-${f(range[1], 0)})` : `${f(m.timesRealTime, 0)}x`;
}

const f = (x, d = 2) => (x === null || x === undefined || Number.isNaN(x) ? 'n/a' : Number(x).toFixed(d));

export function printTable(r) {
  const lines = [];
  const n = r.native;
  if (n) {
    lines.push('', `native (${n.clock}, ${f(n.audio_seconds, 1)} s of speech at ${n.sample_rate} Hz, median of ${n.runs} runs with the slowest-fastest range)`, '| stage | x real time | notes |', '|---|---:|---|');
    for (const s of Object.values(n.stages)) {
      const notes = s.mean_us_per_face ? `${f(s.mean_us_per_face, 1)} us mean, ${f(s.p99_us_per_face, 1)} us p99 per 40 ms` : '';
      const range = s.slowest_audio_seconds_per_second === undefined ? '' : ` (${f(s.slowest_audio_seconds_per_second, 0)}-${f(s.fastest_audio_seconds_per_second, 0)})`;
      lines.push(`| ${s.label} | ${f(s.audio_seconds_per_second, 0)}${range} | ${notes} |`);
    }
    if (n.soak) lines.push(`| soak: ${n.soak.audio_seconds} s streamed | | ${n.soak.faces}/${n.soak.expected_faces} faces, ${n.soak.allocations_while_streaming} allocations, delay ${f(n.soak.delay_min_ms, 1)}..${f(n.soak.delay_max_ms, 1)} ms |`);
  }
  if (r.training && !r.training.skipped) {
    lines.push(`| training (${r.training.clips} clips, ${f(r.training.audioSeconds / 60, 1)} min of video, ${r.training.cpus} cores) | | ${f(r.training.trainSeconds, 1)} s training, ${f(r.training.wallSeconds, 1)} s with loading |`);
  }
  const b = r.browser;
  const w = workletPer40(r);
  if (b && w) {
    lines.push('', `browser (${b.userAgent.match(/Chrom\w*\/[\d.]+/)?.[0] ?? 'Chromium'}, ${b.sampleRate} Hz, same audio for every engine; worklet: median of ${w.ours.runs} runs, fastest-slowest)`, '| engine | worklet ms / 40 ms (median, fastest-slowest) | Worker ms / 40 ms (mean, p99) | peer / ours | first movement / onset / release lag "aah" (ms) | onset / release lag tone (ms) |', '|---|---:|---:|---:|---:|---:|');
    for (const e of ENGINES) {
      const pf = b.perFrame[e];
      const la = b.latency.aah[e];
      const lt = b.latency.tone[e];
      lines.push(`| ${e} | ${f(w[e].median, 3)}, ${f(w[e].min, 3)}-${f(w[e].max, 3)} | ${f(pf.mean, 3)}, ${f(pf.p99, 3)} | ${e === 'ours' ? '1' : f(w[e].median / w.ours.median, 1)} | ${f(la.moveLagMs, 0)} / ${f(la.onsetLagMs, 0)} / ${f(la.releaseLagMs, 0)} (${la.responded}/${la.bursts}) | ${f(lt.onsetLagMs, 0)} / ${f(lt.releaseLagMs, 0)} (${lt.responded}/${lt.bursts}) |`);
    }
    const lu = b.latency.aah.ours_unsmoothed;
    if (lu) lines.push(`| ours, smoothing off | | | | ${f(lu.moveLagMs, 0)} / ${f(lu.onsetLagMs, 0)} / ${f(lu.releaseLagMs, 0)} (${lu.responded}/${lu.bursts}) | ${f(b.latency.tone.ours_unsmoothed.onsetLagMs, 0)} / ${f(b.latency.tone.ours_unsmoothed.releaseLagMs, 0)} |`);
    const nw = b.nodeWasm;
    if (nw) {
      lines.push('', `same wasm and JS in Node ${nw.node} (V8), process CPU time per 40 ms: mean / p99`);
      lines.push(`| ${ENGINES.map((e) => `${e} ${f(nw.live[e].mean, 3)} / ${f(nw.live[e].p99, 3)} ms`).join(' | ')} |`);
      lines.push(`file mode, x real time, median of ${nw.file.exact.runs} runs (slowest-fastest): exact ${speedText(nw.file.exact)}, paper ${speedText(nw.file.paper)}, realtime ${speedText(nw.file.realtime)}; model parse ${f(nw.parse.p50, 1)} ms (median)`);
    }
    const fm = b.fileMode;
    lines.push('', `file mode in a Worker (${f(fm.audioSeconds, 1)} s), x real time, median of ${fm.exact.runs} runs (slowest-fastest): exact ${speedText(fm.exact)}, paper ${speedText(fm.paper)}, realtime ${speedText(fm.realtime)}`);
    lines.push(`model fetch ${f(b.fetchParse.fetch.p50, 1)} ms + parse ${f(b.fetchParse.parse.p50, 1)} ms (Worker, median of ${b.fetchParse.parse.n}); LiveSynth construction in the worklet ${f(b.workletConstruct.msEach, 1)} ms`);
    if (r.sizes) lines.push(`sizes: wasm ${f(r.sizes.wasmBytes / 1000, 0)} KB (${f(r.sizes.wasmGzipBytes / 1000, 0)} KB gzipped; ${simdText(r.sizes.simd)}), model ${f(r.sizes.modelBytes / 1000, 0)} KB (${f(r.sizes.modelGzipBytes / 1000, 0)} KB gzipped)`);
    const sk = soakSummary(b);
    if (sk) {
      lines.push(`worklet soak: ${f(sk.seconds, 0)} s of real time, ${sk.faces} faces (${f(sk.facesPerSecond, 4)} per s); faces behind the audio clock ${sk.lagMin}..${sk.lagMax} over ${sk.reports} reports; wasm memory ${sk.memoryFirst} -> ${sk.memoryLast} bytes; ${sk.dropped} dropped; ${f(sk.cpuPer40, 3)} ms CPU per 40 ms (summed Date.now() deltas)`);
    }
  }
  lines.push(...drawnLines(r.drawn));
  if (r.frontEnd) lines.push(...frontEndLines(r.frontEnd));
  lines.push('', '| target | wanted | measured | met |', '|---|---|---:|---|');
  for (const t of r.targets) lines.push(`| ${t.name} | ${t.target} | ${f(t.measured, 3)} ${t.unit} | ${t.pass === null ? 'not measured' : t.pass ? 'yes' : 'NO'} |`);
  console.log(lines.join('\n'));
}
