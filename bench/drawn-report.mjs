// The drawn-mouth part of the bench report: its table and its targets (bench/drawn.mjs measures).

const f = (x, d = 1) => (x === null || x === undefined || !Number.isFinite(x) ? 'n/a' : Number(x).toFixed(d));

/** The drawn-mouth table. */
export function drawnLines(d) {
  if (!d) return [];
  const lines = ['', `drawn mouth, demo page in headless Chromium (${d.aah?.sampleRate ?? '?'} Hz, ${f(d.aah?.drawnFps, 0)} drawn frames/s; audible clock = getOutputTimestamp(), render clock ${f(d.aah?.renderAheadOfAudibleMs, 1)} ms ahead; load average ${f(d.loadAverageBefore?.[0], 1)} before, ${f(d.loadAverageAfter?.[0], 1)} after)`];
  lines.push('| figure | audible clock | render clock |', '|---|---:|---:|');
  const a = d.aah;
  if (a?.drawn) {
    lines.push(`| "aah" onset, drawn mouth (50 % of peak) | ${f(a.drawn.onsetMs)} ms (${a.drawn.responded}/${a.drawn.bursts}) | ${f(a.drawnRenderClock.onsetMs)} ms |`);
    lines.push(`| "aah" release, drawn mouth | ${f(a.drawn.releaseMs)} ms | ${f(a.drawnRenderClock.releaseMs)} ms |`);
    lines.push(`| "aah" onset, face stream (end of the completing quantum) | ${f(a.faceStream.onsetMs)} ms (${a.faceStream.responded}/${a.faceStream.bursts}) | |`);
  }
  const g = d.grid;
  if (g?.drawnVsDecoder) {
    const lag = (x) => `${f(x.lagMs, 0)} ms (r ${f(x.r, 3)}; r at 0: ${f(x.rAtZero, 3)})`;
    lines.push(`| lag drawn vs the decoder's own track, ${g.clips.length} GRID ${g.split} clips | ${lag(g.drawnVsDecoder)} | ${lag(g.drawnVsDecoderRenderClock)} |`);
    lines.push(`| lag drawn vs the real speaker | ${lag(g.drawnVsSpeaker)} | ${lag(g.drawnVsSpeakerRenderClock)} |`);
    lines.push(`| lag decoder track vs the real speaker (control) | ${lag(g.decoderVsSpeaker)} | |`);
  }
  for (const [name, s] of [['aah', a], ['GRID', g]]) {
    const w = s?.worklet;
    if (!w) continue;
    const threads = (s.audioThreads ?? []).map((t) => `${t.comm} ${f(t.cpuMsPer40, 3)} ms`).join(', ') || 'not found';
    lines.push(`worklet while drawing (${name}): ${f(w.meanMs, 3)} ms per 40 ms (mean of ${w.frames} frames, ${w.clock}), p99 ${f(w.p99Ms, 2)} ms${w.clockStepMs ? ' (1 ms clock: not resolved)' : ''}; whole run ${f(w.sessionMs, 3)} ms = meter and engine ${f(w.computeMs, 3)} + messages ${f(w.postMs, 3)}; audio thread CPU (schedstat): ${threads}`);
  }
  const rp = d.grid?.processorReplay;
  if (rp?.phases) {
    const ph = rp.phases;
    const row = (p) => `CPU ${f(p.cpuMsPer40, 3)} ms (kernel); wall mean ${f(p.perFrameMs.mean, 3)}, p99 ${f(p.perFrameMs.p99, 3)} ms (performance.now()); ${f(p.messagesPerSecond, 0)} messages/s`;
    lines.push(`the page's processor in a Worker of the drawing page, per 40 ms of audio (${rp.rate} Hz, ${rp.seconds} s each):`);
    lines.push(`  quantum by quantum in real time: ${row(ph.paced)}`);
    lines.push(`  the same without posting messages: ${row(ph.silent)}`);
    lines.push(`  the real-time loop alone, no processor: ${row(ph.pacing)}`);
    lines.push(`  back to back (tight loop): ${row(ph.tight)}`);
    lines.push(`  so the processor quantum by quantum: ${f(ph.paced.cpuMsPer40 - ph.pacing.cpuMsPer40, 3)} ms CPU, of which messages ${f(ph.paced.cpuMsPer40 - ph.silent.cpuMsPer40, 3)} ms; back to back ${f(ph.tight.cpuMsPer40, 3)} ms`);
  } else if (rp?.error) lines.push(`processor replay failed: ${rp.error.split('\n')[0]}`);
  const at = d.audioThread;
  if (at) {
    const engine = at.engineGrid?.cpuMsPer40 ?? at.engineAah?.cpuMsPer40;
    lines.push(`audio thread CPU per 40 ms (/proc schedstat, ${at.graphOnly.sampleRate} Hz): Chromium's graph with a no-op worklet ${f(at.graphOnly.cpuMsPer40, 3)} ms; the page with the level meter only ${f(at.meterOnly.cpuMsPer40, 3)} ms; the page with lip sync ${f(engine, 3)} ms, of which our processor ${f(engine - at.graphOnly.cpuMsPer40, 3)} ms`);
  }
  return lines;
}

/** Targets of the live page, in the shape of report.mjs's target rows (`add(name, target,
 * measured, pass, unit)`). */
export function drawnTargets(d, add) {
  if (!d) return;
  const onset = d.aah?.drawn?.onsetMs;
  add('onset on the drawn mouth, "aah" bursts (audible clock)', '<= 50 ms', onset ?? null, onset <= 50, 'ms');
  const stream = d.aah?.faceStream?.onsetMs;
  add('onset on the face stream in the live page, "aah" bursts', '<= 40 ms', stream ?? null, stream <= 40, 'ms');
  const lagDecoder = d.grid?.drawnVsDecoder?.lagMs;
  add('lag aligning the drawn lip height with the decoder\'s track (GRID)', '<= 40 ms', lagDecoder ?? null, lagDecoder <= 40, 'ms');
  const lagSpeaker = d.grid?.drawnVsSpeaker?.lagMs;
  add('lag aligning the drawn lip height with the real speaker (GRID)', '<= 40 ms', lagSpeaker ?? null, lagSpeaker <= 40, 'ms');
  const paced = d.grid?.processorReplay?.phases?.paced;
  if (paced) {
    const own = paced.cpuMsPer40 - d.grid.processorReplay.phases.pacing.cpuMsPer40;
    add('the page\'s processor per 40 ms, quantum by quantum while the page draws (CPU time)', '<= 0.25 ms', own, own <= 0.25, 'ms');
    add('the same, wall time p99 (performance.now())', '<= 1 ms', paced.perFrameMs.p99, paced.perFrameMs.p99 <= 1, 'ms');
  }
  const w = d.grid?.worklet ?? d.aah?.worklet;
  if (w && !w.clockStepMs) add('live page worklet time per 40 ms, p99', '<= 1 ms', w.p99Ms, w.p99Ms <= 1, 'ms');
}
