// A typed web app using every export of the package, checked by `tsc --noEmit -p tests/types`
// against web/lipsync.d.ts (imported by the package's own name, as an app would).
import {
  AvatarMapper, BLENDSHAPES, compileEngine, createAvatarMapper, createEyes, createLipSync, decodeToMono,
  DEFAULT_MODEL_URL, drawFace, FACE_SECONDS, FALLBACK_SAMPLE_RATE, faceFromRecord, facesFromTrack, isWav,
  LipSyncNode, LiveTrack, loadModel, MAX_FILE_SECONDS, mixToMono, OfflineSynthesizer, resolveModel,
  SampleRateError, SHAPE_LENGTH, SOURCES, StreamClock, supportsEngine, synthesizeFile, VISEMES,
  VRM_EXPRESSIONS,
} from 'lipsync-hmm';
import type {
  AvatarWeights, BlendshapeName, Face, FaceRecord, LipSyncOptions, LipSyncStats, LiveFace, ModelSource,
  SynthesisResult, VisemeName, VrmExpressionName,
} from 'lipsync-hmm';

/** A three.js-like mesh: morph targets by name. */
interface MorphMesh {
  morphTargetDictionary: Record<string, number>;
  morphTargetInfluences: number[];
}

function driveMesh(mesh: MorphMesh, face: Face): void {
  for (const name of BLENDSHAPES) {
    const i = mesh.morphTargetDictionary[name];
    if (i !== undefined) mesh.morphTargetInfluences[i] = face.blendshapes[name];
  }
}

function strongestViseme(face: Face): VisemeName {
  let best: VisemeName = 'sil';
  for (const name of VISEMES) if (face.visemes[name] > face.visemes[best]) best = name;
  return best;
}

function vrmValues(weights: AvatarWeights): Array<[VrmExpressionName, number]> {
  return VRM_EXPRESSIONS.map((name) => [name, weights.vrm[name]] as [VrmExpressionName, number]);
}

export async function live(canvas: HTMLCanvasElement, mesh: MorphMesh): Promise<LipSyncNode> {
  if (!supportsEngine()) throw new Error('no WebAssembly SIMD');
  let ctx = new AudioContext();
  const options: LipSyncOptions = { calibrateSeconds: 0, smooth: true, wasmModule: await compileEngine() };
  let lipSync: LipSyncNode;
  try {
    lipSync = await createLipSync(ctx, options);
  } catch (err) {
    if (!(err instanceof SampleRateError)) throw err;
    console.warn(err.sampleRate, err.min, err.max);
    ctx = new AudioContext({ sampleRate: FALLBACK_SAMPLE_RATE });
    lipSync = await createLipSync(ctx, options);
  }
  const clock = new StreamClock();
  const track = new LiveTrack({ horizon: 0.01 });
  const stream = await navigator.mediaDevices.getUserMedia({ audio: true });
  ctx.createMediaStreamSource(stream).connect(lipSync.input);
  lipSync.connect(ctx.destination);
  const eyes = createEyes({ now: performance.now() });
  let latest: LiveFace | null = null;
  lipSync.onface = (face) => {
    latest = face;
    clock.observe(face.streamTime, performance.now());
    track.push(face);
    driveMesh(mesh, face);
  };
  lipSync.onrestart = ({ message, restarts }) => console.warn(message, restarts);
  lipSync.onstats = (stats: LipSyncStats) => console.log(stats.meanMs, stats.p99Ms, stats.dropped);
  lipSync.onlevels = (first, levels, count) => console.log(first, levels[0], count);
  lipSync.onerror = (message) => console.error(message);
  const frame = (now: number) => {
    eyes.update(now);
    const context = canvas.getContext('2d');
    const drawn = track.empty ? null : track.shapeAt(clock.at(now));
    if (context && latest) drawFace(context, drawn ?? latest.shape, eyes);
    requestAnimationFrame(frame);
  };
  requestAnimationFrame(frame);
  const epoch: number = lipSync.reset({ calibrateSeconds: 3 });
  console.log(epoch, lipSync.hasModel, lipSync.avatar?.weigh(new Float32Array(SHAPE_LENGTH)).visemes.sil);
  return lipSync;
}

export async function offline(file: File): Promise<string> {
  const bytes = await file.arrayBuffer();
  const model: ModelSource = await loadModel(DEFAULT_MODEL_URL);
  const result: SynthesisResult = await synthesizeFile(bytes, { model, mode: 'exact', onprogress: (f) => console.log(f) });
  const synthesizer = await OfflineSynthesizer.create(await resolveModel('/models/default.lsm') ?? undefined);
  const again = await synthesizer.synthesizeFile(bytes, { mode: 'realtime', smooth: false });
  const mapper: AvatarMapper = synthesizer.avatar;
  const own = await createAvatarMapper(new Uint8Array(await (await fetch(DEFAULT_MODEL_URL)).arrayBuffer()), await compileEngine());
  const records: FaceRecord[] = facesFromTrack(again.track, again.stride);
  const first = records[0];
  const withWeights = first ? own.attach([first]) : [];
  own.free();
  synthesizer.terminate();
  const record = faceFromRecord(result.track, 0);
  const jaw: BlendshapeName = 'jawOpen';
  const decoded = isWav(bytes) ? null : await decodeToMono(bytes);
  const mono = mixToMono(new AudioBuffer({ length: 1, sampleRate: 48000 }));
  const controller = new AbortController();
  const third = await synthesizeFile(bytes, { signal: controller.signal });
  console.log(mono.sampleRate, third.wavError, MAX_FILE_SECONDS);
  return [
    result.faces.length * FACE_SECONDS, strongestViseme(result.faces[0]!), vrmValues(result.faces[0]!).length,
    mapper.weigh(record.shape).blendshapes[jaw], withWeights[0]?.vrm.aa, SOURCES.indexOf(record.source),
    decoded?.sampleRate, synthesizer.silenceShape.length,
  ].join(',');
}
