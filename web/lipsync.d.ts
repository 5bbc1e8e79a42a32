// TypeScript declarations of lipsync-hmm's public API (web/lipsync.js). See docs/js-api.md and
// docs/avatars.md.

/** Numbers in a face shape: 27 iBUG-68 points (48..67, then 5..11) as interleaved (x, y). */
export const SHAPE_LENGTH: 54;
/** Seconds of audio one face covers (25 faces per second). */
export const FACE_SECONDS: 0.04;
/** Names of the `source` numbers of a face record. */
export const SOURCES: readonly ['silence', 'sequence', 'state'];
/** The model shipped with the package, resolved relative to the module. */
export const DEFAULT_MODEL_URL: URL;
/** Sample rate to create the AudioContext at after a SampleRateError (the browser resamples). */
export const FALLBACK_SAMPLE_RATE: number;
/** Longest recording synthesizeFile takes, in seconds. */
export const MAX_FILE_SECONDS: number;

/** The AudioContext runs at a rate the engine does not take; the model itself is fine. */
export class SampleRateError extends Error {
  constructor(rates: { sampleRate: number; min: number; max: number });
  readonly name: 'SampleRateError';
  readonly sampleRate: number;
  readonly min: number;
  readonly max: number;
}

/** The 15 Oculus/Meta visemes, in order. */
export const VISEMES: readonly VisemeName[];
/** The ARKit blend shapes a 2D mouth and jaw determine, in order. */
export const BLENDSHAPES: readonly BlendshapeName[];
/** The five VRM 1.0 mouth expressions, in order. */
export const VRM_EXPRESSIONS: readonly VrmExpressionName[];

export type VisemeName =
  | 'sil' | 'PP' | 'FF' | 'TH' | 'DD' | 'kk' | 'CH' | 'SS' | 'nn' | 'RR' | 'aa' | 'E' | 'I' | 'O' | 'U';
export type BlendshapeName =
  | 'jawOpen' | 'mouthClose' | 'mouthFunnel' | 'mouthPucker'
  | 'mouthStretchLeft' | 'mouthStretchRight' | 'mouthRollLower' | 'mouthRollUpper';
export type VrmExpressionName = 'aa' | 'ih' | 'ou' | 'ee' | 'oh';

/** Viseme weights, each 0..1, summing to 1. */
export type Visemes = Record<VisemeName, number>;
/** ARKit blend-shape weights, each 0..1 (Left equals Right). */
export type Blendshapes = Record<BlendshapeName, number>;
/** VRM expression weights, each 0..1, summing to at most 1. */
export type VrmExpressions = Record<VrmExpressionName, number>;

/** The three avatar conventions' weights of one face. */
export interface AvatarWeights {
  visemes: Visemes;
  blendshapes: Blendshapes;
  vrm: VrmExpressions;
}

export type FaceSource = 'silence' | 'sequence' | 'state';

/** A face as `faceFromRecord` makes it (no avatar weights yet). */
export interface FaceRecord {
  /** Face frame number; covers audio [0.04 * index, 0.04 * index + 0.04) s. */
  index: number;
  /** Seconds. */
  time: number;
  /** Inner lip opening, eye-corner units. */
  lipHeight: number;
  /** Mouth width, eye-corner units. */
  lipWidth: number;
  source: FaceSource;
  /** Sequence or state number, -1 for silence. */
  unit: number;
  /** Frame within the sequence, -1 otherwise. */
  position: number;
  logProb: number;
  /** SHAPE_LENGTH numbers: iBUG points 48..67 then 5..11 as (x, y). */
  shape: Float32Array;
}

/** A face from `synthesizeFile` or a `LipSyncNode`: the record plus its avatar weights. */
export interface Face extends FaceRecord, AvatarWeights {}

/** A live face: also when the worklet completed it and the calibration progress. */
export interface LiveFace extends Face {
  /** The AudioContext's currentTime when the worklet completed the face. */
  contextTime: number;
  /** Seconds of audio the worklet had consumed since the last reset() when it completed the face. */
  streamTime: number;
  /** Calibration progress 0..1 (1 when adaptive or done). */
  calibration: number;
}

/** A model: the .lsm bytes, a URL to fetch, `undefined` for the packaged default, `null` none. */
export type ModelSource = Uint8Array | ArrayBuffer | ArrayBufferView | URL | string | null | undefined;

export interface LipSyncOptions {
  /** Default: the packaged model. `null`: the level meter only. */
  model?: ModelSource;
  /** 0 (default): adapt continuously; 0.1 to 600 (`CALIBRATE_RANGE`): calibrate on that many
   * seconds of audio first, the face moving meanwhile. Other values throw a RangeError. */
  calibrateSeconds?: number;
  /** With calibrateSeconds > 0: keep the mouth closed until the calibration is over (the
   * paper's mode). Default false. */
  waitForCalibration?: boolean;
  /** Real-time smoothing with the previous face (default true). */
  smooth?: boolean;
  /** 'fine' (default): a face every 10 ms (provisional faces between the 40 ms decisions);
   * 'face': the 40 ms decisions only. */
  grid?: 'fine' | 'face';
  /**
   * How the worklet hands faces to the page. 'auto' (default): shared memory where the page is
   * cross-origin isolated (`canShareMemory()`), batches of posted messages elsewhere; 'shared':
   * shared memory or a TypeError; 'message': always posted.
   */
  transport?: 'auto' | 'shared' | 'message';
  /** A compiled engine module (default: `compileEngine()`). */
  wasmModule?: WebAssembly.Module;
  /** Enables the failure-injection hooks of docs/robustness.md (tests only). */
  testHooks?: boolean;
}

export interface LipSyncStats {
  sessionMs: number;
  postMs: number;
  meanMs: number;
  p99Ms: number;
  frames: number;
  batches: number;
  clock: 'performance.now()' | 'Date.now()';
  clockStepMs: number;
  dropped: number;
  calibration: number;
  /** How faces reach the page. */
  transport: 'shared' | 'message';
  /** Messages with faces or levels posted since the last reset (0 with shared memory). */
  messages: number;
  /** Faces and levels overwritten in shared memory before the page read them (0 with messages). */
  missed: number;
}

export interface ResetOptions {
  calibrateSeconds?: number;
  smooth?: boolean;
  waitForCalibration?: boolean;
}

/** Live lip sync in an AudioWorklet. */
export class LipSyncNode {
  private constructor();
  /** The node to connect sources to (a GainNode that outlives a replaced worklet node). */
  readonly input: GainNode;
  /** Whether a model runs (false: level meter only). */
  readonly hasModel: boolean;
  /** 'shared': faces come through shared memory; 'message': posted in batches. */
  readonly transport: 'shared' | 'message';
  /** The mapper that sets each face's avatar weights (null without a model). */
  readonly avatar: AvatarMapper | null;
  onface: ((face: LiveFace) => void) | null;
  onlevels: ((first: number, levels: Float32Array, count: number) => void) | null;
  onstats: ((stats: LipSyncStats) => void) | null;
  /** Once per failure, after the failed worklet was replaced; faces restart at 0. */
  onrestart: ((event: { message: string; restarts: number }) => void) | null;
  /** Once, if the worklet failed and could not be replaced. */
  onerror: ((message: string) => void) | null;
  connect(destination: AudioNode, output?: number, input?: number): AudioNode;
  connect(destination: AudioParam, output?: number): void;
  disconnect(...args: unknown[]): void;
  /** Starts over: face 0 is the next quantum. Returns the new epoch. */
  reset(options?: ResetOptions): number;
  /**
   * Delivers what the worklet wrote to shared memory since the last call (`onface`,
   * `onlevels`). Runs at every animation frame by itself; call it first in your own frame
   * callback to draw the newest face in that frame. Does nothing with the 'message' transport.
   */
  poll(): void;
  /** Disconnects the worklet and stops reading it; the node cannot be used afterwards. */
  close(): void;
}

/** Whether this page can share memory with its AudioWorklet (it is cross-origin isolated). */
export function canShareMemory(): boolean;
/** The shortest and longest calibration the engine takes, in seconds: [0.1, 600]. */
export const CALIBRATE_RANGE: readonly [number, number];
/** Numbers in a face record (header, shape, audio_end_ms, kind). */
export const FACE_STRIDE: number;

/**
 * Live lip sync of whatever is connected to `lipSync.input`. Rejects with
 * `the model cannot be used: <reason>` for a bad model, and with a plain message when the
 * browser lacks WebAssembly SIMD or a file cannot be loaded.
 */
export function createLipSync(audioContext: BaseAudioContext, options?: LipSyncOptions): Promise<LipSyncNode>;

export type SynthesisMode = 'exact' | 'paper' | 'realtime';

export interface SynthesisOptions {
  mode?: SynthesisMode;
  smooth?: boolean;
  onprogress?: (fraction: number) => void;
  /** For decoding non-WAV formats. */
  audioContext?: BaseAudioContext;
  /** The browser's decoding of the same bytes, if the app has it (saves decoding twice). */
  audioBuffer?: AudioBuffer;
  /** Cancels: the promise rejects with an AbortError DOMException. */
  signal?: AbortSignal;
}

export interface FileSynthesisOptions extends SynthesisOptions {
  /** Default: the packaged model. */
  model?: Exclude<ModelSource, null>;
}

export interface SynthesisResult {
  faces: Face[];
  /** Flat face records, `stride` numbers each. */
  track: Float32Array;
  stride: number;
  /** The command line's CSV. */
  csv: string;
  /** The worker's synthesis time. */
  ms: number;
  /** Seconds of audio. */
  duration: number;
  decoder: 'rust-wav' | 'browser';
  /** Why the Rust WAV decoder declined the file, when the browser decoded it instead. */
  wavError?: string;
}

/** Offline synthesis in a module Web Worker, with one parsed model. */
export class OfflineSynthesizer {
  private constructor();
  /** Rejects with `the model cannot be used: <reason>` for a bad model. */
  static create(
    model?: Exclude<ModelSource, null>,
    wasmUrl?: URL | string,
    options?: { testHooks?: boolean },
  ): Promise<OfflineSynthesizer>;
  /** The model's closed-mouth shape. */
  readonly silenceShape: Float32Array;
  readonly avatar: AvatarMapper;
  synthesizeFile(arrayBuffer: ArrayBuffer, options?: SynthesisOptions): Promise<SynthesisResult>;
  /** A WAV file decoded by the Rust decoder as a mono AudioBuffer of `audioContext`. */
  decodeWav(arrayBuffer: ArrayBuffer, audioContext: BaseAudioContext, options?: { signal?: AbortSignal }): Promise<AudioBuffer>;
  /** Test hook (needs `testHooks: true`): the worker's next job dies. */
  testCrash(): void;
  terminate(): void;
}

/** One-call offline synthesis of a recording's bytes (WAV by the Rust decoder, else the browser's). */
export function synthesizeFile(arrayBuffer: ArrayBuffer, options?: FileSynthesisOptions): Promise<SynthesisResult>;

/** Turns face shapes into avatar weights for one model. */
export class AvatarMapper {
  private constructor();
  /** The weights of one shape (e.g. one interpolated for display); `silent`: heard as silence. */
  weigh(shape: ArrayLike<number>, silent?: boolean): AvatarWeights;
  /** Sets visemes, blendshapes and vrm on each face ('silence' faces are sil); returns the array. */
  attach<T extends { shape: ArrayLike<number>; source?: FaceSource }>(faces: T[]): (T & AvatarWeights)[];
  free(): void;
}

/** The avatar mapper of a model's bytes, with a compiled engine module. */
export function createAvatarMapper(modelBytes: Uint8Array, wasmModule: WebAssembly.Module): Promise<AvatarMapper>;

/** Eye state for drawFace: blinks and small saccades. */
export interface Eyes {
  /** 0 = open, 1 = closed. */
  closure: number;
  gazeX: number;
  gazeY: number;
  blinks: number;
  /** Call once per displayed frame with a millisecond clock. */
  update(now: number): void;
}

export function createEyes(options?: { random?: () => number; now?: number }): Eyes;
/** Draws the whole face filling the canvas. */
export function drawFace(
  ctx: CanvasRenderingContext2D | OffscreenCanvasRenderingContext2D,
  shape: ArrayLike<number>,
  eyes?: Pick<Eyes, 'closure' | 'gazeX' | 'gazeY'>,
): void;

/** Whether this browser runs WebAssembly SIMD, which the engine needs. */
export function supportsEngine(): boolean;
/** Compiles the engine once per URL. */
export function compileEngine(url?: URL | string): Promise<WebAssembly.Module>;
/** Fetches a model file as bytes. */
export function loadModel(url: URL | string): Promise<Uint8Array>;
/** The bytes of a `model` option (see ModelSource). */
export function resolveModel(model: ModelSource): Promise<Uint8Array | null>;
export function faceFromRecord(record: Float32Array, offset?: number): FaceRecord;
export function facesFromTrack(flat: Float32Array, stride?: number): FaceRecord[];
/** Whether the bytes start like a RIFF/WAVE file. */
export function isWav(arrayBuffer: ArrayBuffer): boolean;
/** Mixes an AudioBuffer to mono by averaging its channels. */
export function mixToMono(buffer: AudioBuffer): { samples: Float32Array; sampleRate: number };

/** Maps the page's clock (performance.now(), ms) onto the worklet's stream clock (seconds). */
export class StreamClock {
  reset(): void;
  /** A face message's `streamTime`, received at page time `at` (ms). */
  observe(streamTime: number, at: number): void;
  /** Stream time at page time `at` (ms), or NaN before the first message. */
  at(at: number): number;
}

/** The recent live faces, placed at the middle of their audio, for drawing at display rate. */
export class LiveTrack {
  /** `horizon`: seconds the drawn mouth may run ahead of the newest face along its motion. */
  constructor(options?: { horizon?: number });
  readonly empty: boolean;
  readonly newestTime: number;
  reset(): void;
  push(face: FaceRecord): void;
  /** The shape at stream time `t` (seconds), interpolated (reused by the next call); null if empty. */
  shapeAt(t: number): Float32Array | null;
}

/** Browser decoding of any supported format, mixed to mono. */
export function decodeToMono(
  arrayBuffer: ArrayBuffer,
  audioContext?: BaseAudioContext,
): Promise<{ samples: Float32Array; sampleRate: number; buffer: AudioBuffer }>;
