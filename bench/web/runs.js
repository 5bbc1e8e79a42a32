// Repeated timings summarised the same way everywhere in the bench (Worker, Node, the report):
// the median run, with the fastest and slowest as its spread. Shared by the browser and Node.

/** Median, min and max of the run times `ms`, and the speed they give on `audioSeconds`. */
export function summariseRuns(ms, audioSeconds) {
  const sorted = [...ms].sort((a, b) => a - b);
  const n = sorted.length;
  if (n === 0) throw new Error('no timed runs to summarise');
  const medianMs = n % 2 ? sorted[(n - 1) / 2] : (sorted[n / 2 - 1] + sorted[n / 2]) / 2;
  const out = { ms, runs: n, medianMs, minMs: sorted[0], maxMs: sorted[n - 1] };
  if (audioSeconds !== undefined) {
    // Speed of the median run; the spread in speed comes from the slowest and fastest runs.
    out.timesRealTime = (audioSeconds * 1000) / medianMs;
    out.timesRealTimeRange = [(audioSeconds * 1000) / out.maxMs, (audioSeconds * 1000) / out.minMs];
  }
  return out;
}
