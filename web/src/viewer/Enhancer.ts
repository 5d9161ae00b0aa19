/**
 * The enhancement seam: how a neural enhancer plugs into the viewer's frame.
 *
 * With an enhancer set (`viewer.setEnhancer(e)`) and enhancement on, each frame
 *   1. the viewer renders the splats into `frame.input` (a WebGLRenderTarget the
 *      size of the output: the canvas, or the whole XR framebuffer with both eyes
 *      side by side at `frame.views[i].viewport`), cleared to params.background
 *      with alpha 0; alpha is the splat code (shaders/splat.frag: 1 at a point down to
 *      CODE_EDGE = 0.6 at the splat's edge, 0 where no splat is), as render.py writes it;
 *   2. calls `enhancer.process(frame)`, which must write the final image into
 *      `frame.output` (same size) and return true, or return false to show the
 *      input unchanged this frame (e.g. still warming up);
 *   3. draws `frame.output` (or the input) onto the canvas / into the XR layer,
 *      pixel for pixel, then the overlays (controller rays, stats panel).
 * During `process` the renderer's `xr.enabled` is false, so the enhancer's own
 * three.js draws are plain offscreen passes (no XR camera swapped in); raw WebGL2
 * work must restore three's state (`renderer.resetState()`) before returning.
 * A throw is logged and the frame shows the splats. The enhancer may keep GPU resources between frames; `setSize` is called when
 * the output size changes and `dispose` when it is replaced. The time the
 * viewer spends in `process` shows in the stats as "enhance ms".
 */
import type { PerspectiveCamera, Vector4, WebGLRenderer, WebGLRenderTarget } from 'three';
import type { SplatParams } from '../splat/params';

export interface EnhanceView {
  /** pixels of this eye (or the whole canvas) inside input/output: x, y from the bottom-left */
  viewport: Vector4;
  /** the camera of this eye (world matrices and projection) */
  camera: PerspectiveCamera;
}

export interface EnhanceFrame {
  renderer: WebGLRenderer;
  /** the splat image (RGBA8: RGB and the splat code in A; linear filtering off, depth attached) */
  input: WebGLRenderTarget;
  /** where the enhanced image goes (RGBA8, same size as input) */
  output: WebGLRenderTarget;
  /** one entry on a desktop, two (left, right) in an immersive session */
  views: EnhanceView[];
  /** the SplatParams the input was rendered with (background colour included) */
  params: SplatParams;
  /** true inside a WebXR session */
  xr: boolean;
}

export interface Enhancer {
  readonly name: string;
  process(frame: EnhanceFrame): boolean;
  setSize?(width: number, height: number): void;
  dispose?(): void;
}
