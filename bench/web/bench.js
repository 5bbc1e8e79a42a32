// Bench page: loads the engines, runs every browser measurement and hands the numbers to
// bench/run.mjs through window.runBench().
import { Training } from '/node_modules/@met4citizen/headaudio/modules/training.mjs';

const log = (text) => {
  document.getElementById('log').textContent += `${text}\n`;
};

/** Mono 16-bit PCM WAV (as sox writes it) to Float32Array and rate. */
async function loadWav(url) {
  const bytes = await (await fetch(url)).arrayBuffer();
  const view = new DataView(bytes);
  let pos = 12;
  let rate = 0;
  let channels = 1;
  while (pos + 8 <= bytes.byteLength) {
    const id = String.fromCharCode(...new Uint8Array(bytes, pos, 4));
    const size = view.getUint32(pos + 4, true);
    if (id === 'fmt ') {
      channels = view.getUint16(pos + 10, true);
      rate = view.getUint32(pos + 12, true);
    } else if (id === 'data') {
      const n = Math.floor(size / 2 / channels);
      const out = new Float32Array(n);
      for (let i = 0; i < n; i++) out[i] = view.getInt16(pos + 8 + i * 2 * channels, true) / 32768;
      return { samples: out, rate };
    }
    pos += 8 + size + (size & 1);
  }
  throw new Error(`${url}: no data chunk`);
}

function ask(port, msg, transfer = []) {
  return new Promise((resolve, reject) => {
    const onMessage = (e) => {
      if (e.data.cmd !== msg.cmd) return;
      port.removeEventListener('message', onMessage);
      if (e.data.error) reject(new Error(`${msg.cmd}: ${e.data.error}`));
      else resolve(e.data.result);
    };
    port.addEventListener('message', onMessage);
    port.start?.();
    port.postMessage(msg, transfer);
  });
}

async function loadEngines() {
  const [ourModule, wlipModule, modelBytes, wlipProfile, head] = await Promise.all([
    WebAssembly.compileStreaming(fetch('/.work/pkg/lipsync_hmm_bg.wasm')),
    WebAssembly.compileStreaming(fetch('/node_modules/wlipsync/dist/wlipsync.wasm')),
    fetch('/work/model.lsm').then((r) => r.arrayBuffer()),
    fetch('/work/wlipsync-profile.json').then((r) => r.json()),
    new Training().loadModel('/node_modules/@met4citizen/headaudio/dist/model-en-mixed.bin'),
  ]);
  return { ourModule, wlipModule, modelBytes, wlipProfile, headModel: head.model };
}

async function workletNode(ctx, engines, live = false) {
  await ctx.audioWorklet.addModule('/worklet.js');
  return new AudioWorkletNode(ctx, 'bench-engines', {
    numberOfInputs: 1,
    numberOfOutputs: 1,
    outputChannelCount: [1],
    channelCount: 1,
    channelCountMode: 'explicit',
    processorOptions: { ...engines, live },
  });
}

/** Real-time soak: a looping recording through our engine in a running AudioContext. */
async function soak(ctx, engines, audio, seconds) {
  const node = await workletNode(ctx, engines, true);
  const reports = [];
  node.port.onmessage = (e) => {
    if (e.data.cmd === 'live') reports.push(e.data);
  };
  const buffer = ctx.createBuffer(1, audio.samples.length, audio.rate);
  buffer.copyToChannel(audio.samples, 0);
  const source = ctx.createBufferSource();
  source.buffer = buffer;
  source.loop = true;
  source.connect(node);
  node.connect(ctx.destination);
  source.start();
  const heap = [];
  const started = performance.now();
  const audioStarted = ctx.currentTime;
  // The soak lasts `seconds` of the audio clock (headless Chromium's runs a few per cent slower
  // than the wall clock), with a wall-clock cap so a stalled context cannot hang the bench.
  while (ctx.currentTime - audioStarted < seconds && performance.now() - started < 1.5 * seconds * 1000) {
    await new Promise((r) => setTimeout(r, 5000));
    heap.push(performance.memory?.usedJSHeapSize ?? null);
    log(`soak ${Math.round(ctx.currentTime - audioStarted)} s of audio: ${reports.length} reports`);
  }
  source.stop();
  node.disconnect();
  return { reports, mainHeapBytes: heap };
}

/** Feature extraction only (`npm run bench -- --only frontend`): no peers, model optional. */
window.runFrontEndBench = async function runFrontEndBench({ runs = 5, withModel = true }) {
  const ourModule = await WebAssembly.compileStreaming(fetch('/.work/pkg/lipsync_hmm_bg.wasm'));
  const modelBytes = withModel ? await fetch('/work/model.lsm').then((r) => r.arrayBuffer()) : null;
  const speech = await loadWav('/work/speech48.wav');
  const worker = new Worker('/worker.js', { type: 'module' });
  try {
    log('worker: front end');
    const frontEnd = await ask(worker, { cmd: 'frontend', ourModule, modelBytes, samples: speech.samples, rate: speech.rate, runs });
    return { userAgent: navigator.userAgent, crossOriginIsolated: self.crossOriginIsolated, frontEnd };
  } finally {
    worker.terminate();
  }
};

window.runBench = async function runBench({ cpuRuns = 10, perFrameRuns = 3, fileReps = 3, frontEndRuns = 10, soakSeconds = 60 }) {
  const engines = await loadEngines();
  const speech = await loadWav('/work/speech48.wav');
  const bursts = await loadWav('/work/aah_bursts48.wav');
  const tones = await loadWav('/work/tone_bursts48.wav');
  const ctx = new AudioContext({ sampleRate: 48000 });
  await ctx.resume();
  const node = await workletNode(ctx, engines);
  const out = { sampleRate: ctx.sampleRate, userAgent: navigator.userAgent, crossOriginIsolated: self.crossOriginIsolated };

  log('worklet: cpu');
  out.workletCpu = await ask(node.port, { cmd: 'cpu', samples: speech.samples, runs: cpuRuns });
  out.workletCpu.audioSeconds = speech.samples.length / speech.rate;
  log('worklet: traces');
  out.traces = {
    aah: await ask(node.port, { cmd: 'trace', samples: bursts.samples }),
    tone: await ask(node.port, { cmd: 'trace', samples: tones.samples }),
  };
  out.workletConstruct = await ask(node.port, { cmd: 'construct', reps: 10 });

  const worker = new Worker('/worker.js', { type: 'module' });
  log('worker: file mode');
  out.fileMode = await ask(worker, { cmd: 'file', ourModule: engines.ourModule, modelBytes: engines.modelBytes, samples: speech.samples, rate: speech.rate, reps: fileReps });
  out.fileMode.audioSeconds = speech.samples.length / speech.rate;
  log('worker: fetch + parse');
  out.fetchParse = await ask(worker, { cmd: 'fetchparse', ourModule: engines.ourModule, url: '/work/model.lsm', reps: 10 });
  log('worker: front end');
  out.frontEnd = await ask(worker, { cmd: 'frontend', ourModule: engines.ourModule, modelBytes: engines.modelBytes, samples: speech.samples, rate: speech.rate, runs: frontEndRuns });
  log('worker: per-frame costs');
  out.perFrame = await ask(worker, { cmd: 'perframe', ...engines, samples: speech.samples, rate: speech.rate, runs: perFrameRuns });
  worker.terminate();

  if (soakSeconds > 0) {
    log(`soak: ${soakSeconds} s`);
    out.soak = await soak(ctx, engines, speech, soakSeconds);
    out.soak.seconds = soakSeconds;
  }
  await ctx.close();
  log('done');
  return out;
};
window.benchReady = true;
