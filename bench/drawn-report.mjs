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
  for (const [name, s] of [['aah', a], ['GRID', g], ['GRID, faces posted', d.gridMessages]]) {
    const w = s?.worklet;
    if (!w) continue;
    const threads = (s.audioThreads ?? []).map((t) => `${t.comm} ${f(t.cpuMsPer40, 3)} ms`).join(', ') || 'not found';
    lines.push(`worklet while drawing (${name}, transport ${s.transport ?? '?'}): ${f(w.meanMs, 3)} ms per 40 ms (mean of ${w.frames} frames, ${w.clock}), p99 ${f(w.p99Ms, 2)} ms${w.clockStepMs ? ' (1 ms clock: not resolved)' : ''}; whole run ${f(w.sessionMs, 3)} ms = meter and engine ${f(w.computeMs, 3)} + faces out ${f(w.postMs, 3)}; audio thread CPU (schedstat): ${threads}`);
  }
  const rp = d.grid?.processorReplay;
  if (rp?.phases) {
    const ph = rp.phases;
    const row = (p) => `CPU ${f(p.cpuMsPer40, 3)} ms (kernel); wall mean ${f(p.perFrameMs.mean, 3)}, p99 ${f(p.perFrameMs.p99, 3)} ms (performance.now()); ${f(p.messagesPerSecond, 0)} messages/s`;
    lines.push(`the page's processor in a Worker of the drawing page, per 40 ms of audio (${rp.rate} Hz, ${rp.seconds} s each):`);
    lines.push(`  quantum by quantum in real time, faces through shared memory: ${row(ph.shared)}`);
    lines.push(`  the same, faces posted in batches (no COOP/COEP): ${row(ph.message)}`);
    lines.push(`  the posted path with a port that drops the messages: ${row(ph.silent)}`);
    lines.push(`  the real-time loop alone, no processor: ${row(ph.pacing)}`);
    lines.push(`  back to back (tight loop), shared memory: ${row(ph.tight)}`);
    const own = replayCosts(rp);
    lines.push(`  so the processor quantum by quantum: shared memory ${f(own.shared, 3)} ms CPU, posted ${f(own.message, 3)} ms (of which posting ${f(own.posting, 3)} ms); back to back ${f(ph.tight.cpuMsPer40, 3)} ms`);
  } else if (rp?.error) lines.push(`processor replay failed: ${rp.error.split('\n')[0]}`);
  const abShared = d.grid?.processorAB;
  const abPosted = d.gridMessages?.processorAB;
  if (abShared || abPosted) {
    const ab = (x) => (x ? `${f(x.processorMsPer40, 3)} ms (whole thread ${f(x.connectedMsPer40, 3)} connected, p99 ${f(x.connectedP99Ms, 3)}; ${f(x.idleMsPer40, 3)} idle, p99 ${f(x.idleP99Ms, 3)})` : 'n/a');
    const shape = abShared ?? abPosted;
    lines.push(`our processor on the page's audio thread ("Realtime AudioWorklet thread"), CPU per 40 ms from schedstat, microphone connected minus disconnected (${shape.rounds} x ${shape.seconds} s each, taking turns; p99 over ${shape.windowMs} ms windows):`);
    lines.push(`  faces through shared memory: ${ab(abShared)}`);
    lines.push(`  faces posted (no COOP/COEP): ${ab(abPosted)}`);
  }
  const at = d.audioThread;
  if (at) {
    const engine = at.engineGrid?.cpuMsPer40 ?? at.engineAah?.cpuMsPer40;
    const posted = at.engineGridMessages?.cpuMsPer40;
    lines.push(`audio thread CPU per 40 ms (/proc schedstat, ${at.graphOnly.sampleRate} Hz): Chromium's graph with a no-op worklet ${f(at.graphOnly.cpuMsPer40, 3)} ms; the page with the level meter only ${f(at.meterOnly.cpuMsPer40, 3)} ms; the page with lip sync ${f(engine, 3)} ms (shared memory; ${f(posted, 3)} ms with faces posted), of which our processor ${f(engine - at.graphOnly.cpuMsPer40, 3)} ms (${f(posted - at.graphOnly.cpuMsPer40, 3)} ms)`);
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
  for (const [label, ab] of [['faces through shared memory', d.grid?.processorAB], ['faces posted (no COOP/COEP)', d.gridMessages?.processorAB]]) {
    if (!ab) continue;
    add(`live page, our processor on the audio thread per 40 ms while drawing, ${label} (CPU)`, '<= 0.25 ms', ab.processorMsPer40, ab.processorMsPer40 <= 0.25, 'ms');
    add(`the whole audio thread per 40 ms, p99, ${label} (bounds ours)`, '<= 1 ms', ab.connectedP99Ms, ab.connectedP99Ms <= 1, 'ms');
  }
  const rp = d.grid?.processorReplay;
  if (rp?.phases?.shared) {
    for (const name of ['shared', 'message']) {
      add(`the processor replayed quantum by quantum in a Worker, ${name}, wall time per 40 ms p99 (performance.now())`, '<= 1 ms', rp.phases[name].perFrameMs.p99, rp.phases[name].perFrameMs.p99 <= 1, 'ms');
    }
  }
  const w = d.grid?.worklet ?? d.aah?.worklet;
  if (w && !w.clockStepMs) add('live page worklet time per 40 ms, p99', '<= 1 ms', w.p99Ms, w.p99Ms <= 1, 'ms');
}

/** The replayed processor's own CPU per 40 ms (kernel), less the real-time loop's, per path. */
export function replayCosts({ phases }) {
  return {
    shared: phases.shared.cpuMsPer40 - phases.pacing.cpuMsPer40,
    message: phases.message.cpuMsPer40 - phases.pacing.cpuMsPer40,
    posting: phases.message.cpuMsPer40 - phases.silent.cpuMsPer40,
  };
}
