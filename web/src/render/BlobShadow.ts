/**
 * BlobShadow: a soft dark disc on the floor under each person. Costs one
 * textured quad per person instead of a shadow-map pass per frame, which a
 * mobile GPU (Quest) cannot afford at 72-90 Hz in stereo.
 *
 * It darkens the colour only and leaves alpha alone: alpha is the splat code a network
 * reads (shaders/splat.frag; 0 on the background, as render.py, which draws no shadow).
 */
import {
  AddEquation,
  CanvasTexture,
  CustomBlending,
  Mesh,
  MeshBasicMaterial,
  OneFactor,
  OneMinusSrcAlphaFactor,
  PlaneGeometry,
  SrcAlphaFactor,
  type Texture,
  ZeroFactor,
} from 'three';

let shared: Texture | null = null;

function blobTexture(): Texture {
  if (shared) return shared;
  const size = 64;
  const canvas = document.createElement('canvas');
  canvas.width = canvas.height = size;
  const ctx = canvas.getContext('2d') as CanvasRenderingContext2D;
  const g = ctx.createRadialGradient(size / 2, size / 2, 0, size / 2, size / 2, size / 2);
  g.addColorStop(0, 'rgba(0,0,0,0.55)');
  g.addColorStop(0.6, 'rgba(0,0,0,0.25)');
  g.addColorStop(1, 'rgba(0,0,0,0)');
  ctx.fillStyle = g;
  ctx.fillRect(0, 0, size, size);
  shared = new CanvasTexture(canvas);
  return shared;
}

export class BlobShadow extends Mesh {
  /** blobs drawn since the last reset (so the stats count only points) */
  static drawn = 0;

  constructor(radius: number) {
    super(
      new PlaneGeometry(2 * radius, 2 * radius),
      new MeshBasicMaterial({
        map: blobTexture(),
        transparent: true,
        depthWrite: false,
        // three's normal blending for the colour; the destination's alpha kept
        blending: CustomBlending,
        blendEquation: AddEquation,
        blendSrc: SrcAlphaFactor,
        blendDst: OneMinusSrcAlphaFactor,
        blendEquationAlpha: AddEquation,
        blendSrcAlpha: ZeroFactor,
        blendDstAlpha: OneFactor,
      }),
    );
    this.rotation.x = -Math.PI / 2;
    this.position.y = 0.002; // above the floor plane, no z-fighting
    this.renderOrder = -1;
    this.onAfterRender = () => {
      BlobShadow.drawn++;
    };
  }
}
