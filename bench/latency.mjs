// Onset and release lag of a mouth-opening trace against known bursts, the same way for every
// engine: the trace holds the opening after each 128-sample quantum, i.e. at the moment a page
// could first show it. Lag = when the opening first crosses 50 % of the way from its level before
// the burst to its peak during the burst, minus the burst's onset (or, falling back, its end).
const QUANTUM = 128;

function median(values) {
  if (!values.length) return null;
  const v = [...values].sort((a, b) => a - b);
  return v.length % 2 ? v[(v.length - 1) / 2] : (v[v.length / 2 - 1] + v[v.length / 2]) / 2;
}

export function analyseLatency(traces, bursts, rate) {
  const out = {};
  for (const [engine, trace] of Object.entries(traces)) {
    const timeOf = (q) => ((q + 1) * QUANTUM) / rate;
    const index = (t) => Math.max(0, Math.min(trace.length - 1, Math.floor((t * rate) / QUANTUM)));
    const range = Math.max(...trace) - Math.min(...trace);
    const per = [];
    for (const { onset, offset } of bursts) {
      const before = trace.slice(index(onset - 0.3), index(onset));
      const baseline = median(before) ?? 0;
      let peak = -Infinity;
      for (let q = index(onset); q <= index(offset + 0.3); q++) peak = Math.max(peak, trace[q]);
      if (!(peak - baseline > 0.1 * range) || range <= 0) {
        per.push({ onset, responded: false });
        continue;
      }
      const half = baseline + 0.5 * (peak - baseline);
      // First visible movement (10 % of the way), to tell detection from the opening's rise.
      let qMove = index(onset);
      while (qMove < trace.length && trace[qMove] < baseline + 0.1 * (peak - baseline)) qMove++;
      let qOn = index(onset);
      while (qOn < trace.length && trace[qOn] < half) qOn++;
      let qOff = Math.max(qOn, index(offset));
      while (qOff < trace.length && trace[qOff] >= half) qOff++;
      per.push({ onset, responded: true, moveLagMs: (timeOf(qMove) - onset) * 1000, onsetLagMs: (timeOf(qOn) - onset) * 1000, releaseLagMs: (timeOf(qOff) - offset) * 1000, peak, baseline });
    }
    const ok = per.filter((b) => b.responded);
    out[engine] = {
      bursts: bursts.length,
      responded: ok.length,
      moveLagMs: median(ok.map((b) => b.moveLagMs)),
      onsetLagMs: median(ok.map((b) => b.onsetLagMs)),
      releaseLagMs: median(ok.map((b) => b.releaseLagMs)),
      perBurst: per,
    };
  }
  return out;
}
