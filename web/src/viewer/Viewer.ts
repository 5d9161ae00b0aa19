/**
 * Viewer: the three.js scene of people, its camera, frame loop and frame pipeline.
 *
 * Colours pass through untouched (three's colour management is off and the
 * output is "linear"): points carry the sRGB values their files store and the
 * canvas shows exactly those, as the Python renderer's framebuffer does.
 * Frame pipeline: splats -> [enhancer, see Enhancer.ts] -> canvas or XR layer -> overlays.
 */
import {
  Color,
  ColorManagement,
  Group,
  LinearSRGBColorSpace,
  NearestFilter,
  PerspectiveCamera,
  Scene,
  Vector2,
  Vector4,
  WebGLRenderer,
  WebGLRenderTarget,
  type ArrayCamera,
} from 'three';
import { OrbitControls } from 'three/examples/jsm/controls/OrbitControls.js';
import { FAR, FOV_Y_DEG, lookAt, NEAR, toThree, type CameraSpec } from '../camera/cameras';
import { BlobShadow } from '../render/BlobShadow';
import { Materials } from '../render/Materials';
import { defaultSplatParams, validate, type SplatParams } from '../splat/params';
import { Compositor } from './Compositor';
import type { EnhanceFrame, Enhancer } from './Enhancer';
import type { DrawMode, Person } from './Person';
import { FrameStats } from './FrameStats';

ColorManagement.enabled = false;

export interface ViewerOptions {
  /** fixed canvas size in CSS px (tests, bench); default: fill the container */
  width?: number;
  height?: number;
  pixelRatio?: number;
}

export class Viewer {
  readonly renderer: WebGLRenderer;
  readonly scene = new Scene();
  /** moves the user: desktop orbit camera and the XR reference space both live under it */
  readonly rig = new Group();
  readonly camera = new PerspectiveCamera(FOV_Y_DEG, 1, NEAR, FAR);
  readonly controls: OrbitControls;
  readonly materials: Materials;
  readonly people: Person[] = [];
  readonly peopleGroup = new Group();
  /** drawn after the enhancer, never enhanced: controller rays, the headset stats panel */
  readonly overlay = new Group();
  readonly stats = new FrameStats();
  mode: DrawMode = 'splat';
  shadows = true;
  enhancement = true;
  /** called every frame before rendering (XR controls, UI) */
  readonly beforeRender = new Set<(dt: number) => void>();
  private enhancer: Enhancer | null = null;
  private targets: { input: WebGLRenderTarget; output: WebGLRenderTarget } | null = null;
  private compositor = new Compositor();
  private lastTime = performance.now();
  private time = 0;
  private fixedSize: { width: number; height: number } | null = null;
  private pendingXRCapture: ((px: Pixels) => void)[] = [];
  lastEnhanceMs = 0;
  /** where the rig (the floor under the user) goes when an immersive session starts (see framing.ts) */
  xrStart: { position: [number, number, number] } = { position: [0, 0, 0] };

  constructor(
    readonly container: HTMLElement,
    opts: ViewerOptions = {},
  ) {
    this.renderer = new WebGLRenderer({ antialias: false, alpha: false, powerPreference: 'high-performance' });
    this.renderer.outputColorSpace = LinearSRGBColorSpace;
    this.renderer.setPixelRatio(opts.pixelRatio ?? Math.min(window.devicePixelRatio, 2));
    this.renderer.xr.enabled = true;
    this.renderer.xr.setReferenceSpaceType('local-floor');
    container.appendChild(this.renderer.domElement);
    this.materials = new Materials(defaultSplatParams());
    this.scene.add(this.peopleGroup, this.rig);
    this.rig.add(this.camera, this.overlay);
    this.controls = new OrbitControls(this.camera, this.renderer.domElement);
    this.controls.target.set(0, 1, 0);
    this.camera.position.set(0, 1.2, 2.5);
    this.controls.update();
    this.controls.addEventListener('start', () => this.unpin());
    this.renderer.xr.addEventListener('sessionstart', () => {
      this.unpin();
      // start in front of the people, facing them (-Z)
      this.rig.position.set(...this.xrStart.position);
      this.rig.rotation.set(0, 0, 0);
    });
    // the desktop camera lives under the rig too: back at the origin for the orbit view
    this.renderer.xr.addEventListener('sessionend', () => {
      this.rig.position.set(0, 0, 0);
      this.rig.rotation.set(0, 0, 0);
    });
    if (opts.width && opts.height) this.setSize(opts.width, opts.height);
    else this.fitContainer();
    window.addEventListener('resize', () => {
      if (!this.fixedSize) this.fitContainer();
    });
    this.applyBackground();
    this.renderer.setAnimationLoop((_t, frame) => this.frame(frame));
  }

  get params(): SplatParams {
    return this.materials.params;
  }

  // --- configuration -------------------------------------------------------------
  setParams(p: SplatParams) {
    validate(p);
    const old = this.materials.params;
    this.materials.setParams(p);
    // bent splats draw on patches, flat ones on plain squares: the people pick their geometry again
    if (p.bend !== old.bend || p.orient !== old.orient || p.patch !== old.patch) this.setMode(this.mode);
    this.applyBackground();
  }

  setMode(mode: DrawMode) {
    this.mode = mode;
    for (const p of this.people) p.setMode(mode);
  }

  setShadows(on: boolean) {
    this.shadows = on;
    for (const p of this.people) {
      const blob = p.object.getObjectByName('blob-shadow');
      if (blob) blob.visible = on;
    }
  }

  /** Plug in (or remove, with null) the neural enhancer; see Enhancer.ts. */
  setEnhancer(e: Enhancer | null) {
    if (this.enhancer && this.enhancer !== e) this.enhancer.dispose?.();
    this.enhancer = e;
  }

  getEnhancer(): Enhancer | null {
    return this.enhancer;
  }

  setSize(width: number, height: number, pixelRatio?: number) {
    this.fixedSize = { width, height };
    if (pixelRatio !== undefined) this.renderer.setPixelRatio(pixelRatio);
    this.renderer.setSize(width, height);
    this.camera.aspect = width / height;
    this.camera.updateProjectionMatrix();
  }

  private fitContainer() {
    const w = this.container.clientWidth || window.innerWidth;
    const h = this.container.clientHeight || window.innerHeight;
    this.renderer.setSize(w, h);
    this.camera.aspect = w / h;
    this.camera.updateProjectionMatrix();
  }

  private applyBackground() {
    const [r, g, b] = this.params.background;
    this.renderer.setClearColor(new Color(r, g, b), 1);
  }

  /**
   * Eye, target and vertical FOV (deg), the convention of pointlift.data.cameras.
   * The view matrix is cameras.look_at's, set exactly (not re-derived through a
   * quaternion), so the viewer and the Python renderer project identically; it
   * stays pinned until the user drags the orbit controls.
   */
  setCamera(spec: CameraSpec) {
    this.rig.position.set(0, 0, 0);
    this.rig.rotation.set(0, 0, 0);
    this.rig.updateMatrixWorld(true);
    this.camera.fov = spec.fov ?? FOV_Y_DEG;
    this.camera.near = NEAR;
    this.camera.far = FAR;
    this.camera.updateProjectionMatrix();
    const world = toThree(lookAt(spec.eye, spec.target, spec.up ?? [0, 1, 0])).invert();
    this.camera.matrixAutoUpdate = false;
    this.camera.matrix.copy(world);
    this.camera.matrix.decompose(this.camera.position, this.camera.quaternion, this.camera.scale);
    this.camera.up.set(...(spec.up ?? [0, 1, 0]));
    this.camera.updateMatrixWorld(true);
    this.controls.target.set(...spec.target);
    this.pinned = true;
  }

  private pinned = false;

  private unpin() {
    if (!this.pinned) return;
    this.pinned = false;
    this.camera.matrixAutoUpdate = true;
  }

  /** Run or stop the frame loop (benchmarks stop it to time frames alone). */
  setLooping(on: boolean) {
    this.renderer.setAnimationLoop(on ? (_t, frame) => this.frame(frame) : null);
  }

  // --- people ------------------------------------------------------------------------
  add(person: Person, options: { shadow?: boolean } = {}): Person {
    person.setMode(this.mode);
    if (options.shadow !== false && !person.object.getObjectByName('blob-shadow')) {
      const b = person.bounds();
      const radius = Math.max(0.25, 0.6 * Math.max(b.max[0] - b.min[0], b.max[2] - b.min[2]));
      const blob = new BlobShadow(radius);
      blob.name = 'blob-shadow';
      blob.position.set(b.center[0], b.min[1] + 0.002, b.center[2]);
      blob.visible = this.shadows;
      person.object.add(blob);
    }
    this.people.push(person);
    this.peopleGroup.add(person.object);
    return person;
  }

  clear() {
    for (const p of this.people) {
      this.peopleGroup.remove(p.object);
      p.dispose();
    }
    this.people.length = 0;
  }

  get pointsTotal(): number {
    return this.people.reduce((s, p) => s + p.points, 0);
  }

  // --- frames --------------------------------------------------------------------------
  private frame(xrFrame?: XRFrame) {
    const t0 = performance.now();
    const dt = Math.min((t0 - this.lastTime) / 1000, 0.1);
    this.lastTime = t0;
    this.time += dt;
    for (const f of this.beforeRender) f(dt);
    for (const p of this.people) p.update(this.time, dt);
    if (!this.renderer.xr.isPresenting && !this.pinned) this.controls.update();
    this.materials.updatePointSize(this.camera.position.distanceTo(this.controls.target), this.camera.fov);
    this.render();
    if (xrFrame && this.pendingXRCapture.length) {
      const px = this.readCurrent();
      this.pendingXRCapture.splice(0).forEach((f) => {
        f(px);
      });
    }
    this.stats.add(performance.now() - t0, this.lastEnhanceMs, this.drawnPoints());
  }

  /** Points drawn in the last frame (instances that passed culling, times eyes). */
  drawnPoints(): number {
    return this.lastDrawn;
  }
  private lastDrawn = 0;

  /** Render one frame of the current scene to the canvas (or the XR layer). */
  render() {
    if (this.mode === 'points')
      this.materials.updatePointSize(this.camera.position.distanceTo(this.controls.target), this.camera.fov);
    const r = this.renderer;
    const out = r.getRenderTarget();
    const enhancer = this.enhancement ? this.enhancer : null;
    r.info.reset();
    r.info.autoReset = false;
    BlobShadow.drawn = 0;
    Materials.extraPairs = 0;
    if (!enhancer) {
      r.render(this.scene, this.camera);
      this.opaqueAlpha();
      this.lastDrawn = this.countDrawn();
      this.lastEnhanceMs = 0;
      r.info.autoReset = true;
      return;
    }
    const xr = r.xr.isPresenting;
    const size = this.outputSize();
    const targets = this.ensureTargets(size.x, size.y, enhancer);
    this.overlay.visible = false;
    r.setRenderTarget(targets.input);
    // the network's input: alpha is the splat code (shaders/splat.frag), 0 where no splat is, so the
    // target is cleared to the background with alpha 0 as render.py does (not premultiplied: three's
    // own clear would scale the colour by that alpha) and three's auto-clear (alpha 1) is off
    const [br, bgreen, bb] = this.params.background;
    r.state.buffers.depth.setTest(true);
    r.state.buffers.depth.setMask(true);
    r.state.buffers.color.setMask(true);
    r.state.buffers.color.setClear(br, bgreen, bb, 0, false);
    r.clear();
    const autoClearInput = r.autoClear;
    r.autoClear = false;
    try {
      r.render(this.scene, this.camera);
    } finally {
      r.autoClear = autoClearInput;
    }
    this.lastDrawn = this.countDrawn();
    const cam = xr ? (r.xr.getCamera() as ArrayCamera) : null;
    const views = cam
      ? cam.cameras.map((c) => ({
          viewport: (c as PerspectiveCamera & { viewport: Vector4 }).viewport.clone(),
          camera: c,
        }))
      : [{ viewport: new Vector4(0, 0, size.x, size.y), camera: this.camera }];
    const frame: EnhanceFrame = {
      renderer: r,
      input: targets.input,
      output: targets.output,
      views,
      params: this.params,
      xr,
    };
    const t0 = performance.now();
    let ok = false;
    // enhancer passes are plain offscreen draws: with xr.enabled three would swap in the XR camera
    r.xr.enabled = false;
    try {
      ok = enhancer.process(frame);
    } catch (err) {
      console.error('enhancer failed, showing splats', err);
    } finally {
      r.xr.enabled = true;
    }
    this.lastEnhanceMs = performance.now() - t0;
    r.setRenderTarget(out);
    this.compositor.setImage((ok ? targets.output : targets.input).texture);
    const autoClear = r.autoClear;
    r.render(this.compositor.scene, xr ? this.camera : this.compositor.camera);
    r.autoClear = false;
    this.overlay.visible = true;
    r.render(this.overlay, this.camera);
    r.autoClear = autoClear;
    r.info.autoReset = true;
  }

  /**
   * Alpha 1 over the bound framebuffer (colour untouched). The splat pass writes the splat code
   * into alpha (shaders/splat.frag) and three's canvas has an alpha channel even with alpha: false
   * (it clears alpha to 1, then draws), as has an XR layer: without this the page would show
   * through the splats' edges. (With an enhancer the compositor writes alpha 1 itself.)
   */
  private opaqueAlpha() {
    const r = this.renderer,
      gl = r.getContext();
    const scissor = gl.isEnabled(gl.SCISSOR_TEST);
    if (scissor) gl.disable(gl.SCISSOR_TEST);
    gl.colorMask(false, false, false, true);
    r.state.buffers.color.setClear(0, 0, 0, 1, false);
    r.clear(true, false, false);
    gl.colorMask(true, true, true, true);
    r.state.buffers.color.reset(); // three's cached mask and clear colour: issued again on next use
    if (scissor) gl.enable(gl.SCISSOR_TEST);
  }

  /** a flat splat is 2 triangles (a bent one's extra pairs: Materials.extraPairs), points 1 point; blob shadows (2 triangles each) are not points */
  private countDrawn(): number {
    const info = this.renderer.info.render;
    return Math.round(info.triangles / 2) - BlobShadow.drawn - Materials.extraPairs + info.points;
  }

  private outputSize() {
    const r = this.renderer;
    if (r.xr.isPresenting) {
      const layer = r.xr.getSession()?.renderState.baseLayer;
      if (layer) return { x: layer.framebufferWidth, y: layer.framebufferHeight };
    }
    return r.getDrawingBufferSize(new Vector2());
  }

  private ensureTargets(w: number, h: number, enhancer: Enhancer) {
    if (this.targets && this.targets.input.width === w && this.targets.input.height === h) return this.targets;
    this.targets?.input.dispose();
    this.targets?.output.dispose();
    const make = () =>
      new WebGLRenderTarget(w, h, { depthBuffer: true, minFilter: NearestFilter, magFilter: NearestFilter });
    this.targets = { input: make(), output: make() };
    enhancer.setSize?.(w, h);
    return this.targets;
  }

  // --- read-back ---------------------------------------------------------------------------
  /** Render now and read the frame back: RGBA8, row 0 = top of the image. */
  capture(): Pixels {
    if (this.renderer.xr.isPresenting) throw new Error('use captureXR() inside an immersive session');
    for (const p of this.people) p.update(this.time, 0);
    this.render();
    return this.readCurrent();
  }

  /** The next XR frame's pixels (both eyes side by side), read right after it is drawn. */
  captureXR(): Promise<Pixels> {
    return new Promise((resolve) => this.pendingXRCapture.push(resolve));
  }

  private readCurrent(): Pixels {
    const gl = this.renderer.getContext();
    const w = gl.drawingBufferWidth;
    const h = gl.drawingBufferHeight;
    let width = w,
      height = h;
    if (this.renderer.xr.isPresenting) {
      const layer = this.renderer.xr.getSession()?.renderState.baseLayer;
      if (layer) {
        width = layer.framebufferWidth;
        height = layer.framebufferHeight;
      }
    }
    const raw = new Uint8Array(width * height * 4);
    gl.readPixels(0, 0, width, height, gl.RGBA, gl.UNSIGNED_BYTE, raw);
    // GL rows start at the bottom; flip so row 0 is the top, as Frame in render.py
    const data = new Uint8Array(raw.length);
    const row = width * 4;
    for (let y = 0; y < height; y++) data.set(raw.subarray(y * row, (y + 1) * row), (height - 1 - y) * row);
    return { width, height, data };
  }
}

export interface Pixels {
  width: number;
  height: number;
  /** RGBA8, row-major, row 0 = top */
  data: Uint8Array;
}
