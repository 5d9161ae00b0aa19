/**
 * window.pointlift: the test and benchmark API of the viewer.
 *
 * Everything takes and returns plain JSON (pixels as base64) so Playwright's
 * page.evaluate can call it. See web/README.md for the full list.
 */
import type { Calibration } from '../calibrate/calibration';
import type { CameraSpec } from '../camera/cameras';
import { readMetadata, splatParamsOf } from '../model/metadata';
import { mannequin } from '../scene/mannequin';
import type { SceneJson, SceneLoader } from '../scene/SceneLoader';
import { parseSplatParams, type SplatParams } from '../splat/params';
import type { Messages } from '../ui/Messages';
import { CloudBuffers } from '../viewer/CloudBuffers';
import { CloudPerson } from '../viewer/CloudPerson';
import type { Enhancer } from '../viewer/Enhancer';
import { ShaderEnhancer } from '../viewer/ShaderEnhancer';
import type { DrawMode } from '../viewer/Person';
import type { SequencePerson } from '../viewer/SequencePerson';
import type { Pixels, Viewer } from '../viewer/Viewer';

export interface PixelsJson { width: number; height: number; /** RGBA8, row 0 = top, base64 */ data: string }

function b64(px: Pixels): PixelsJson {
  let s = '';
  const chunk = 0x8000;
  for (let i = 0; i < px.data.length; i += chunk) s += String.fromCharCode(...px.data.subarray(i, i + chunk));
  return { width: px.width, height: px.height, data: btoa(s) };
}

export class TestApi {
  ready = false;
  /** the judged size calibration, once opened (?calibrate=1 or the GUI's "calibrate size") */
  calibration: Calibration | null = null;
  /** set once the first scene (scene.json or the synthetic person) is on screen */
  readonly whenReady: Promise<void>;
  private markReady!: () => void;

  constructor(readonly viewer: Viewer, readonly loader: SceneLoader, readonly messages: Messages) {
    this.whenReady = new Promise((r) => { this.markReady = r; });
  }

  _setReady() { this.ready = true; this.markReady(); }

  /** Replace the scene: a scene.json object, or a URL to one (default 'scene.json'). */
  async loadScene(scene: SceneJson | string = 'scene.json', options: { count?: number } = {}) {
    const json = typeof scene === 'string' ? await (await fetch(scene)).json() as SceneJson : scene;
    await this.loader.load(json, options);
    return this.state();
  }

  /** Replace the scene by `count` synthetic people of `points` points each. */
  loadSynthetic(points: number, count = 1) {
    this.viewer.clear();
    this.loader.sources.length = 0;
    this.loader.sequences.length = 0;
    this.loader.sources.push(new CloudPerson('synthetic', new CloudBuffers(mannequin(points, 1)), this.viewer.materials));
    if (count === 1) this.viewer.add(this.loader.sources[0]);
    else this.loader.placeCrowd(count);
    return this.state();
  }

  setCamera(spec: CameraSpec) { this.viewer.setCamera(spec); }

  /** Canvas size in pixels (pixel ratio 1). */
  setSize(width: number, height: number) { this.viewer.setSize(width, height, 1); }

  /** Merge `partial` into the current SplatParams (validated); returns the result. */
  setParams(partial: Partial<SplatParams>): SplatParams {
    const p = parseSplatParams({ ...this.viewer.params, ...partial });
    this.viewer.setParams(p);
    return p;
  }

  getParams(): SplatParams { return structuredClone(this.viewer.params); }
  setMode(mode: DrawMode) { this.viewer.setMode(mode); }
  setShadows(on: boolean) { this.viewer.setShadows(on); }
  setEnhancement(on: boolean) { this.viewer.enhancement = on; }
  setEnhancer(e: Enhancer | null) { this.viewer.setEnhancer(e); }

  /** Plug in the reference ShaderEnhancer (colour inversion unless `body` is given). */
  useShaderEnhancer(body?: string) {
    const e = new ShaderEnhancer(body);
    this.viewer.setEnhancer(e);
    return e;
  }

  /** Stop (false) or restart (true) the live frame loop. */
  setLooping(on: boolean) { this.viewer.setLooping(on); }

  /** Render one frame now; returns its CPU ms. */
  renderFrame(): number {
    const t0 = performance.now();
    this.viewer.render();
    return performance.now() - t0;
  }

  /** Render one frame and read it back (RGBA8, row 0 = top). */
  readPixels(): PixelsJson { return b64(this.viewer.capture()); }

  /** The next frame of the immersive session (both eyes side by side). */
  async readXRPixels(): Promise<PixelsJson> { return b64(await this.viewer.captureXR()); }

  /**
   * Time `frames` frames rendered back to back, each finished on the GPU (a 1-pixel
   * read-back waits for it), after `warmup` untimed ones. Milliseconds per frame.
   */
  timeFrames(frames = 30, warmup = 5, budgetMs = Infinity) {
    const gl = this.viewer.renderer.getContext();
    const px = new Uint8Array(4);
    const one = () => { this.viewer.render(); gl.readPixels(0, 0, 1, 1, gl.RGBA, gl.UNSIGNED_BYTE, px); };
    for (let i = 0; i < warmup; i++) one();
    const times: number[] = [];
    const start = performance.now();
    for (let i = 0; i < frames; i++) {
      const t0 = performance.now();
      one();
      times.push(performance.now() - t0);
      if (i >= 1 && performance.now() - start > budgetMs) break;  // slow cases: fewer frames
    }
    frames = times.length;
    const sorted = [...times].sort((a, b) => a - b);
    return {
      frames, meanMs: times.reduce((s, x) => s + x, 0) / frames, medianMs: sorted[Math.floor(frames / 2)],
      minMs: sorted[0], points: this.viewer.drawnPoints(),
    };
  }

  /** Rolling stats of the live frame loop (FPS, frame ms, enhance ms, points drawn). */
  stats() { return this.viewer.stats.summary(); }

  /** What is loaded: people, sequences, messages shown. */
  state() {
    return {
      people: this.viewer.people.map((p) => ({
        name: p.name, kind: p.kind, points: p.points,
        frame: p.kind === 'sequence' ? (p as SequencePerson).frameShown : undefined,
      })),
      sequences: this.loader.sequences.map((s) => ({
        length: s.length, index: s.index, loaded: s.loaded, playing: s.playing, fps: s.fps, loop: s.loop,
      })),
      points: this.viewer.pointsTotal,
      mode: this.viewer.mode,
      errors: this.messages.log.filter((m) => m.level === 'error').map((m) => m.text),
      messages: this.messages.log.map((m) => m.text),
      xr: this.viewer.renderer.xr.isPresenting,
      frames: this.viewer.stats.frames,
    };
  }

  /** Sequence playback control (all sequences). */
  sequence(cmd: { play?: boolean; seek?: number; fps?: number; loop?: boolean }) {
    for (const s of this.loader.sequences) {
      if (cmd.play !== undefined) s.playing = cmd.play;
      if (cmd.seek !== undefined) s.seek(cmd.seek);
      if (cmd.fps !== undefined) s.fps = cmd.fps;
      if (cmd.loop !== undefined) s.loop = cmd.loop;
    }
    for (const p of this.viewer.people) p.update(0, 0);
    return this.state().sequences;
  }

  /** Fetch a model and apply its metadata's SplatParams (what loading a network does). */
  async modelMetadata(url: string) {
    const meta = readMetadata(await (await fetch(url)).arrayBuffer());
    const p = splatParamsOf(meta);
    return { meta, params: p };
  }
}
