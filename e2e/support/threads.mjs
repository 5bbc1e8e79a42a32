// Threads of a Chromium launched by a test or a benchmark, and their CPU time from the kernel
// (/proc/<pid>/task/<tid>/schedstat: nanoseconds on a CPU), a clock that resolves what the
// AudioWorklet's Date.now() cannot and that does not count time spent waiting for a core.
import { readdirSync, readFileSync } from 'node:fs';

/** The page's audio thread: Chromium runs an AudioWorklet on the renderer's "Realtime
 * AudioWorklet thread" (thread names are cut to 15 characters). The audio service's
 * "AudioWorkerThread", in another process, is not it: its time does not change with the page's
 * processor. */
export const AUDIO_THREAD = /^Realtime AudioW/;

/** Processes whose command line contains `marker`. */
export function processesWith(marker) {
  return readdirSync('/proc').filter((n) => /^\d+$/.test(n)).filter((n) => {
    try {
      return readFileSync(`/proc/${n}/cmdline`, 'utf8').includes(marker);
    } catch {
      return false;
    }
  }).map(Number);
}

/** Threads of the processes `roots` and below whose name matches `pattern`: [{pid, tid, comm}]. */
export function threadsBelow(roots, pattern) {
  const children = new Map();
  for (const name of readdirSync('/proc')) {
    if (!/^\d+$/.test(name)) continue;
    try {
      const stat = readFileSync(`/proc/${name}/stat`, 'utf8');
      const ppid = Number(stat.slice(stat.lastIndexOf(')') + 2).split(' ')[1]);
      if (!children.has(ppid)) children.set(ppid, []);
      children.get(ppid).push(Number(name));
    } catch {
      // The process ended while we looked.
    }
  }
  const out = [];
  const queue = [...roots];
  const seen = new Set();
  while (queue.length) {
    const pid = queue.shift();
    if (seen.has(pid)) continue;
    seen.add(pid);
    queue.push(...(children.get(pid) ?? []));
    let tids = [];
    try {
      tids = readdirSync(`/proc/${pid}/task`);
    } catch {
      continue;
    }
    for (const tid of tids) {
      try {
        const comm = readFileSync(`/proc/${pid}/task/${tid}/comm`, 'utf8').trim();
        if (pattern.test(comm)) out.push({ pid, tid: Number(tid), comm });
      } catch {
        // The thread ended.
      }
    }
  }
  return out;
}

/** Nanoseconds a thread has run on a CPU (/proc/<pid>/task/<tid>/schedstat, first field). */
export function threadCpuNs({ pid, tid }) {
  try {
    return Number(readFileSync(`/proc/${pid}/task/${tid}/schedstat`, 'utf8').split(' ')[0]);
  } catch {
    return NaN;
  }
}
