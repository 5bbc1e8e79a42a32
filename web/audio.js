// Audio graph for the page: one AudioContext, one 'lipsync-processor' AudioWorkletNode fed by the
// microphone or by a decoded file. The wasm module is compiled once here and handed to the
// worklet, which instantiates it itself.

/** Compiles the wasm module (streaming when served as application/wasm). */
export async function compileWasm(url) {
  const response = await fetch(url);
  if (!response.ok) throw new Error(`could not load ${url}: HTTP ${response.status}`);
  if (response.headers.get('Content-Type') === 'application/wasm') {
    return WebAssembly.compileStreaming(response);
  }
  return WebAssembly.compile(await response.arrayBuffer());
}

/** Microphone constraints: raw samples, so the levels are the speaker's, not the DSP's. */
const MIC_CONSTRAINTS = {
  audio: { echoCancellation: false, noiseSuppression: false, autoGainControl: false, channelCount: 1 },
};

export class AudioEngine {
  /**
   * @param {WebAssembly.Module} module compiled lipsync-hmm module
   * @param {{onLevels: (first: number, levels: Float32Array, count: number) => void,
   *          onError: (message: string) => void}} handlers
   */
  constructor(module, handlers) {
    this.module = module;
    this.handlers = handlers;
    this.context = null;
    this.node = null;
    this.micStream = null;
    this.micSource = null;
    this.fileSource = null;
    this.epoch = 0;
    this.ready = null;
  }

  /** Creates the context and worklet node on first use (call from a user gesture). */
  async ensureGraph() {
    if (this.ready === null) this.ready = this.buildGraph();
    await this.ready;
    if (this.context.state === 'suspended') await this.context.resume();
  }

  async buildGraph() {
    const context = new AudioContext({ latencyHint: 'interactive' });
    await context.audioWorklet.addModule(new URL('./worklet/processor.js', import.meta.url));
    let resolveReady;
    let rejectReady;
    const processorReady = new Promise((resolve, reject) => {
      resolveReady = resolve;
      rejectReady = reject;
    });
    const node = new AudioWorkletNode(context, 'lipsync-processor', {
      numberOfInputs: 1,
      numberOfOutputs: 1,
      outputChannelCount: [1],
      channelCount: 1,
      channelCountMode: 'explicit',
      channelInterpretation: 'speakers',
      processorOptions: { module: this.module },
    });
    node.port.onmessage = ({ data }) => {
      if (data.type === 'levels') {
        if (data.epoch === this.epoch) this.handlers.onLevels(data.first, data.levels, data.count);
      } else if (data.type === 'ready') {
        resolveReady(data);
      } else if (data.type === 'error') {
        const message = `audio worklet (${data.where}): ${data.message}`;
        rejectReady(new Error(message));
        this.handlers.onError(message);
      }
    };
    node.onprocessorerror = () => {
      const message = 'audio worklet stopped with an uncaught error';
      rejectReady(new Error(message));
      this.handlers.onError(message);
    };
    // The node must reach the destination to be pulled; it outputs silence.
    node.connect(context.destination);
    this.context = context;
    this.node = node;
    this.processorInfo = await processorReady;
  }

  get sampleRate() {
    return this.context?.sampleRate ?? null;
  }

  /** Starts a fresh level track: frame 0 is the first quantum after this call. */
  resetTrack() {
    this.epoch++;
    this.node.port.postMessage({ type: 'reset', epoch: this.epoch });
    return this.epoch;
  }

  async startMic() {
    await this.ensureGraph();
    this.stopFile();
    if (this.micSource) return;
    this.micStream = await navigator.mediaDevices.getUserMedia(MIC_CONSTRAINTS);
    this.micSource = this.context.createMediaStreamSource(this.micStream);
    this.resetTrack();
    this.micSource.connect(this.node);
  }

  stopMic() {
    this.micSource?.disconnect();
    this.micStream?.getTracks().forEach((track) => track.stop());
    this.micSource = null;
    this.micStream = null;
  }

  get micActive() {
    return this.micSource !== null;
  }

  /** Decodes and plays a file through the meter (and the speakers); resolves when it ends. */
  async playFile(arrayBuffer) {
    await this.ensureGraph();
    this.stopMic();
    this.stopFile();
    const buffer = await this.context.decodeAudioData(arrayBuffer);
    const source = this.context.createBufferSource();
    source.buffer = buffer;
    source.connect(this.node);
    source.connect(this.context.destination);
    this.fileSource = source;
    const ended = new Promise((resolve) => {
      source.onended = () => resolve();
    });
    this.resetTrack();
    source.start();
    return { duration: buffer.duration, ended };
  }

  stopFile() {
    if (!this.fileSource) return;
    const source = this.fileSource;
    this.fileSource = null;
    source.onended = null;
    try {
      source.stop();
    } catch {
      // Already stopped: nothing to do.
    }
    source.disconnect();
  }
}
